// What lidarcast-loadtest is asked to do: its own flags as plain values (the connection's and
// the session's are client_flags.h's), and their checks.
#pragma once

#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "lidarcast/client_tools/scan_hooks.h"
#include "lidarcast/drive/recorded_drive.h"

namespace lidarcast::client {

struct LoadOptions {
  std::string dataset;  // comma-separated dataset roots or drives
  int sensors = 4;
  double rate = 10;  // scans per second per sensor
  double duration_s = 10;
  double warmup_s = 2;
  int frames_per_sensor = 60;
  std::string mode = "stream";
  double budget_ms = 100;
  std::string metrics_url;
  bool sweep = false;
  int sweep_max = 64;
  std::string json_out = "out/loadtest.json";
  std::string report;
  std::string sensor_prefix = "load";
  double disconnect_every_s = 0;
  DriveOptions drive;
  ScanPosesOf scan_poses;      // --send_poses
  ScanDropperFor dropper_for;  // --drop_rate, --drop_burst, --drop_seed
};

enum class LoadMode { kStream, kUnary };

// "stream" (StreamPredict) or "unary" (PredictNext).
absl::StatusOr<LoadMode> ParseLoadMode(absl::string_view mode);

// The checks made before connecting: a positive rate and a dropper that can be made.
absl::Status ValidateLoadOptions(const LoadOptions& options);

}  // namespace lidarcast::client
