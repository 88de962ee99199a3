// Chamfer distance as the reference defines it: the mean squared distance from each predicted
// point to its nearest ground-truth point plus the same from ground truth to prediction.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <vector>

#include "absl/status/statusor.h"

namespace lidarcast {

struct ChamferResult {
  double distance = 0.0;    // pred_to_gt + gt_to_pred, in m^2
  double pred_to_gt = 0.0;  // mean over predicted points of the squared nearest distance
  double gt_to_pred = 0.0;
  int64_t pred_points = 0;
  int64_t gt_points = 0;
};

struct ChamferOptions {
  int threads = 0;  // 0: all cores
};

// Exact, through KD-trees. Both clouds must be non-empty.
absl::StatusOr<ChamferResult> ChamferDistance(const std::vector<Eigen::Vector3f>& pred,
                                              const std::vector<Eigen::Vector3f>& gt,
                                              const ChamferOptions& options = {});

class NearestPointTree;
struct PredictionWithCells;

// A ground-truth cloud with its KD-tree, built once, so that many predictions can be measured
// against it (an evaluation compares every method with the same truth).
class ChamferTarget {
 public:
  explicit ChamferTarget(std::vector<Eigen::Vector3f> points);
  ~ChamferTarget();
  ChamferTarget(ChamferTarget&&) noexcept;
  ChamferTarget& operator=(ChamferTarget&&) noexcept;
  const std::vector<Eigen::Vector3f>& points() const { return *points_; }

 private:
  friend absl::StatusOr<ChamferResult> ChamferDistance(const ChamferTarget& pred,
                                                       const ChamferTarget& gt,
                                                       const ChamferOptions& options);
  friend std::vector<absl::StatusOr<ChamferResult>> ChamferDistances(
      const std::vector<PredictionWithCells>& predictions, const ChamferTarget& gt,
      const ChamferOptions& options);
  std::unique_ptr<std::vector<Eigen::Vector3f>> points_;
  std::unique_ptr<NearestPointTree> tree_;
};

// The same as above, with the truth's tree reused.
absl::StatusOr<ChamferResult> ChamferDistance(const std::vector<Eigen::Vector3f>& pred,
                                              const ChamferTarget& gt,
                                              const ChamferOptions& options = {});

// The same with both trees built beforehand (an evaluation builds them side by side).
absl::StatusOr<ChamferResult> ChamferDistance(const ChamferTarget& pred, const ChamferTarget& gt,
                                              const ChamferOptions& options = {});

// A prediction for ChamferDistances: its tree and, for each of its points, a cell id, ascending
// (a reprojected range image's pixels), or no cells.
struct PredictionWithCells {
  const ChamferTarget* target = nullptr;
  const std::vector<int32_t>* cells = nullptr;
};

// Several predictions against one truth, each result bit for bit ChamferDistance(*target, gt,
// options), with the work shared where predictions share points (methods choosing among the
// same candidates, as the fusion model does): a point equal to one of an earlier prediction in
// the same cell reuses its distance to the truth. An invalid prediction (empty, cells of the
// wrong size or not ascending) gets InvalidArgument and leaves the others alone.
std::vector<absl::StatusOr<ChamferResult>> ChamferDistances(
    const std::vector<PredictionWithCells>& predictions, const ChamferTarget& gt,
    const ChamferOptions& options = {});

// The same by comparing every pair: O(N M), for tests and benchmarks.
absl::StatusOr<ChamferResult> BruteForceChamferDistance(const std::vector<Eigen::Vector3f>& pred,
                                                        const std::vector<Eigen::Vector3f>& gt,
                                                        const ChamferOptions& options = {});

// n points drawn without replacement (all of them when there are fewer), deterministic in seed.
std::vector<Eigen::Vector3f> SamplePoints(const std::vector<Eigen::Vector3f>& points, int64_t n,
                                          uint64_t seed);

// The paper's sampled variant: n points of each side, then the exact distance.
absl::StatusOr<ChamferResult> SampledChamferDistance(const std::vector<Eigen::Vector3f>& pred,
                                                     const std::vector<Eigen::Vector3f>& gt,
                                                     int64_t n, uint64_t seed,
                                                     const ChamferOptions& options = {});

}  // namespace lidarcast
