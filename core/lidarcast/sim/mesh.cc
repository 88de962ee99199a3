#include "lidarcast/sim/mesh.h"

#include <cmath>

namespace lidarcast::sim {

float Reflectivity(Material material) {
  switch (material) {
    case Material::kAsphalt:
      return 0.12f;
    case Material::kLaneMarking:
      return 0.7f;
    case Material::kConcrete:
      return 0.35f;
    case Material::kGrass:
      return 0.45f;
    case Material::kFacade:
      return 0.5f;
    case Material::kGlass:
      return 0.08f;
    case Material::kWood:
      return 0.4f;
    case Material::kFoliage:
      return 0.55f;
    case Material::kMetal:
      return 0.6f;
    case Material::kCarPaint:
      return 0.3f;
    case Material::kTire:
      return 0.05f;
    case Material::kClothing:
      return 0.25f;
    case Material::kCount:
      break;
  }
  return 0.3f;
}

void TriangleMesh::Append(const TriangleMesh& other) {
  const int offset = static_cast<int>(vertices.size());
  vertices.insert(vertices.end(), other.vertices.begin(), other.vertices.end());
  for (const Eigen::Vector3i& t : other.triangles) {
    triangles.push_back(t + Eigen::Vector3i::Constant(offset));
  }
  materials.insert(materials.end(), other.materials.begin(), other.materials.end());
}

void TriangleMesh::AddTriangle(const Eigen::Vector3f& a, const Eigen::Vector3f& b,
                               const Eigen::Vector3f& c, Material m) {
  const int i = static_cast<int>(vertices.size());
  vertices.push_back(a);
  vertices.push_back(b);
  vertices.push_back(c);
  triangles.emplace_back(i, i + 1, i + 2);
  materials.push_back(m);
}

void TriangleMesh::AddQuad(const Eigen::Vector3f& a, const Eigen::Vector3f& b,
                           const Eigen::Vector3f& c, const Eigen::Vector3f& d, Material m) {
  const int i = static_cast<int>(vertices.size());
  vertices.insert(vertices.end(), {a, b, c, d});
  triangles.emplace_back(i, i + 1, i + 2);
  triangles.emplace_back(i, i + 2, i + 3);
  materials.push_back(m);
  materials.push_back(m);
}

void TriangleMesh::Transform(const Eigen::Isometry3f& pose) {
  for (Eigen::Vector3f& v : vertices) v = pose * v;
}

TriangleMesh Box(const Eigen::Vector3f& size, const Eigen::Isometry3f& pose, Material m) {
  const float x = size.x() / 2;
  const float y = size.y() / 2;
  const float z = size.z();
  const Eigen::Vector3f c[8] = {{-x, -y, 0}, {x, -y, 0}, {x, y, 0}, {-x, y, 0},
                                {-x, -y, z}, {x, -y, z}, {x, y, z}, {-x, y, z}};
  TriangleMesh mesh;
  mesh.AddQuad(c[0], c[3], c[2], c[1], m);  // bottom
  mesh.AddQuad(c[4], c[5], c[6], c[7], m);  // top
  mesh.AddQuad(c[0], c[1], c[5], c[4], m);
  mesh.AddQuad(c[1], c[2], c[6], c[5], m);
  mesh.AddQuad(c[2], c[3], c[7], c[6], m);
  mesh.AddQuad(c[3], c[0], c[4], c[7], m);
  mesh.Transform(pose);
  return mesh;
}

TriangleMesh Cylinder(float radius, float height, int segments, const Eigen::Isometry3f& pose,
                      Material m) {
  TriangleMesh mesh;
  for (int i = 0; i < segments; ++i) {
    const float a0 = 2.0f * static_cast<float>(M_PI) * i / segments;
    const float a1 = 2.0f * static_cast<float>(M_PI) * (i + 1) / segments;
    const Eigen::Vector3f p0(radius * std::cos(a0), radius * std::sin(a0), 0);
    const Eigen::Vector3f p1(radius * std::cos(a1), radius * std::sin(a1), 0);
    const Eigen::Vector3f up(0, 0, height);
    mesh.AddQuad(p0, p1, p1 + up, p0 + up, m);
    mesh.AddTriangle(up, p0 + up, p1 + up, m);
  }
  mesh.Transform(pose);
  return mesh;
}

TriangleMesh Blob(const Eigen::Vector3f& centre, float radius, float z_scale, Material m) {
  // Octahedron faces, each split into four; vertices pushed onto the sphere.
  const Eigen::Vector3f v[6] = {{1, 0, 0},  {-1, 0, 0}, {0, 1, 0},
                                {0, -1, 0}, {0, 0, 1},  {0, 0, -1}};
  const int faces[8][3] = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4},
                           {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  auto place = [&](const Eigen::Vector3f& d) {
    const Eigen::Vector3f u = d.normalized() * radius;
    return Eigen::Vector3f(centre.x() + u.x(), centre.y() + u.y(), centre.z() + u.z() * z_scale);
  };
  TriangleMesh mesh;
  for (const auto& f : faces) {
    const Eigen::Vector3f a = v[f[0]], b = v[f[1]], c = v[f[2]];
    const Eigen::Vector3f ab = (a + b) / 2, bc = (b + c) / 2, ca = (c + a) / 2;
    mesh.AddTriangle(place(a), place(ab), place(ca), m);
    mesh.AddTriangle(place(ab), place(b), place(bc), m);
    mesh.AddTriangle(place(ca), place(bc), place(c), m);
    mesh.AddTriangle(place(ab), place(bc), place(ca), m);
  }
  return mesh;
}

}  // namespace lidarcast::sim
