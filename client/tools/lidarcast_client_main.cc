// lidarcast-client: streams a KITTI-layout sequence through the server, writes the predictions
// and, where the sequence holds the real future scans, prints the per-step Chamfer distance
// online (the paper's self-supervised evaluation) and the latencies.
#include <atomic>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <map>
#include <mutex>
#include <thread>

#include "absl/flags/flag.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/cli/drive_flags.h"
#include "lidarcast/cli/json_output.h"
#include "lidarcast/cli/progress_bar.h"
#include "lidarcast/cli/tool_main.h"
#include "lidarcast/client/sensor_stream.h"
#include "lidarcast/client_tools/client_flags.h"
#include "lidarcast/client_tools/latency_stats.h"
#include "lidarcast/drive/recorded_drive.h"
#include "lidarcast/geometry/chamfer.h"
#include "lidarcast/geometry/range_projector.h"
#include "lidarcast/io/kitti_io.h"
#include "lidarcast/io/ply.h"
#include "lidarcast/viz/render.h"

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

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct Online {
  std::mutex mutex;
  std::map<int, std::vector<double>> chamfer_by_step;         // windows of P sent scans
  std::map<int, std::vector<double>> chamfer_filled_by_step;  // windows with filled inputs
  std::vector<double> latency, server_total, inference;
  std::map<std::string, int> errors;
  int predictions = 0, warming = 0;
  int dropped = 0, filled_predictions = 0, rewarms = 0;  // --drop_rate
};

// The ground truth of a step as the evaluation takes it: the real scan, projected into the
// model's range image and re-projected.
PointCloud GroundTruth(const RangeProjector& projector, const PointCloud& scan) {
  ProjectionOptions o;
  o.with_attributes = false;
  return projector.Reproject(projector.Project(scan, o));
}

absl::Status WritePrediction(const fs::path& dir, uint64_t frame, int step,
                             const PointCloud& cloud) {
  const std::string stem = absl::StrFormat("%06d_step%d", frame, step);
  if (absl::GetFlag(FLAGS_format) == "ply") return WritePly(dir / (stem + ".ply"), cloud);
  return WriteKittiScan(dir / (stem + ".bin"), cloud);
}

