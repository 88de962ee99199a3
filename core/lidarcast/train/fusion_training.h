// Training and measuring a fusion model's selector (fusion_selector.h) on real drives: for sampled
// pixels of every window, the features and what each choice costs (the squared distance of the
// candidate's point to the nearest true point of that future scan, or a fixed cost for leaving
// the pixel empty); a small per-pixel network trained to minimise the expected cost; and the
// Chamfer distance of its predictions against both baselines, window by window.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "lidarcast/drive/recorded_drive.h"
#include "lidarcast/geometry/driving_regime.h"
#include "lidarcast/geometry/pose.h"
#include "lidarcast/geometry/range_projector.h"
#include "lidarcast/model/fusion_selector.h"

namespace lidarcast {

// One drive: every frame at the sensor's full size.
struct FusionDrive {
  std::string name;
  std::vector<std::vector<float>> ranges;
  std::vector<Pose> poses;  // LiDAR poses, or empty
  // The scans' own odometry (ScanOdometry over the whole drive, in order, as a server session
  // registers a sensor's scans): where the windows "without poses" place their frames.
  std::vector<Pose> odometry_poses;
  double period_s = 0.1;  // the median step of times.txt, else 10 Hz
};

// Every scan of a recorded drive (a KITTI sequence, a PCD or PLY folder, a ROS bag).
absl::StatusOr<FusionDrive> LoadFusionDrive(const std::string& name, const RecordedDrive& recorded,
                                            const RangeProjector& projector);

struct FusionExampleOptions {
  int past_frames = 5;
  int future_frames = 5;
  int max_windows = 8;          // per drive and motion source, spread evenly over the drive
  int pixels_per_step = 8192;   // sampled among the pixels with a candidate
  float max_distance_m = 4.0f;  // a candidate's distance is capped here before squaring
  // What leaving a pixel empty costs: empty_cost_m2 plus empty_cost_relative times the mean cost
  // of the best candidate over the window's sampled pixels of that frame (errors grow with the
  // step, and so does what one more point must beat to lower the Chamfer distance).
  float empty_cost_m2 = 1.0f;
  float empty_cost_relative = 0.0f;
  bool with_poses = true;  // windows with the drive's poses (where it has them)
  bool with_icp = true;    // the same windows with the motion by ICP
  // The examples the served selector decides (FusionSelector's fields of the same names): in
  // predicted frames below constant_velocity_steps only the pixels without a constant-velocity
  // point are sampled, and windows whose newest motion is shorter than constant_velocity_below_m
  // give none, as constant velocity alone answers them. With constant_velocity_steps > 0 the
  // frames where the selector chooses every pixel sample full_choice_weight times
  // pixels_per_step (they alone teach the full choice).
  int constant_velocity_steps = 0;
  float constant_velocity_below_m = 0.0f;
  int full_choice_weight = 1;
  // FusionSelector::newest_within_m: the newest scan's points beyond it are no candidate.
  float newest_within_m = 0.0f;
  uint64_t seed = 1;
};

struct FusionExamples {
  int64_t rows = 0;
  std::vector<float> features;  // rows x kFusionFeatures
  // rows x 4: cv, rt, newest (squared distance, -1 where absent) and the empty pixel's cost
  std::vector<float> costs;
};

absl::StatusOr<FusionExamples> CollectFusionExamples(const FusionDrive& drive,
                                                     const RangeProjector& projector,
                                                     const FusionExampleOptions& options);

struct SelectorTrainingOptions {
  std::vector<int> hidden = {32, 32};
  int iterations = 600;
  int batch = 8192;
  double learning_rate = 3e-3;
  uint64_t seed = 1;
};

absl::StatusOr<FusionSelector> TrainFusionSelector(const std::vector<const FusionExamples*>& data,
                                                   const SelectorTrainingOptions& options);

inline constexpr int kFusionMethods = 3;  // fusion, constant velocity, ray tracing
const char* FusionMethodName(int method);

struct FusionWindowResult {
  int first_frame = 0;
  bool with_poses = false;
  // What the ego vehicle does over the window's past and future frames, from the drive's poses
  // (else its odometry), whichever motion the window was placed by.
  DrivingRegime regime;
  // [method][step], m^2; NaN where a method predicted no point at all
  std::array<std::vector<double>, kFusionMethods> chamfer;
};

// The drive's windows (all, or max_windows spread evenly), with its poses (with_poses, where it
// has them) or by ICP.
absl::StatusOr<std::vector<FusionWindowResult>> EvaluateFusion(
    const FusionDrive& drive, const RangeProjector& projector, const FusionSelector& selector,
    bool with_poses, int past_frames, int future_frames, int max_windows = 0,
    const std::function<void()>& on_window = {});

}  // namespace lidarcast
