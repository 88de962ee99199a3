// lidarcast-client: streams a KITTI-layout sequence through the server, writes the predictions
// and, where the sequence holds the real future scans, prints the per-step Chamfer distance
// online (the paper's self-supervised evaluation) and the latencies.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "absl/flags/flag.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/cli/drive_flags.h"
#include "lidarcast/cli/tool_main.h"
#include "lidarcast/client/client.h"
#include "lidarcast/client_tools/client_flags.h"
#include "lidarcast/client_tools/client_summary.h"
#include "lidarcast/client_tools/client_tool_options.h"
#include "lidarcast/client_tools/drive_streaming.h"
#include "lidarcast/client_tools/drive_to_stream.h"
#include "lidarcast/geometry/range_projector.h"

ABSL_FLAG(bool, health, false, "Only check the server's health (exit 0 when SERVING)");
ABSL_FLAG(bool, info, false, "Only print the server's model information");
ABSL_FLAG(std::string, sequence, "",
          "The drive to stream: a KITTI sequence folder (velodyne/), a folder of .pcd or .ply "
          "files, or a ROS bag (--topic, --pose_topic)");
ABSL_FLAG(bool, drive_timestamps, true,
          "Scans carry the drive's timestamps (a bag's header stamps, KITTI's times.txt) where it "
          "has them; else, and without, the scan's index times the --rate period");
ABSL_FLAG(int, frames, 0, "Frames to stream (0: all)");
ABSL_FLAG(double, rate, 10, "Scans per second (0: as fast as the server answers)");
ABSL_FLAG(std::string, sensor_id, "client-0", "Sensor id of the stream");
ABSL_FLAG(std::string, out, "", "Folder for the predicted clouds (empty: none written)");
ABSL_FLAG(std::string, format, "bin", "Prediction files: bin (KITTI) or ply");
ABSL_FLAG(std::string, json_out, "", "Summary JSON (default <out>/client_summary.json)");
ABSL_FLAG(std::string, bev_png, "",
          "Write PREFIX_step1.png and PREFIX_stepF.png: bird's-eye views of the prediction for "
          "--bev_frame (blue) against the real future scan (red)");
ABSL_FLAG(int, bev_frame, -1, "Frame whose prediction --bev_png draws (-1: the middle one)");

namespace lidarcast::client {
namespace {

ClientToolOptions ClientToolOptionsFromFlags() {
  ClientToolOptions o;
  o.health = absl::GetFlag(FLAGS_health);
  o.info = absl::GetFlag(FLAGS_info);
  o.sequence = absl::GetFlag(FLAGS_sequence);
  o.drive_timestamps = absl::GetFlag(FLAGS_drive_timestamps);
  o.frames = absl::GetFlag(FLAGS_frames);
  o.rate = absl::GetFlag(FLAGS_rate);
  o.sensor_id = absl::GetFlag(FLAGS_sensor_id);
  o.out = absl::GetFlag(FLAGS_out);
  o.format = absl::GetFlag(FLAGS_format);
  o.json_out = absl::GetFlag(FLAGS_json_out);
  o.bev_png = absl::GetFlag(FLAGS_bev_png);
  o.bev_frame = absl::GetFlag(FLAGS_bev_frame);
  o.drive = tools::DriveOptionsFromFlags();
  o.scan_poses = ScanPosesFromFlags;
  o.dropper_for = ScanDropperFromFlags;
  return o;
}

absl::Status Run() {
  const ClientToolOptions options = ClientToolOptionsFromFlags();
  LIDARCAST_ASSIGN_OR_RETURN(ClientOptions connection, ClientOptionsFromFlags());
  LIDARCAST_ASSIGN_OR_RETURN(const std::unique_ptr<Client> client, Client::Connect(connection));
  if (options.health) {
    absl::Status h = client->CheckHealth();
    std::printf("%s: %s\n", connection.target.c_str(), h.ok() ? "SERVING" : h.ToString().c_str());
    return h;
  }
  LIDARCAST_ASSIGN_OR_RETURN(v1::ModelInfo info, client->GetModelInfo());
  if (options.info || options.sequence.empty()) {
    std::printf("%s\n", info.DebugString().c_str());
    if (!options.info) return absl::InvalidArgumentError("no --sequence to stream");
    return absl::OkStatus();
  }
  LIDARCAST_RETURN_IF_ERROR(ValidateClientToolOptions(options));
  LIDARCAST_ASSIGN_OR_RETURN(const v1::SessionOptions session, SessionOptionsFromFlags());
  LIDARCAST_ASSIGN_OR_RETURN(const DriveToStream drive, LoadDriveToStream(options));
  LIDARCAST_ASSIGN_OR_RETURN(RangeProjector projector,
                             RangeProjector::Create(SensorFromModelInfo(info)));
  if (!options.out.empty()) std::filesystem::create_directories(options.out);
  LIDARCAST_ASSIGN_OR_RETURN(StreamedDrive streamed,
                             StreamDrive(options, client.get(), info, session, drive, projector));
  return ReportClientSummary(options, connection.target, session, drive.frames,
                             std::move(streamed));
}

}  // namespace
}  // namespace lidarcast::client

int main(int argc, char** argv) {
  lidarcast::tools::InitTool(
      argc, argv,
      "lidarcast-client: streams a recorded drive through lidarcast-server.\n"
      "  lidarcast-client --target HOST:PORT --sequence DIR/sequences/00 [--rate 10]\n"
      "                   [--out DIR --format bin|ply] [--predictor model] [--encoding range]\n"
      "  lidarcast-client --target HOST:PORT --sequence drive.bag --topic /velodyne_points\n"
      "                   [--pose_topic /tf]\n"
      "  lidarcast-client --target HOST:PORT --health | --info\n"
      "Prints the per-step Chamfer distance against the real future scans and the latencies.\n" +
          std::string(lidarcast::tools::DriveInputsHelp()));
  return lidarcast::tools::ExitWith(lidarcast::client::Run());
}
