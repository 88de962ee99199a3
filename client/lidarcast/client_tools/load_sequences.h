// The scans each simulated sensor of lidarcast-loadtest replays: the first frames of every drive
// that --dataset names, played forwards and back so that the scene never jumps.
#pragma once

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "lidarcast/client_tools/load_options.h"
#include "lidarcast/client_tools/scan_hooks.h"
#include "lidarcast/drive/recorded_drive.h"
#include "lidarcast/v1/lidarcast.pb.h"

namespace lidarcast::client {

// The first `frames` scans of a drive (at least 2 where it has them), each with its pose where
// `poses_of` gives one; fewer than 2 is an error, as a sensor replays at least 2.
absl::StatusOr<std::vector<v1::Scan>> ScansToReplay(const RecordedDrive& drive, int frames,
                                                    const ScanPosesOf& poses_of);

// One sequence per drive of `options.dataset`, in order; none is an error.
absl::StatusOr<std::vector<std::vector<v1::Scan>>> LoadSequences(const LoadOptions& options);

// The k-th scan sent from a sequence: forwards, then backwards, and again.
const v1::Scan& ReplayFrame(const std::vector<v1::Scan>& scans, int64_t k);

}  // namespace lidarcast::client
