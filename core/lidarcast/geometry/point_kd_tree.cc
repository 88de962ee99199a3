#include "lidarcast/geometry/point_kd_tree.h"

#include <nanoflann.hpp>

#include "lidarcast/base/parallel_for.h"

namespace lidarcast {
namespace {

// nanoflann 1.5 renamed SearchParams (Debian 12 has 1.4.2, Debian 13 1.7).
#if NANOFLANN_VERSION >= 0x150
const nanoflann::SearchParameters kSearchParams;
#else
const nanoflann::SearchParams kSearchParams;
#endif

}  // namespace

namespace {

struct PointsAdaptor {
  const std::vector<Eigen::Vector3f>& points;
  size_t kdtree_get_point_count() const { return points.size(); }
  float kdtree_get_pt(size_t i, size_t dim) const { return points[i][static_cast<int>(dim)]; }
  template <class Box>
  bool kdtree_get_bbox(Box& /*box*/) const {
    return false;
  }
};

// float coordinates, double distances: the search is exact for the double metric.
using Tree =
    nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, PointsAdaptor, double>,
                                        PointsAdaptor, 3, uint32_t>;

constexpr int kLeafSize = 16;

}  // namespace

struct PointKdTree::Impl {
  explicit Impl(const std::vector<Eigen::Vector3f>& points)
      : adaptor{points}, tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(kLeafSize)) {}
  PointsAdaptor adaptor;
  Tree tree;
};

PointKdTree::PointKdTree(const std::vector<Eigen::Vector3f>& points)
    : impl_(std::make_unique<Impl>(points)) {}

PointKdTree::~PointKdTree() = default;

size_t PointKdTree::size() const { return impl_->adaptor.points.size(); }

Neighbor PointKdTree::Nearest(const Eigen::Vector3f& query) const {
  Neighbor result;
  if (size() == 0) return result;
  uint32_t index = 0;
  double distance = 0.0;
  nanoflann::KNNResultSet<double, uint32_t> set(1);
  set.init(&index, &distance);
  impl_->tree.findNeighbors(set, query.data(), kSearchParams);
  result.index = static_cast<int32_t>(index);
  result.squared_distance = distance;
  return result;
}

std::vector<Neighbor> PointKdTree::Knn(const Eigen::Vector3f& query, int k) const {
  const size_t n = std::min<size_t>(static_cast<size_t>(std::max(0, k)), size());
  std::vector<uint32_t> index(n);
  std::vector<double> distance(n);
  std::vector<Neighbor> out;
  if (n == 0) return out;
  nanoflann::KNNResultSet<double, uint32_t> set(n);
  set.init(index.data(), distance.data());
  impl_->tree.findNeighbors(set, query.data(), kSearchParams);
  for (size_t i = 0; i < set.size(); ++i)
    out.push_back({static_cast<int32_t>(index[i]), distance[i]});
  return out;
}

std::vector<Neighbor> PointKdTree::NearestAll(const std::vector<Eigen::Vector3f>& queries,
                                              int threads) const {
  std::vector<Neighbor> out(queries.size());
  internal::ParallelFor(static_cast<int64_t>(queries.size()), threads, 4096,
                        [&](int64_t begin, int64_t end, int) {
                          for (int64_t i = begin; i < end; ++i) out[i] = Nearest(queries[i]);
                        });
  return out;
}

}  // namespace lidarcast
