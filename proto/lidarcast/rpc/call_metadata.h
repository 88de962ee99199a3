// Request metadata of the lidarcast.v1 API that the .proto cannot declare, shared by the server and
// the client library.
#pragma once

namespace lidarcast::v1 {

// The sensor a call is for, sent by clients on every call so that proxies can route by sensor;
// the server refuses a call whose header names another sensor than its scans (PERMISSION_DENIED).
inline constexpr char kSensorIdHeader[] = "x-sensor-id";

}  // namespace lidarcast::v1
