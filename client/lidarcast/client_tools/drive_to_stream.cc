#include "lidarcast/client_tools/drive_to_stream.h"

#include <algorithm>
#include <utility>

#include "lidarcast/base/status_macros.h"

namespace lidarcast::client {

absl::StatusOr<DriveToStream> DriveToStreamFrom(const RecordedDrive& drive, int frames,
                                                bool drive_timestamps,
                                                const ScanPosesOf& poses_of) {
  DriveToStream d;
  d.frames = frames > 0 ? std::min(frames, drive.num_frames()) : drive.num_frames();
  d.poses = PosesOf(poses_of, drive);
  if (drive_timestamps && drive.has_timestamps()) d.stamps = drive.timestamps_us();
  for (int i = 0; i < d.frames; ++i) {
    LIDARCAST_ASSIGN_OR_RETURN(PointCloud scan, drive.Scan(i));
    d.scans.push_back(std::move(scan));
  }
  return d;
}

absl::StatusOr<DriveToStream> LoadDriveToStream(const ClientToolOptions& options) {
  LIDARCAST_ASSIGN_OR_RETURN(RecordedDrive drive,
                             OpenRecordedDrive(options.sequence, options.drive));
  return DriveToStreamFrom(drive, options.frames, options.drive_timestamps, options.scan_poses);
}

int64_t ScanTimestampUs(const DriveToStream& drive, int frame, int64_t period_us) {
  return frame < static_cast<int>(drive.stamps.size()) ? drive.stamps[frame]
                                                       : static_cast<int64_t>(frame) * period_us;
}

}  // namespace lidarcast::client
