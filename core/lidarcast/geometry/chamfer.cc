#include "lidarcast/geometry/chamfer.h"

#include <algorithm>
#include <limits>
#include <numeric>
#include <random>
#include <thread>

#include "absl/strings/str_cat.h"
#include "lidarcast/base/parallel_for.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/geometry/nearest_point_tree.h"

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
                          for (int64_t i = begin; i < end; ++i) sum += nearest(from[i], i);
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

// For each point of `from`, the squared distance to the nearest point of `to`.
std::vector<double> NearestDistances(const Points& from, const NearestPointTree& from_tree,
                                     const Points& to, const NearestPointTree& to_tree,
                                     int threads) {
  const std::vector<int32_t> nearest = to_tree.NearestAll(from_tree, threads);
  std::vector<double> out(from.size());
  for (size_t i = 0; i < from.size(); ++i) out[i] = SquaredDistance(from[i], to[nearest[i]]);
  return out;
}

double MeanOf(const Points& from, const std::vector<double>& distances, int threads) {
  return MeanNearest(from, threads,
                     [&](const Eigen::Vector3f&, int64_t i) { return distances[i]; });
}

// Mean over the points of `from` of the squared distance to the nearest point of `to`.
double MeanNearestIn(const Points& from, const NearestPointTree& from_tree, const Points& to,
                     const NearestPointTree& to_tree, int threads) {
  return MeanOf(from, NearestDistances(from, from_tree, to, to_tree, threads), threads);
}

}  // namespace

ChamferTarget::ChamferTarget(Points points)
    : points_(std::make_unique<Points>(std::move(points))),
      tree_(std::make_unique<NearestPointTree>(*points_)) {}
ChamferTarget::~ChamferTarget() = default;
ChamferTarget::ChamferTarget(ChamferTarget&&) noexcept = default;
ChamferTarget& ChamferTarget::operator=(ChamferTarget&&) noexcept = default;

absl::StatusOr<ChamferResult> ChamferDistance(const ChamferTarget& pred, const ChamferTarget& gt,
                                              const ChamferOptions& options) {
  LIDARCAST_RETURN_IF_ERROR(CheckNonEmpty(pred.points(), gt.points()));
  const double p2g =
      MeanNearestIn(pred.points(), *pred.tree_, gt.points(), *gt.tree_, options.threads);
  const double g2p =
      MeanNearestIn(gt.points(), *gt.tree_, pred.points(), *pred.tree_, options.threads);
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

std::vector<absl::StatusOr<ChamferResult>> ChamferDistances(
    const std::vector<PredictionWithCells>& predictions, const ChamferTarget& gt,
    const ChamferOptions& options) {
  std::vector<absl::StatusOr<ChamferResult>> out(predictions.size(), ChamferResult{});
  // The predictions measured so far that have cells, with each point's distance to the truth.
  struct Measured {
    const Points* points;
    const std::vector<int32_t>* cells;
    std::vector<double> to_gt;
  };
  std::vector<Measured> measured;
  const Points& truth = gt.points();
  for (size_t k = 0; k < predictions.size(); ++k) {
    const PredictionWithCells& p = predictions[k];
    if (p.target == nullptr) {
      out[k] = absl::InvalidArgumentError("ChamferDistances: a prediction without a cloud");
      continue;
    }
    const Points& points = p.target->points();
    if (absl::Status st = CheckNonEmpty(points, truth); !st.ok()) {
      out[k] = st;
      continue;
    }
    const std::vector<int32_t>* cells = p.cells;
    if (cells != nullptr) {
      if (cells->size() != points.size()) {
        out[k] = absl::InvalidArgumentError(absl::StrCat("ChamferDistances: ", cells->size(),
                                                         " cells for ", points.size(), " points"));
        continue;
      }
      if (!std::is_sorted(cells->begin(), cells->end())) {
        out[k] = absl::InvalidArgumentError("ChamferDistances: cell ids must be ascending");
        continue;
      }
    }
    // Prediction to truth: reuse what an earlier prediction measured for the same point (both
    // in ascending cells: one merge pass each); search the rest one by one when they are few,
    // else all of them leaf by leaf.
    std::vector<double> to_gt(points.size(), -1.0);
    size_t missing = points.size();
    if (cells != nullptr && !measured.empty()) {
      for (const Measured& m : measured) {
        const std::vector<int32_t>& other = *m.cells;
        size_t j = 0;
        for (size_t i = 0; i < points.size(); ++i) {
          const int32_t cell = (*cells)[i];
          while (j < other.size() && other[j] < cell) ++j;
          for (size_t e = j; to_gt[i] < 0 && e < other.size() && other[e] == cell; ++e) {
            if ((*m.points)[e] == points[i]) to_gt[i] = m.to_gt[e];
          }
        }
      }
      missing = std::count(to_gt.begin(), to_gt.end(), -1.0);
    }
    if (missing * 4 > points.size()) {
      to_gt = NearestDistances(points, *p.target->tree_, truth, *gt.tree_, options.threads);
    } else if (missing > 0) {
      internal::ParallelFor(static_cast<int64_t>(points.size()),
                            internal::ResolveThreads(options.threads), 4096,
                            [&](int64_t begin, int64_t end, int) {
                              for (int64_t i = begin; i < end; ++i) {
                                if (to_gt[i] >= 0) continue;
                                const Eigen::Vector3f& q = points[i];
                                to_gt[i] = SquaredDistance(q, truth[gt.tree_->Nearest(q).index]);
                              }
                            });
    }
    const std::vector<double> to_pred =
        NearestDistances(truth, *gt.tree_, points, *p.target->tree_, options.threads);
    out[k] = MakeResult(MeanOf(points, to_gt, options.threads),
                        MeanOf(truth, to_pred, options.threads), points, truth);
    if (cells != nullptr) measured.push_back({&points, cells, std::move(to_gt)});
  }
  return out;
}

absl::StatusOr<ChamferResult> BruteForceChamferDistance(const Points& pred, const Points& gt,
                                                        const ChamferOptions& options) {
  LIDARCAST_RETURN_IF_ERROR(CheckNonEmpty(pred, gt));
  auto brute_to = [](const Points& cloud) {
    return [&cloud](const Eigen::Vector3f& q, int64_t) {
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
