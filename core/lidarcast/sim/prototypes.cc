#include "lidarcast/sim/prototypes.h"

#include <cmath>

namespace lidarcast::sim {
namespace {

Eigen::Isometry3f At(float x, float y, float z) {
  Eigen::Isometry3f pose = Eigen::Isometry3f::Identity();
  pose.translation() = Eigen::Vector3f(x, y, z);
  return pose;
}

TriangleMesh Wheel(float x, float y, float radius, float width) {
  Eigen::Isometry3f pose = At(x, y - width / 2, radius);
  pose.rotate(Eigen::AngleAxisf(static_cast<float>(-M_PI / 2), Eigen::Vector3f::UnitX()));
  return Cylinder(radius, width, 10, pose, Material::kTire);
}

TriangleMesh Vehicle(const Eigen::Vector3f& size, float cabin_start, float cabin_length) {
  const float clearance = 0.3f;
  const float body_height = 0.55f * (size.z() - clearance);
  TriangleMesh mesh =
      Box({size.x(), size.y(), body_height}, At(0, 0, clearance), Material::kCarPaint);
  const float cabin_height = size.z() - clearance - body_height;
  mesh.Append(Box({cabin_length, size.y() * 0.9f, cabin_height},
                  At(cabin_start + cabin_length / 2, 0, clearance + body_height),
                  Material::kGlass));
  const float r = 0.33f;
  for (float x : {0.33f * size.x(), -0.33f * size.x()}) {
    for (float y : {size.y() / 2 - 0.12f, -size.y() / 2 + 0.12f})
      mesh.Append(Wheel(x, y, r, 0.22f));
  }
  return mesh;
}

}  // namespace

const char* AgentKindName(AgentKind kind) {
  switch (kind) {
    case AgentKind::kCar:
      return "car";
    case AgentKind::kVan:
      return "van";
    case AgentKind::kCyclist:
      return "cyclist";
    case AgentKind::kPedestrian:
      return "pedestrian";
  }
  return "unknown";
}

Eigen::Vector3f AgentSize(AgentKind kind) {
  switch (kind) {
    case AgentKind::kCar:
      return {4.4f, 1.8f, 1.5f};
    case AgentKind::kVan:
      return {5.4f, 2.0f, 2.3f};
    case AgentKind::kCyclist:
      return {1.8f, 0.6f, 1.75f};
    case AgentKind::kPedestrian:
      return {0.5f, 0.6f, 1.75f};
  }
  return {1, 1, 1};
}

TriangleMesh AgentMesh(AgentKind kind) {
  const Eigen::Vector3f size = AgentSize(kind);
  switch (kind) {
    case AgentKind::kCar:
      return Vehicle(size, -1.4f, 2.5f);
    case AgentKind::kVan:
      return Vehicle(size, -2.7f, 4.6f);
    case AgentKind::kCyclist: {
      TriangleMesh mesh = Cylinder(
          0.34f, 0.05f, 10,
          [] {
            Eigen::Isometry3f p = At(0.6f, 0.025f, 0.34f);
            p.rotate(Eigen::AngleAxisf(static_cast<float>(-M_PI / 2), Eigen::Vector3f::UnitX()));
            return p;
          }(),
          Material::kTire);
      mesh.Append(Cylinder(
          0.34f, 0.05f, 10,
          [] {
            Eigen::Isometry3f p = At(-0.6f, 0.025f, 0.34f);
            p.rotate(Eigen::AngleAxisf(static_cast<float>(-M_PI / 2), Eigen::Vector3f::UnitX()));
            return p;
          }(),
          Material::kTire));
      mesh.Append(Box({1.0f, 0.08f, 0.1f}, At(0, 0, 0.6f), Material::kMetal));
      mesh.Append(Box({0.4f, 0.4f, 0.75f}, At(-0.1f, 0, 0.8f), Material::kClothing));
      mesh.Append(Blob({-0.05f, 0, 1.62f}, 0.13f, 1.1f, Material::kClothing));
      return mesh;
    }
    case AgentKind::kPedestrian: {
      TriangleMesh mesh = Cylinder(0.1f, 0.85f, 6, At(0, 0.12f, 0), Material::kClothing);
      mesh.Append(Cylinder(0.1f, 0.85f, 6, At(0, -0.12f, 0), Material::kClothing));
      mesh.Append(Box({0.3f, 0.5f, 0.65f}, At(0, 0, 0.85f), Material::kClothing));
      mesh.Append(Blob({0, 0, 1.63f}, 0.12f, 1.1f, Material::kClothing));
      return mesh;
    }
  }
  return {};
}

}  // namespace lidarcast::sim
