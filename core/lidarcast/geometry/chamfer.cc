#include "lidarcast/geometry/chamfer.h"

#include <limits>
#include <numeric>
#include <random>
#include <thread>

#include "absl/strings/str_cat.h"
#include "lidarcast/base/parallel_for.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/geometry/point_kd_tree.h"

namespace lidarcast {
namespace {

using Points = std::vector<Eigen::Vector3f>;

absl::Status CheckNonEmpty(const Points& pred, const Points& gt) {
  if (pred.empty() || gt.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("Chamfer distance needs two non-empty clouds, got ", pred.size(), " and ",
                     gt.size(), " points"));
  }
  return absl::OkStatus();
}

double SquaredDistance(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
  return (a.cast<double>() - b.cast<double>()).squaredNorm();
}

// Mean over `from` of the squared distance to the nearest point of `to`, found by `nearest`.
template <typename NearestFn>
double MeanNearest(const Points& from, int threads, NearestFn nearest) {
  const int blocks = internal::ResolveThreads(threads);
  std::vector<double> partial(blocks, 0.0);
  internal::ParallelFor(static_cast<int64_t>(from.size()), blocks, 2048,
                        [&](int64_t begin, int64_t end, int block) {
                          double sum = 0.0;
                          for (int64_t i = begin; i < end; ++i) sum += nearest(from[i]);
                          partial[block] = sum;
                        });
  return std::accumulate(partial.begin(), partial.end(), 0.0) / static_cast<double>(from.size());
}

ChamferResult MakeResult(double pred_to_gt, double gt_to_pred, const Points& pred,
                         const Points& gt) {
  ChamferResult r;
  r.pred_to_gt = pred_to_gt;
  r.gt_to_pred = gt_to_pred;
  r.distance = pred_to_gt + gt_to_pred;
  r.pred_points = static_cast<int64_t>(pred.size());
  r.gt_points = static_cast<int64_t>(gt.size());
  return r;
}

auto ExactTo(const Points& cloud, const PointKdTree& tree) {
  return [&cloud, &tree](const Eigen::Vector3f& q) {
    return SquaredDistance(q, cloud[tree.Nearest(q).index]);
  };
}

}  // namespace

ChamferTarget::ChamferTarget(Points points)
    : points_(std::make_unique<Points>(std::move(points))),
      tree_(std::make_unique<PointKdTree>(*points_)) {}
ChamferTarget::~ChamferTarget() = default;
ChamferTarget::ChamferTarget(ChamferTarget&&) noexcept = default;
ChamferTarget& ChamferTarget::operator=(ChamferTarget&&) noexcept = default;

absl::StatusOr<ChamferResult> ChamferDistance(const ChamferTarget& pred, const ChamferTarget& gt,
                                              const ChamferOptions& options) {
  LIDARCAST_RETURN_IF_ERROR(CheckNonEmpty(pred.points(), gt.points()));
  const double p2g = MeanNearest(pred.points(), options.threads, ExactTo(gt.points(), *gt.tree_));
  const double g2p = MeanNearest(gt.points(), options.threads, ExactTo(pred.points(), *pred.tree_));
  return MakeResult(p2g, g2p, pred.points(), gt.points());
}

absl::StatusOr<ChamferResult> ChamferDistance(const Points& pred, const ChamferTarget& gt,
                                              const ChamferOptions& options) {
  LIDARCAST_RETURN_IF_ERROR(CheckNonEmpty(pred, gt.points()));
  return ChamferDistance(ChamferTarget(pred), gt, options);
}

absl::StatusOr<ChamferResult> ChamferDistance(const Points& pred, const Points& gt,
                                              const ChamferOptions& options) {
  LIDARCAST_RETURN_IF_ERROR(CheckNonEmpty(pred, gt));
  // Build both trees at once; each build is single-threaded inside nanoflann.
  std::unique_ptr<ChamferTarget> pred_target;
  std::thread builder([&] { pred_target = std::make_unique<ChamferTarget>(pred); });
  const ChamferTarget gt_target(gt);
  builder.join();
  return ChamferDistance(*pred_target, gt_target, options);
}

absl::StatusOr<ChamferResult> BruteForceChamferDistance(const Points& pred, const Points& gt,
                                                        const ChamferOptions& options) {
  LIDARCAST_RETURN_IF_ERROR(CheckNonEmpty(pred, gt));
  auto brute_to = [](const Points& cloud) {
    return [&cloud](const Eigen::Vector3f& q) {
      double best = std::numeric_limits<double>::infinity();
      for (const Eigen::Vector3f& p : cloud) best = std::min(best, SquaredDistance(q, p));
      return best;
    };
  };
  const double p2g = MeanNearest(pred, options.threads, brute_to(gt));
  const double g2p = MeanNearest(gt, options.threads, brute_to(pred));
  return MakeResult(p2g, g2p, pred, gt);
}

Points SamplePoints(const Points& points, int64_t n, uint64_t seed) {
  if (n >= static_cast<int64_t>(points.size())) return points;
  std::vector<int64_t> order(points.size());
  std::iota(order.begin(), order.end(), 0);
  std::mt19937_64 rng(seed);
  // Partial Fisher-Yates; the modulo keeps the draw identical on every standard library.
  for (int64_t i = 0; i < n; ++i) {
    const uint64_t span = static_cast<uint64_t>(order.size() - i);
    std::swap(order[i], order[i + static_cast<int64_t>(rng() % span)]);
  }
  Points sample;
  sample.reserve(n);
  for (int64_t i = 0; i < n; ++i) sample.push_back(points[order[i]]);
  return sample;
}

absl::StatusOr<ChamferResult> SampledChamferDistance(const Points& pred, const Points& gt,
                                                     int64_t n, uint64_t seed,
                                                     const ChamferOptions& options) {
  if (n <= 0) return absl::InvalidArgumentError("sampled Chamfer distance needs n > 0");
  return ChamferDistance(SamplePoints(pred, n, seed), SamplePoints(gt, n, seed + 1), options);
}

}  // namespace lidarcast
