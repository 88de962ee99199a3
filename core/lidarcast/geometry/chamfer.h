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

class PointKdTree;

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
  std::unique_ptr<std::vector<Eigen::Vector3f>> points_;  // stable: the tree refers to it
  std::unique_ptr<PointKdTree> tree_;
};

// The same as above, with the truth's tree reused.
absl::StatusOr<ChamferResult> ChamferDistance(const std::vector<Eigen::Vector3f>& pred,
                                              const ChamferTarget& gt,
                                              const ChamferOptions& options = {});

// The same with both trees built beforehand (an evaluation builds them side by side).
absl::StatusOr<ChamferResult> ChamferDistance(const ChamferTarget& pred, const ChamferTarget& gt,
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
