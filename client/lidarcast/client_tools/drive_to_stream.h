// The drive lidarcast-client streams, loaded before the first scan goes: its scans, with their
// poses (--send_poses) and timestamps (--drive_timestamps) where it has them.
#pragma once

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "lidarcast/client_tools/client_tool_options.h"
#include "lidarcast/client_tools/scan_hooks.h"
#include "lidarcast/drive/recorded_drive.h"

namespace lidarcast::client {

struct DriveToStream {
  int frames = 0;
  std::vector<Pose> poses;      // empty, or one per frame of the drive
  std::vector<int64_t> stamps;  // empty, or one per frame of the drive
  std::vector<PointCloud> scans;
};

// The first `frames` scans of `drive` (0: all).
absl::StatusOr<DriveToStream> DriveToStreamFrom(const RecordedDrive& drive, int frames,
                                                bool drive_timestamps, const ScanPosesOf& poses_of);

// Opens `options.sequence` and loads it.
absl::StatusOr<DriveToStream> LoadDriveToStream(const ClientToolOptions& options);

// The timestamp of scan `frame`: the drive's, else `frame` periods from the start.
int64_t ScanTimestampUs(const DriveToStream& drive, int frame, int64_t period_us);

}  // namespace lidarcast::client
