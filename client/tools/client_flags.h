// The connection flags lidarcast-client and lidarcast-loadtest share.
#pragma once

#include "absl/status/statusor.h"
#include "lidarcast/client.h"

namespace lidarcast::client {

absl::StatusOr<ClientOptions> ClientOptionsFromFlags();
// --predictor and --encoding as session options.
absl::StatusOr<v1::SessionOptions> SessionOptionsFromFlags();

}  // namespace lidarcast::client
