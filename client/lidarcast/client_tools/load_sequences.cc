#include "lidarcast/client_tools/load_sequences.h"

#include <algorithm>
#include <string>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/client/client.h"

namespace lidarcast::client {

absl::StatusOr<std::vector<v1::Scan>> ScansToReplay(const RecordedDrive& drive, int frames,
                                                    const ScanPosesOf& poses_of) {
  std::vector<v1::Scan> scans;
  const int n = std::min(drive.num_frames(), std::max(2, frames));
  const std::vector<Pose> poses = PosesOf(poses_of, drive);
  for (int i = 0; i < n; ++i) {
    LIDARCAST_ASSIGN_OR_RETURN(PointCloud cloud, drive.Scan(i));
    scans.push_back(MakeScan("", 0, 0, cloud));
    if (i < static_cast<int>(poses.size())) SetScanPose(poses[i], &scans.back());
  }
  if (scans.size() < 2) {
    return absl::InvalidArgumentError(
        absl::StrCat(drive.name(), ": ", scans.size(), " scans; a sensor replays at least 2"));
  }
  return scans;
}

absl::StatusOr<std::vector<std::vector<v1::Scan>>> LoadSequences(const LoadOptions& options) {
  std::vector<std::vector<v1::Scan>> out;
  for (absl::string_view path : absl::StrSplit(options.dataset, ',', absl::SkipEmpty())) {
    LIDARCAST_ASSIGN_OR_RETURN(std::vector<NamedDrive> drives,
                               OpenDrives(std::string(path), {}, options.drive));
    for (const NamedDrive& d : drives) {
      LIDARCAST_ASSIGN_OR_RETURN(
          std::vector<v1::Scan> scans,
          ScansToReplay(d.drive, options.frames_per_sensor, options.scan_poses));
      out.push_back(std::move(scans));
    }
  }
  if (out.empty()) return absl::InvalidArgumentError("--dataset is required");
  return out;
}

const v1::Scan& ReplayFrame(const std::vector<v1::Scan>& scans, int64_t k) {
  const int64_t n = static_cast<int64_t>(scans.size());
  const int64_t period = 2 * (n - 1);
  const int64_t i = k % period;
  return scans[i < n ? i : period - i];
}

}  // namespace lidarcast::client
