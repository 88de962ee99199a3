// The connection flags lidarcast-client and lidarcast-loadtest share.
#pragma once

#include <vector>

#include "absl/status/statusor.h"
#include "lidarcast/client/client.h"
#include "lidarcast/client_tools/scan_dropper.h"
#include "lidarcast/drive/recorded_drive.h"

namespace lidarcast::client {

absl::StatusOr<ClientOptions> ClientOptionsFromFlags();
// --predictor, --encoding and --gap_policy as session options.
absl::StatusOr<v1::SessionOptions> SessionOptionsFromFlags();
// --drop_rate, --drop_burst, --drop_seed; `stream` tells apart the droppers of several sensors.
absl::StatusOr<ScanDropper> ScanDropperFromFlags(uint64_t stream);
// The drive's sensor poses when --send_poses and it has them (else none), for SetScanPose.
std::vector<Pose> ScanPosesFromFlags(const RecordedDrive& drive);

}  // namespace lidarcast::client
