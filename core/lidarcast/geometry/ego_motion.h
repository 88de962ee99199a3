// Ego-motion between two scans: from known poses, or by point-to-plane ICP on voxel-downsampled
// clouds (nanoflann nearest neighbours, Huber-weighted Gauss-Newton).
#pragma once

#include "absl/status/statusor.h"
#include "lidarcast/geometry/point_cloud.h"
#include "lidarcast/geometry/pose.h"

namespace lidarcast {

struct IcpOptions {
  double voxel_m = 0.5;  // the older scan's (the target's) voxels
  // The newer scan's voxels, coarser as in KISS-ICP: fewer correspondences to search per
  // iteration for about the same motion (docs/PERFORMANCE.md, issue 15). 0: voxel_m.
  double source_voxel_m = 1.0;
  int threads = 0;  // for the normals and the correspondences (0: the hardware threads)
  int max_iterations = 30;
  double max_correspondence_m = 2.0;
  double huber_m = 0.2;
  int normal_neighbors = 10;
  double converged_step = 1e-5;  // stop when the update is smaller (rad and m)
  // How a window of scans without poses is placed (predict/window_motion.h): false: its scans
  // registered in order by ScanOdometry (scan_odometry.h), as a session's are; true: ICP of the
  // newest pair alone with these options, its motion chained backwards (the older method, kept
  // for comparison).
  bool newest_pair_only = false;
};

struct IcpResult {
  Pose motion = Pose::Identity();  // maps points of `newer` into the frame of `older`
  int iterations = 0;
  int correspondences = 0;
  double rms_residual_m = 0.0;
};

// The pose of `newer`'s sensor in `older`'s frame, starting from `initial`.
absl::StatusOr<IcpResult> EstimateMotionIcp(const PointCloud& newer, const PointCloud& older,
                                            const Pose& initial = Pose::Identity(),
                                            const IcpOptions& options = {});

// From world poses: older^-1 * newer.
Pose RelativeMotion(const Pose& older, const Pose& newer);

// Keeps one point (the centroid) per voxel.
PointCloud VoxelDownsample(const PointCloud& cloud, double voxel_m);

}  // namespace lidarcast
