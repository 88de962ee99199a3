// The connection flags lidarcast-client and lidarcast-loadtest share.
#pragma once

#include <vector>

#include "absl/status/statusor.h"
#include "lidarcast/client.h"
#include "lidarcast/kitti_sequence.h"

namespace lidarcast::client {

absl::StatusOr<ClientOptions> ClientOptionsFromFlags();
// --predictor and --encoding as session options.
absl::StatusOr<v1::SessionOptions> SessionOptionsFromFlags();
// The sequence's sensor poses when --send_poses and it has them (else none), for SetScanPose.
std::vector<Pose> ScanPosesFromFlags(const KittiSequence& sequence);

}  // namespace lidarcast::client