absl::Status Run() {
  LIDARCAST_ASSIGN_OR_RETURN(ClientOptions options, ClientOptionsFromFlags());
  LIDARCAST_ASSIGN_OR_RETURN(const std::unique_ptr<Client> client, Client::Connect(options));
  if (absl::GetFlag(FLAGS_health)) {
    absl::Status h = client->CheckHealth();
    std::printf("%s: %s\n", options.target.c_str(), h.ok() ? "SERVING" : h.ToString().c_str());
    return h;
  }
  LIDARCAST_ASSIGN_OR_RETURN(v1::ModelInfo info, client->GetModelInfo());
  if (absl::GetFlag(FLAGS_info) || absl::GetFlag(FLAGS_sequence).empty()) {
    std::printf("%s\n", info.DebugString().c_str());
    if (!absl::GetFlag(FLAGS_info)) return absl::InvalidArgumentError("no --sequence to stream");
    return absl::OkStatus();
  }
  if (absl::GetFlag(FLAGS_format) != "bin" && absl::GetFlag(FLAGS_format) != "ply") {
    return absl::InvalidArgumentError("--format is bin or ply");
  }
  LIDARCAST_ASSIGN_OR_RETURN(const v1::SessionOptions session, SessionOptionsFromFlags());
  LIDARCAST_ASSIGN_OR_RETURN(RecordedDrive seq, OpenRecordedDrive(absl::GetFlag(FLAGS_sequence),
                                                                  tools::DriveOptionsFromFlags()));
  const int frames = absl::GetFlag(FLAGS_frames) > 0
                         ? std::min(absl::GetFlag(FLAGS_frames), seq.num_frames())
                         : seq.num_frames();
  const std::vector<Pose> poses = ScanPosesFromFlags(seq);
  const std::vector<int64_t> stamps = absl::GetFlag(FLAGS_drive_timestamps) && seq.has_timestamps()
                                          ? seq.timestamps_us()
                                          : std::vector<int64_t>{};
  std::vector<PointCloud> scans;
  for (int i = 0; i < frames; ++i) {
    LIDARCAST_ASSIGN_OR_RETURN(PointCloud scan, seq.Scan(i));
    scans.push_back(std::move(scan));
  }
  LIDARCAST_ASSIGN_OR_RETURN(RangeProjector projector,
                             RangeProjector::Create(SensorFromModelInfo(info)));
  const fs::path out = absl::GetFlag(FLAGS_out);
  if (!out.empty()) fs::create_directories(out);

  const std::string bev_prefix = absl::GetFlag(FLAGS_bev_png);
  const int bev_frame =
      absl::GetFlag(FLAGS_bev_frame) >= 0 ? absl::GetFlag(FLAGS_bev_frame) : frames / 2;
  Online online;
  std::vector<Clock::time_point> sent(frames);
  std::atomic<int> answered{0};  // evaluated
  std::atomic<int> received{0};  // arrived
  std::atomic<bool> write_failed{false};
  SensorStreamOptions so;
  so.sensor_id = absl::GetFlag(FLAGS_sensor_id);
  so.session = session;
  so.replay_scans = info.past_frames() - 1;
  auto on_answer = [&](const StreamAnswer& a) {
    const int frame = static_cast<int>(a.sequence);
    std::lock_guard<std::mutex> lock(online.mutex);
    ++answered;
    if (frame < 0 || frame >= frames) return;
    online.latency.push_back(std::chrono::duration<double>(a.received - sent[frame]).count());
    if (a.response.has_warming_up()) {
      ++online.warming;
      if (!a.response.warming_up().gap().empty()) ++online.rewarms;
    } else if (a.response.has_error()) {
      ++online.errors[absl::StrCat(a.response.error().code(), " ", a.response.error().message())];
    } else {
      ++online.predictions;
      const v1::Prediction& p = a.response.prediction();
      const bool filled = p.filled_inputs() > 0;
      if (filled) ++online.filled_predictions;
      online.server_total.push_back(p.timings().total_seconds());
      online.inference.push_back(p.timings().inference_seconds());
      absl::StatusOr<std::vector<PointCloud>> clouds = PredictionClouds(p, info);
      if (!clouds.ok()) return;
      for (size_t s = 0; s < clouds->size(); ++s) {
        const int future = frame + static_cast<int>(s) + 1;
        if (!out.empty() && !WritePrediction(out, frame, s + 1, (*clouds)[s]).ok()) {
          write_failed = true;
        }
        if (future >= frames || (*clouds)[s].empty()) continue;
        const PointCloud gt = GroundTruth(projector, scans[future]);
        if (gt.empty()) continue;
        const bool last_step = s + 1 == clouds->size();
        if (!bev_prefix.empty() && frame == bev_frame && (s == 0 || last_step)) {
          const std::string png = absl::StrCat(bev_prefix, "_step", s + 1, ".png");
          BirdsEyeOptions bev;
          bev.title = absl::StrCat("frame ", frame, ", step ", s + 1, " (+",
                                   (s + 1) * p.period_us() / 1000, " ms)");
          if (!WritePng(png, RenderBirdsEye(gt, &(*clouds)[s], bev)).ok()) write_failed = true;
        }
        absl::StatusOr<ChamferResult> cd = ChamferDistance((*clouds)[s].points, gt.points);
        if (cd.ok()) {
          (filled ? online.chamfer_filled_by_step : online.chamfer_by_step)[s + 1].push_back(
              cd->distance);
        }
      }
    }
  };
  // The stream's reader only queues answers (so that their receive times are not held up); the
  // Chamfer distances and files are done here, on an evaluation thread.
  std::mutex queue_mutex;
  std::condition_variable queue_cv;
  std::deque<StreamAnswer> queue;
  bool streaming_done = false;
  std::thread evaluator([&] {
    std::unique_lock<std::mutex> lock(queue_mutex);
    while (true) {
      queue_cv.wait(lock, [&] { return streaming_done || !queue.empty(); });
      if (queue.empty()) return;
      StreamAnswer a = std::move(queue.front());
      queue.pop_front();
      lock.unlock();
      on_answer(a);
      lock.lock();
    }
  });
  auto finish_evaluation = [&] {
    {
      std::lock_guard<std::mutex> lock(queue_mutex);
      streaming_done = true;
    }
    queue_cv.notify_all();
    if (evaluator.joinable()) evaluator.join();
  };
  absl::StatusOr<std::unique_ptr<SensorStream>> stream =
      SensorStream::Open(client.get(), so, [&](const StreamAnswer& a) {
        ++received;
        {
          std::lock_guard<std::mutex> lock(queue_mutex);
          queue.push_back(a);
        }
        queue_cv.notify_all();
      });
  if (!stream.ok()) {
    finish_evaluation();
    return stream.status();
  }

  absl::StatusOr<ScanDropper> dropper = ScanDropperFromFlags(0);
  if (!dropper.ok()) {
    finish_evaluation();
    return dropper.status();
  }
  const int64_t period_us = session.period_us() > 0 ? session.period_us()
                            : info.period_us() > 0  ? info.period_us()
                                                    : 100000;
  const double rate = absl::GetFlag(FLAGS_rate);
  tools::ProgressBar bar("stream", frames);
  const Clock::time_point start = Clock::now();
  for (int i = 0; i < frames; ++i) {
    if (rate > 0) {
      std::this_thread::sleep_until(
          start + std::chrono::microseconds(static_cast<int64_t>(i * 1e6 / rate)));
    } else {
      while (received.load() < i) std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    sent[i] = Clock::now();
    if (dropper->Drop()) {
      std::lock_guard<std::mutex> lock(online.mutex);
      ++online.dropped;
      ++answered;
      ++received;
      continue;
    }
    const int64_t stamp =
        i < static_cast<int>(stamps.size()) ? stamps[i] : static_cast<int64_t>(i) * period_us;
    v1::Scan scan = MakeScan(so.sensor_id, static_cast<uint64_t>(i), stamp, scans[i]);
    if (i < static_cast<int>(poses.size())) SetScanPose(poses[i], &scan);
    absl::Status pushed = (*stream)->Push(std::move(scan));
    if (absl::IsResourceExhausted(pushed)) {
      // The server is behind and this stream holds its most unanswered scans: the scan is
      // dropped, as a sensor's newest data would be.
      std::lock_guard<std::mutex> lock(online.mutex);
      ++online.errors[absl::StrCat("dropped by the client: ", pushed.message())];
      ++answered;
      ++received;
      continue;
    }
    if (!pushed.ok()) {
      finish_evaluation();
      return pushed;
    }
    bar.Update(i + 1, absl::StrCat(online.predictions, " predictions"));
  }
  absl::Status closed = (*stream)->Close(std::chrono::seconds(30));
  finish_evaluation();
  bar.Finish();
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();

  std::lock_guard<std::mutex> lock(online.mutex);
  nlohmann::json summary = {
      {"target", options.target},
      {"sequence", absl::GetFlag(FLAGS_sequence)},
      {"predictor", session.predictor()},
      {"frames", frames},
      {"answered", answered.load()},
      {"predictions", online.predictions},
      {"warming_up", online.warming},
      {"dropped", online.dropped},
      {"gap_policy", session.gap_policy() == v1::GAP_POLICY_FILL ? "fill" : "rewarm"},
      {"predictions_filled_window", online.filled_predictions},
      {"rewarms_after_gap", online.rewarms},
      {"errors", online.errors},
      {"seconds", seconds},
      {"latency", ToJson(Summarize(online.latency))},
      {"server_total", ToJson(Summarize(online.server_total))},
      {"inference", ToJson(Summarize(online.inference))}};
  const auto print_chamfer = [&](const std::map<int, std::vector<double>>& by_step,
                                 const char* title, const char* key) {
    if (by_step.empty()) return;
    std::printf("\n%s\n%-6s %10s %10s %8s\n", title, "step", "CD mean", "CD std", "samples");
    for (const auto& [step, values] : by_step) {
      double mean = 0, var = 0;
      for (double v : values) mean += v / values.size();
      for (double v : values) var += (v - mean) * (v - mean) / values.size();
      std::printf("%-6d %10.4f %10.4f %8zu\n", step, mean, std::sqrt(var), values.size());
      summary[key][std::to_string(step)] = {
          {"mean_m2", mean}, {"std_m2", std::sqrt(var)}, {"samples", values.size()}};
    }
  };
  print_chamfer(online.chamfer_by_step, "windows of sent scans only", "chamfer");
  print_chamfer(online.chamfer_filled_by_step, "windows with filled inputs (--gap_policy fill)",
                "chamfer_filled_window");
  const LatencySummary lat = Summarize(online.latency);
  std::printf("answered %d of %d scans: %d predictions, %d warming up, %zu kinds of error\n",
              answered.load(), frames, online.predictions, online.warming, online.errors.size());
  std::printf("latency  p50 %.1f ms  p99 %.1f ms  max %.1f ms (send to answer)\n", lat.p50 * 1e3,
              lat.p99 * 1e3, lat.max * 1e3);
  for (const auto& [what, n] : online.errors) std::printf("  error x%d: %s\n", n, what.c_str());
  if (online.dropped > 0) {
    std::printf(
        "dropped %d scans (gap policy %s): %d predictions from filled windows, %d "
        "warm-ups after a gap\n",
        online.dropped, session.gap_policy() == v1::GAP_POLICY_FILL ? "fill" : "rewarm",
        online.filled_predictions, online.rewarms);
  }
  std::string json_path = absl::GetFlag(FLAGS_json_out);
  if (json_path.empty() && !out.empty()) json_path = (out / "client_summary.json").string();
  if (!json_path.empty()) {
    LIDARCAST_RETURN_IF_ERROR(tools::WriteJsonFile(json_path, summary));
  }
  if (write_failed) return absl::DataLossError("some prediction files could not be written");
  if (answered.load() != frames) {
    return absl::DataLossError(absl::StrCat(frames - answered.load(), " scans got no answer"));
  }
  return closed;
}

}  // namespace
}  // namespace lidarcast::client

int main(int argc, char** argv) {
  lidarcast::tools::InitTool(
      argc, argv,
      "lidarcast-client: streams a recorded drive through lidarcast-server.\n"
      "  lidarcast-client --target HOST:PORT --sequence DIR/sequences/00 [--rate 10]\n"
      "                   [--out DIR --format bin|ply] [--predictor tcnet] [--encoding range]\n"
      "  lidarcast-client --target HOST:PORT --sequence drive.bag --topic /velodyne_points\n"
      "                   [--pose_topic /tf]\n"
      "  lidarcast-client --target HOST:PORT --health | --info\n"
      "Prints the per-step Chamfer distance against the real future scans and the latencies.\n" +
          std::string(lidarcast::tools::DriveInputsHelp()));
  return lidarcast::tools::ExitWith(lidarcast::client::Run());
}
