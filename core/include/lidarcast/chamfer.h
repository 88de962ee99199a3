// Chamfer distance as the reference defines it: the mean squared distance from each predicted
// point to its nearest ground-truth point plus the same from ground truth to prediction.
#pragma once

#include <Eigen/Core>
#include <cstdint>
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
