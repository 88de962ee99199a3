// Triangle meshes of the simulated world and the primitives they are built from.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "lidarcast/sim/material.h"

namespace lidarcast::sim {

struct TriangleMesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector3i> triangles;
  std::vector<Material> materials;  // one per triangle

  size_t triangle_count() const { return triangles.size(); }
  void Append(const TriangleMesh& other);
  void AddTriangle(const Eigen::Vector3f& a, const Eigen::Vector3f& b, const Eigen::Vector3f& c,
                   Material m);
  void AddQuad(const Eigen::Vector3f& a, const Eigen::Vector3f& b, const Eigen::Vector3f& c,
               const Eigen::Vector3f& d, Material m);
  void Transform(const Eigen::Isometry3f& pose);
};

// An axis-aligned box of the given size whose bottom face is centred on the origin, turned by
// `pose` (so pose places the centre of the bottom face).
TriangleMesh Box(const Eigen::Vector3f& size, const Eigen::Isometry3f& pose, Material m);
// A vertical cylinder of `segments` sides from z = 0 to z = height, placed by pose.
TriangleMesh Cylinder(float radius, float height, int segments, const Eigen::Isometry3f& pose,
                      Material m);
// An icosphere-like blob (octahedron subdivided once) of radius r scaled in z by z_scale.
TriangleMesh Blob(const Eigen::Vector3f& centre, float radius, float z_scale, Material m);

}  // namespace lidarcast::sim
