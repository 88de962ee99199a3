// A sensor's odometry from its scans alone, the method of KISS-ICP (Vizzo et al., RA-L 2023):
// each scan, as it arrives, is registered once against a local voxel map of the scans before
// it (VoxelMap), starting from the constant-velocity guess, by point-to-point ICP with a robust
// kernel whose scale follows an adaptive threshold (how far the guesses have been off so far);
// then it joins the map. Poses are in the first scan's frame.
#pragma once

#include <vector>

#include "absl/status/status.h"
#include "lidarcast/geometry/point_cloud.h"
#include "lidarcast/geometry/pose.h"
#include "lidarcast/geometry/voxel_map.h"

namespace lidarcast {

struct OdometryOptions {
  double max_range_m = 100.0;  // points beyond are left out, and map voxels beyond dropped
  double min_range_m = 0.0;
  double voxel_m = 1.0;  // the map's voxels (KISS-ICP: max range / 100)
  int max_points_per_voxel = 20;
  // The adaptive threshold: its value before any motion was seen, and the smallest deviation
  // from the guess that counts as one.
  double initial_threshold_m = 2.0;
  double min_motion_m = 0.1;
  // A bound on one scan's work: registration converges in 5-35 iterations on the development
  // drives (KISS-ICP allows 500; a few scans oscillate and never meet converged_step).
  int max_iterations = 50;
  // A registration in which fewer than this share of the scan's points found a correspondence
  // lost track (the sensor jumped: a replayed drive starting over, a scan of somewhere else); the
  // odometry starts over there. Tracking, 85-100% find one.
  double min_inlier_share = 0.5;
  // This many scans in a row that end at max_iterations also lost track (a jump the inliers did
  // not show: the scan found a wrong place in the map, which its points then spoil); 0: never.
  int max_unconverged_scans = 3;
  // Where, at the constant-velocity guess, fewer of the scan's points find a correspondence than
  // this share of the share the scan before ended with, the motion changed abruptly (a sudden
  // stop, a replayed drive turning round): registration then starts from whichever of the
  // constant-velocity guess, standing still and the newest motion reversed more points agree
  // with. Tracking, the share at the guess stays within a few percent of the one before; 0: never.
  double restart_guess_below = 0.9;
  double converged_step = 1e-4;  // stop when the update is smaller (rad and m together)
  int threads = 1;               // for the correspondences (0: all cores)
  // Residuals along the map's local plane normal where the nearest point's voxel is planar (else
  // point to point); false: point to point everywhere, as KISS-ICP.
  bool point_to_plane = true;

  absl::Status Validate() const;
};

struct OdometryStep {
  Pose pose = Pose::Identity();  // the scan's sensor in the first scan's frame
  bool registered = false;       // false: too few points, the pose is the constant-motion guess
  bool restarted = false;        // it lost track and started over here: the pose is the identity
  int iterations = 0;
  int correspondences = 0;
  bool converged = false;  // within max_iterations
  // The guess registration started from: the constant-velocity guess, or one of the others where
  // too few points agreed with it (OdometryOptions::restart_guess_below).
  enum class Start { kConstantVelocity, kStanding, kReversed };
  Start start = Start::kConstantVelocity;
};

class ScanOdometry {
 public:
  explicit ScanOdometry(OdometryOptions options = {});

  // The next scan (sensor frame). An empty scan, or one with too few points to register (a
  // lost scan filled with nothing), takes the constant-motion guess and leaves the map as it is.
  // Where it loses track (OdometryStep::restarted) the poses start over from this scan.
  OdometryStep Register(const PointCloud& scan);

  int frames() const { return frames_; }
  const Pose& pose() const { return pose_; }
  const Pose& last_motion() const { return last_motion_; }  // newest in the one before's frame
  double threshold_m() const;
  const VoxelMap& map() const { return map_; }
  void Reset();

 private:
  // From `guess`; where fewer than min_first_correspondences points find one at the guess, gives
  // up there (*poor_start; the step's correspondences say how many did) and returns the guess.
  Pose Align(const std::vector<Eigen::Vector3f>& source, const Pose& guess, double threshold,
             int min_first_correspondences, OdometryStep* step, bool* poor_start) const;
  int Correspondences(const std::vector<Eigen::Vector3f>& source, const Pose& pose,
                      double threshold) const;

  OdometryOptions options_;
  VoxelMap map_;
  int frames_ = 0;
  Pose pose_ = Pose::Identity();
  Pose last_motion_ = Pose::Identity();
  int unconverged_scans_ = 0;   // in a row, up to the newest
  double last_share_ = 0.0;     // of the newest registered scan's points with a correspondence
  double deviation_sse_ = 0.0;  // the adaptive threshold's sum of squared deviations
  int deviation_samples_ = 0;
};

// The poses of a sequence of scans by a fresh ScanOdometry, oldest first, in the first one's
// frame.
std::vector<Pose> OdometryPoses(const std::vector<PointCloud>& scans,
                                const OdometryOptions& options = {});

}  // namespace lidarcast
