// What lidarcast-train-fusion is asked to do (its flags, as plain values) and the training
// settings checked and derived from that.
#pragma once

#include <string>

#include "absl/status/statusor.h"
#include "lidarcast/drive/recorded_drive.h"
#include "lidarcast/train/fusion_training.h"

namespace lidarcast {

// One field per flag of lidarcast-train-fusion, with the flags' defaults (the sensor is apart).
struct TrainFusionOptions {
  std::string drives;
  std::string out = "fusion.lcm";
  std::string out_dir = "fusion-out";
  bool lodo = true;
  bool fallback = true;
  std::string hidden = "32,32";
  int iterations = 600;
  int batch = 8192;
  double lr = 3e-3;
  double empty_cost = 1.0;
  double empty_cost_relative = 0.0;
  int lodo_windows = 0;
  double max_distance = 4.0;
  int max_windows = 8;
  int pixels_per_step = 8192;
  int constant_velocity_steps = 0;
  double constant_velocity_below = 0;
  double newest_within = 0;
  int full_choice_weight = 1;
  int seed = 1;
  std::string data_note;
  DriveOptions drive;  // how to read the drives (ROS bag topics and frame)
};

// The examples' and the selector's training settings, and the selector's rules
// (FusionSelector's constant_velocity_steps, constant_velocity_below_m and newest_within_m).
struct TrainingSettings {
  FusionExampleOptions examples;
  SelectorTrainingOptions selector;
  int cv_steps = 0;
  float cv_below = 0;
  float newest_within = 0;
};

// The rules of `settings` set on a trained selector.
void ApplySelectorRules(const TrainingSettings& settings, FusionSelector* selector);

// Fails, naming the flags, where a value is out of range.
absl::StatusOr<TrainingSettings> TrainingSettingsFrom(const TrainFusionOptions& options);

}  // namespace lidarcast
