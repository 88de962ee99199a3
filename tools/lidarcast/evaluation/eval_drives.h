// The drives lidarcast-eval measures: their scans as range images, where the scans are placed
// (the drive's poses, or its scans' own odometry) and the windows over them.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "lidarcast/cli/dataset_list.h"
#include "lidarcast/drive/recorded_drive.h"
#include "lidarcast/evaluation/eval_options.h"
#include "lidarcast/evaluation/eval_setup.h"
#include "lidarcast/geometry/driving_regime.h"
#include "lidarcast/geometry/pose.h"

namespace lidarcast {

struct EvalDrive {
  std::string name;  // "sequence", or "root/sequence" when several roots are measured
  std::string root;
  std::string id;  // the sequence id, or the drive's file or folder name
  RecordedDrive seq;
  std::vector<std::vector<float>> ranges;        // at the model's size: its input
  std::vector<std::vector<float>> truth_ranges;  // at the evaluation's size: truth, baselines
  std::vector<Pose> poses;                       // LiDAR poses, or empty
  // Frame f + 1 in frame f's coordinates: from the drive's poses where it has them (even with
  // --icp), else from the session odometry of its scans. What the windows' regimes are read from.
  std::vector<Pose> frame_motions;
  double period_s = 0.1;
};

struct EvalDrives {
  std::vector<EvalDrive> data;
  std::vector<std::pair<size_t, int>> windows;  // (drive, first frame)
  std::string split_name;
  double odometry_seconds = 0;
  int64_t odometry_scans = 0;
};

// The drive's scan period: the median gap between its timestamps, else 10 Hz.
double DrivePeriod(const RecordedDrive& drive);

// Frame f + 1 in frame f's coordinates, for each f.
std::vector<Pose> ConsecutiveMotions(const std::vector<Pose>& poses);

// The regime of the window of `frames` frames from `first` on.
DrivingRegime WindowRegime(const EvalDrive& drive, int first, int frames);

// Projects the drive's scans, places them, and adds the drive and its complete windows.
absl::Status AddEvalDrive(const EvalOptions& options, const EvalSetup& setup, ListedDrive listed,
                          EvalDrives* drives);

// Every drive of options.dataset; INVALID_ARGUMENT when the split has no complete window.
absl::StatusOr<EvalDrives> LoadEvalDrives(const EvalOptions& options, const EvalSetup& setup);

}  // namespace lidarcast
