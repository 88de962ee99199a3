// lidarcast-loadtest: N simulated sensors, each streaming its own sequence at R Hz open-loop.
// Send times are scheduled and latency counts from the scheduled time, so a slow server cannot
// hide its queueing (no coordinated omission). --sweep raises N to find the capacity.
#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "absl/flags/flag.h"
#include "lidarcast/base/allocator_tuning.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/cli/drive_flags.h"
#include "lidarcast/cli/tool_main.h"
#include "lidarcast/client/client.h"
#include "lidarcast/client_tools/client_flags.h"
#include "lidarcast/client_tools/load_options.h"
#include "lidarcast/client_tools/load_results.h"
#include "lidarcast/client_tools/load_sequences.h"
#include "lidarcast/client_tools/load_sweep.h"

ABSL_FLAG(std::string, dataset, "",
          "Comma-separated dataset roots with sequences/NN (e.g. from lidarcast-sim) or drives (a "
          "KITTI sequence folder, a folder of .pcd or .ply files, a ROS bag); sensors take them "
          "in turn");
ABSL_FLAG(int, sensors, 4, "Simulated sensors (each streams sequence i mod the sequences found)");
ABSL_FLAG(double, rate, 10, "Scans per second per sensor");
ABSL_FLAG(double, duration_s, 10, "Measured seconds (after the warm-up)");
ABSL_FLAG(double, warmup_s, 2, "Seconds sent before measuring");
ABSL_FLAG(int, frames_per_sensor, 60, "Scans loaded per sequence (played forwards and back)");
ABSL_FLAG(std::string, mode, "stream", "stream (StreamPredict) or unary (PredictNext)");
ABSL_FLAG(double, budget_ms, 100, "Latency budget (the 10 Hz period)");
ABSL_FLAG(std::string, metrics_url, "", "Server /metrics URL to read before and after");
ABSL_FLAG(bool, sweep, false, "Raise --sensors (1, 2, 4, ...) until p99 passes the budget");
ABSL_FLAG(int, sweep_max, 64, "Largest sensor count the sweep tries");
ABSL_FLAG(std::string, json_out, "out/loadtest.json",
          "Where the JSON report goes (its folder is made)");
ABSL_FLAG(std::string, report, "",
          "Folder for a self-contained HTML report (index.html): latency over time per sensor, "
          "the latency histogram, achieved against offered, errors; for --sweep, p50/p99 against "
          "sensors");
ABSL_FLAG(std::string, sensor_prefix, "load", "Sensor ids are <prefix>-<i>");
ABSL_FLAG(double, disconnect_every_s, 0,
          "Streams: each sensor drops its stream at random (exponential gaps of this mean) and "
          "opens a new one, as flaky links do; answers still due are counted as abandoned");

namespace lidarcast::client {
namespace {

LoadOptions LoadOptionsFromFlags() {
  LoadOptions o;
  o.dataset = absl::GetFlag(FLAGS_dataset);
  o.sensors = absl::GetFlag(FLAGS_sensors);
  o.rate = absl::GetFlag(FLAGS_rate);
  o.duration_s = absl::GetFlag(FLAGS_duration_s);
  o.warmup_s = absl::GetFlag(FLAGS_warmup_s);
  o.frames_per_sensor = absl::GetFlag(FLAGS_frames_per_sensor);
  o.mode = absl::GetFlag(FLAGS_mode);
  o.budget_ms = absl::GetFlag(FLAGS_budget_ms);
  o.metrics_url = absl::GetFlag(FLAGS_metrics_url);
  o.sweep = absl::GetFlag(FLAGS_sweep);
  o.sweep_max = absl::GetFlag(FLAGS_sweep_max);
  o.json_out = absl::GetFlag(FLAGS_json_out);
  o.report = absl::GetFlag(FLAGS_report);
  o.sensor_prefix = absl::GetFlag(FLAGS_sensor_prefix);
  o.disconnect_every_s = absl::GetFlag(FLAGS_disconnect_every_s);
  o.drive = tools::DriveOptionsFromFlags();
  o.scan_poses = ScanPosesFromFlags;
  o.dropper_for = ScanDropperFromFlags;
  return o;
}

absl::Status Main() {
  const LoadOptions options = LoadOptionsFromFlags();
  LIDARCAST_ASSIGN_OR_RETURN(ClientOptions connection, ClientOptionsFromFlags());
  LIDARCAST_ASSIGN_OR_RETURN(v1::SessionOptions session, SessionOptionsFromFlags());
  LIDARCAST_RETURN_IF_ERROR(ValidateLoadOptions(options));
  LIDARCAST_ASSIGN_OR_RETURN(std::unique_ptr<Client> client, Client::Connect(connection));
  LIDARCAST_RETURN_IF_ERROR(client->WaitForReady(std::chrono::seconds(30)));
  LIDARCAST_ASSIGN_OR_RETURN(v1::ModelInfo info, client->GetModelInfo());
  LIDARCAST_ASSIGN_OR_RETURN(std::vector<std::vector<v1::Scan>> sequences, LoadSequences(options));
  LIDARCAST_ASSIGN_OR_RETURN(LoadRuns all,
                             RunLoads(options, client.get(), sequences, session, info));
  return WriteLoadResults(options, connection.target, info, &all);
}

}  // namespace
}  // namespace lidarcast::client

int main(int argc, char** argv) {
  lidarcast::TuneAllocatorForWindows();
  lidarcast::tools::InitTool(
      argc, argv,
      "lidarcast-loadtest: open-loop load from N simulated sensors at R Hz.\n"
      "  lidarcast-loadtest --target HOST:PORT --dataset DIR [--sensors 4] [--rate 10]\n"
      "                     [--duration_s 10] [--mode stream|unary] [--metrics_url URL] [--sweep]\n"
      "Latency counts from each scan's scheduled send time. Writes a table and --json_out.\n" +
          std::string(lidarcast::tools::DriveInputsHelp()));
  return lidarcast::tools::ExitWith(lidarcast::client::Main());
}
