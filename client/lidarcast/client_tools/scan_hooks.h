// What the tools' shared flags (client_flags.h) decide about the scans they send, as callables
// that the phases take: the poses a drive's scans carry and the dropper of each sensor's stream.
// The mains pass ScanPosesFromFlags and ScanDropperFromFlags; an empty one means none.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "absl/status/statusor.h"
#include "lidarcast/client_tools/scan_dropper.h"
#include "lidarcast/drive/recorded_drive.h"

namespace lidarcast::client {

// The sensor poses to attach to a drive's scans (none: an empty vector).
using ScanPosesOf = std::function<std::vector<Pose>(const RecordedDrive& drive)>;
// The dropper of stream `stream` (several sensors' streams drop apart), or why it cannot be made.
using ScanDropperFor = std::function<absl::StatusOr<ScanDropper>(uint64_t stream)>;

// `poses_of(drive)`, or no poses when `poses_of` is empty.
std::vector<Pose> PosesOf(const ScanPosesOf& poses_of, const RecordedDrive& drive);
// `dropper_for(stream)`, or a dropper that loses nothing when `dropper_for` is empty.
absl::StatusOr<ScanDropper> DropperFor(const ScanDropperFor& dropper_for, uint64_t stream);

}  // namespace lidarcast::client
