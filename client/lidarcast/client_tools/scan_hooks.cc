#include "lidarcast/client_tools/scan_hooks.h"

namespace lidarcast::client {

std::vector<Pose> PosesOf(const ScanPosesOf& poses_of, const RecordedDrive& drive) {
  if (!poses_of) return {};
  return poses_of(drive);
}

absl::StatusOr<ScanDropper> DropperFor(const ScanDropperFor& dropper_for, uint64_t stream) {
  if (!dropper_for) return ScanDropper(0, 1, stream);
  return dropper_for(stream);
}

}  // namespace lidarcast::client
