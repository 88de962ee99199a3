// Exact nearest-neighbour search over a 3D point set (a nanoflann KD-tree). Distances are
// evaluated in double precision.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <vector>

namespace lidarcast {

struct Neighbor {
  int32_t index = -1;
  double squared_distance = 0.0;
};

class PointKdTree {
 public:
  // Keeps a reference to points: they must outlive the tree and not change.
  explicit PointKdTree(const std::vector<Eigen::Vector3f>& points);
  ~PointKdTree();
  PointKdTree(const PointKdTree&) = delete;
  PointKdTree& operator=(const PointKdTree&) = delete;

  size_t size() const;
  // The closest point to query; index -1 when the tree is empty.
  Neighbor Nearest(const Eigen::Vector3f& query) const;
  // The k closest points, nearest first (fewer when the tree holds fewer).
  std::vector<Neighbor> Knn(const Eigen::Vector3f& query, int k) const;
  // Nearest() for every query, on up to `threads` threads (0: all cores).
  std::vector<Neighbor> NearestAll(const std::vector<Eigen::Vector3f>& queries,
                                   int threads = 0) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace lidarcast
