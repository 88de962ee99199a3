// lidarcast-client's stream: the drive's scans through StreamPredict at --rate (or as fast as
// the answers come), each answer evaluated online as it arrives, with a progress bar on stderr.
#pragma once

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "lidarcast/client/client.h"
#include "lidarcast/client_tools/client_tool_options.h"
#include "lidarcast/client_tools/drive_to_stream.h"
#include "lidarcast/client_tools/online_evaluation.h"
#include "lidarcast/geometry/range_projector.h"
#include "lidarcast/v1/lidarcast.pb.h"

namespace lidarcast::client {

struct StreamedDrive {
  OnlineResults results;
  double seconds = 0;   // from the first scan to the stream's close
  absl::Status closed;  // how the stream closed
};

// An error when the stream cannot be opened, the dropper made or a scan sent.
absl::StatusOr<StreamedDrive> StreamDrive(const ClientToolOptions& options, Client* client,
                                          const v1::ModelInfo& info,
                                          const v1::SessionOptions& session,
                                          const DriveToStream& drive,
                                          const RangeProjector& projector);

}  // namespace lidarcast::client
