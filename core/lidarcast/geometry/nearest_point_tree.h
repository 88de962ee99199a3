// Exact nearest-point search over a fixed 3D cloud, made for the millions of queries of Chamfer
// distances. A KD-tree (sliding-midpoint splits, leaves of at most 16 points) whose nodes keep
// their children's tight bounding boxes and whose leaves hold their points side by side, one
// array per coordinate. NearestAll() searches a whole leaf of another such tree at once: one
// descent for 16 neighbouring queries and 16 x 16 distances per pair of leaves, in 8-lane
// vectors. Distances are screened in float and confirmed in double, so each answer is a nearest
// point by the double metric. core/bench/chamfer_bench.cc times it against nanoflann
// (PointKdTree).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "lidarcast/geometry/point_kd_tree.h"

namespace lidarcast {

class NearestPointTree {
 public:
  static constexpr int kLeafSize = 32;

  // Copies the points; they need not outlive the tree.
  explicit NearestPointTree(const std::vector<Eigen::Vector3f>& points);

  size_t size() const { return index_.size(); }
  // A nearest point to query by the squared distance of the points cast to double (its index
  // into the points given, and that distance); index -1 when the tree is empty.
  Neighbor Nearest(const Eigen::Vector3f& query) const;
  // For every point of `queries` (by its index there), the index of a nearest point of this
  // tree, as Nearest() would find it, on up to `threads` threads (0: all cores). Empty when this
  // tree is.
  std::vector<int32_t> NearestAll(const NearestPointTree& queries, int threads = 0) const;

 private:
  struct Box {
    float low[3], high[3];
  };
  // A child is a node, or a leaf (index into leaves_) when kLeafFlag is set.
  static constexpr uint32_t kLeafFlag = 1u << 31;
  struct Node {
    Box box[2];
    uint32_t child[2];
  };
  struct Leaf {
    uint32_t begin, count;
    Box box;
  };
  struct BuildPoint;
  struct Queries;

  uint32_t Build(std::vector<BuildPoint>& points, uint32_t begin, uint32_t end, const Box& box,
                 int depth);
  // The nearest points of up to kLeafSize queries; slots are leaf-order positions.
  void Search(Queries& queries, int32_t* slots) const;

  std::vector<Node> nodes_;
  std::vector<Leaf> leaves_;
  uint32_t root_ = 0;
  // Leaf order, followed by kLeafSize NaN (no distance test passes them), so that a leaf's
  // points can always be read as kLeafSize lanes: lanes past its end hold other points of the
  // cloud, which are as good candidates as any.
  std::vector<float> x_, y_, z_;
  std::vector<int32_t> index_;  // each leaf-order point's index into the points given
};

}  // namespace lidarcast
