// What lidarcast-client is asked to do: its own flags as plain values (the connection's and the
// session's are client_flags.h's), and their checks.
#pragma once

#include <string>

#include "absl/status/status.h"
#include "lidarcast/client_tools/scan_hooks.h"
#include "lidarcast/drive/recorded_drive.h"

namespace lidarcast::client {

struct ClientToolOptions {
  bool health = false;
  bool info = false;
  std::string sequence;  // the drive to stream
  bool drive_timestamps = true;
  int frames = 0;    // 0: all
  double rate = 10;  // scans per second; 0: as fast as the server answers
  std::string sensor_id = "client-0";
  std::string out;  // folder for the predicted clouds; empty: none written
  std::string format = "bin";
  std::string json_out;  // empty: <out>/client_summary.json
  std::string bev_png;
  int bev_frame = -1;  // -1: the middle one
  DriveOptions drive;
  ScanPosesOf scan_poses;      // --send_poses
  ScanDropperFor dropper_for;  // --drop_rate, --drop_burst, --drop_seed
};

// The checks made before streaming: the prediction files' format is bin or ply.
absl::Status ValidateClientToolOptions(const ClientToolOptions& options);

// Where the summary JSON goes: --json_out, else <out>/client_summary.json, else nowhere ("").
std::string SummaryJsonPath(const ClientToolOptions& options);

}  // namespace lidarcast::client
