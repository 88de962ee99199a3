// lidarcast-client: streams a KITTI-layout sequence through the server, writes the predictions
// and, where the sequence holds the real future scans, prints the per-step Chamfer distance
// online (the paper's self-supervised evaluation) and the latencies.
#include <atomic>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <functional>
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

// What the flags of this tool ask for (the connection's and session's: client_flags.h).
struct ClientToolOptions {
  bool health = false;
  bool info = false;
  std::string sequence;
  bool drive_timestamps = true;
  int frames = 0;
  double rate = 10;
  std::string sensor_id = "client-0";
  std::string out;
  std::string format = "bin";
  std::string json_out;
  std::string bev_png;
  int bev_frame = -1;
  DriveOptions drive;
};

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
  return o;
}

struct Online {
  std::mutex mutex;
  std::map<int, std::vector<double>> chamfer_by_step;         // windows of P sent scans
  std::map<int, std::vector<double>> chamfer_filled_by_step;  // windows with filled inputs
  std::vector<double> latency, server_total, inference;
  std::map<std::string, int> errors;
  std::map<std::string, int> sensor_mismatch;  // answers the server flagged, by reason
  std::string answered_by;                     // the answers' predictor (NAME/VERSION for a model)
  int predictions = 0, warming = 0;
  int dropped = 0, filled_predictions = 0, rewarms = 0;  // --drop_rate
  std::vector<Clock::time_point> sent;                   // per frame
  std::atomic<int> answered{0};                          // evaluated
  std::atomic<int> received{0};                          // arrived
  std::atomic<bool> write_failed{false};
};

// The ground truth of a step as the evaluation takes it: the real scan, projected into the
// model's range image and re-projected.
PointCloud GroundTruth(const RangeProjector& projector, const PointCloud& scan) {
  ProjectionOptions o;
  o.with_attributes = false;
  return projector.Reproject(projector.Project(scan, o));
}

absl::Status WritePrediction(const fs::path& dir, const std::string& format, uint64_t frame,
                             int step, const PointCloud& cloud) {
  const std::string stem = absl::StrFormat("%06d_step%d", frame, step);
  if (format == "ply") return WritePly(dir / (stem + ".ply"), cloud);
  return WriteKittiScan(dir / (stem + ".bin"), cloud);
}

// The scans to stream, their poses (--send_poses) and timestamps (--drive_timestamps).
struct DriveToStream {
  int frames = 0;
  std::vector<Pose> poses;
  std::vector<int64_t> stamps;
  std::vector<PointCloud> scans;
};

absl::StatusOr<DriveToStream> LoadDrive(const ClientToolOptions& options) {
  LIDARCAST_ASSIGN_OR_RETURN(RecordedDrive seq, OpenRecordedDrive(options.sequence, options.drive));
  DriveToStream d;
  d.frames = options.frames > 0 ? std::min(options.frames, seq.num_frames()) : seq.num_frames();
  d.poses = ScanPosesFromFlags(seq);
  if (options.drive_timestamps && seq.has_timestamps()) d.stamps = seq.timestamps_us();
  for (int i = 0; i < d.frames; ++i) {
    LIDARCAST_ASSIGN_OR_RETURN(PointCloud scan, seq.Scan(i));
    d.scans.push_back(std::move(scan));
  }
  return d;
}

// What evaluating an answer needs besides the answer.
struct AnswerContext {
  const ClientToolOptions* options;
  const v1::ModelInfo* info;
  const RangeProjector* projector;
  const DriveToStream* drive;
  fs::path out;
  int bev_frame = 0;
};

// One answer into `online`: its latency, and for a prediction its files, the bird's-eye views
// of --bev_frame and each step's Chamfer distance to the real future scan.
void EvaluateAnswer(const AnswerContext& ctx, const StreamAnswer& a, Online* online) {
  const int frame = static_cast<int>(a.sequence);
  const int frames = ctx.drive->frames;
  const std::string& bev_prefix = ctx.options->bev_png;
  std::lock_guard<std::mutex> lock(online->mutex);
  ++online->answered;
  if (frame < 0 || frame >= frames) return;
  online->latency.push_back(
      std::chrono::duration<double>(a.received - online->sent[frame]).count());
  if (a.response.has_warming_up()) {
    ++online->warming;
    if (!a.response.warming_up().gap().empty()) ++online->rewarms;
    return;
  }
  if (a.response.has_error()) {
    ++online->errors[absl::StrCat(a.response.error().code(), " ", a.response.error().message())];
    return;
  }
  ++online->predictions;
  const v1::Prediction& p = a.response.prediction();
  if (online->answered_by.empty()) online->answered_by = p.predictor();
  for (const v1::SensorMismatch& m : p.sensor_mismatch()) {
    if (online->sensor_mismatch[m.reason()]++ == 0) {
      std::fprintf(stderr, "warning: the server says scan %d does not fit its model's sensor: %s\n",
                   frame, m.message().c_str());
    }
  }
  const bool filled = p.filled_inputs() > 0;
  if (filled) ++online->filled_predictions;
  online->server_total.push_back(p.timings().total_seconds());
  online->inference.push_back(p.timings().inference_seconds());
  absl::StatusOr<std::vector<PointCloud>> clouds = PredictionClouds(p, *ctx.info);
  if (!clouds.ok()) return;
  for (size_t s = 0; s < clouds->size(); ++s) {
    const int future = frame + static_cast<int>(s) + 1;
    if (!ctx.out.empty() &&
        !WritePrediction(ctx.out, ctx.options->format, frame, s + 1, (*clouds)[s]).ok()) {
      online->write_failed = true;
    }
    if (future >= frames || (*clouds)[s].empty()) continue;
    const PointCloud gt = GroundTruth(*ctx.projector, ctx.drive->scans[future]);
    if (gt.empty()) continue;
    const bool last_step = s + 1 == clouds->size();
    if (!bev_prefix.empty() && frame == ctx.bev_frame && (s == 0 || last_step)) {
      const std::string png = absl::StrCat(bev_prefix, "_step", s + 1, ".png");
      BirdsEyeOptions bev;
      bev.title = absl::StrCat("frame ", frame, ", step ", s + 1, " (+",
                               (s + 1) * p.period_us() / 1000, " ms)");
      if (!WritePng(png, RenderBirdsEye(gt, &(*clouds)[s], bev)).ok()) online->write_failed = true;
    }
    absl::StatusOr<ChamferResult> cd = ChamferDistance((*clouds)[s].points, gt.points);
    if (cd.ok()) {
      (filled ? online->chamfer_filled_by_step : online->chamfer_by_step)[s + 1].push_back(
          cd->distance);
    }
  }
}

// The stream's reader only queues answers (so that their receive times are not held up); the
// Chamfer distances and files are done on this evaluation thread.
class EvaluationThread {
 public:
  explicit EvaluationThread(std::function<void(const StreamAnswer&)> evaluate)
      : evaluate_(std::move(evaluate)), thread_([this] { Loop(); }) {}
  ~EvaluationThread() { Finish(); }

  void Push(const StreamAnswer& a) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      queue_.push_back(a);
    }
    cv_.notify_all();
  }

  // Evaluates what is queued and ends the thread.
  void Finish() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      done_ = true;
    }
    cv_.notify_all();
    if (thread_.joinable()) thread_.join();
  }

 private:
  void Loop() {
    std::unique_lock<std::mutex> lock(mutex_);
    while (true) {
      cv_.wait(lock, [&] { return done_ || !queue_.empty(); });
      if (queue_.empty()) return;
      StreamAnswer a = std::move(queue_.front());
      queue_.pop_front();
      lock.unlock();
      evaluate_(a);
      lock.lock();
    }
  }

  const std::function<void(const StreamAnswer&)> evaluate_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<StreamAnswer> queue_;
  bool done_ = false;
  std::thread thread_;  // last: it starts once the rest is built
};

// Sends the drive's scans at --rate (or as fast as the answers come), dropping those that the
// dropper or a full stream drop.
absl::Status SendScans(const ClientToolOptions& options, const DriveToStream& drive,
                       int64_t period_us, Clock::time_point start, ScanDropper* dropper,
                       SensorStream* stream, Online* online, tools::ProgressBar* bar) {
  const double rate = options.rate;
  for (int i = 0; i < drive.frames; ++i) {
    if (rate > 0) {
      std::this_thread::sleep_until(
          start + std::chrono::microseconds(static_cast<int64_t>(i * 1e6 / rate)));
    } else {
      while (online->received.load() < i) {
        std::this_thread::sleep_for(std::chrono::microseconds(200));
      }
    }
    online->sent[i] = Clock::now();
    if (dropper->Drop()) {
      std::lock_guard<std::mutex> lock(online->mutex);
      ++online->dropped;
      ++online->answered;
      ++online->received;
      continue;
    }
    const int64_t stamp = i < static_cast<int>(drive.stamps.size())
                              ? drive.stamps[i]
                              : static_cast<int64_t>(i) * period_us;
    v1::Scan scan = MakeScan(options.sensor_id, static_cast<uint64_t>(i), stamp, drive.scans[i]);
    if (i < static_cast<int>(drive.poses.size())) SetScanPose(drive.poses[i], &scan);
    absl::Status pushed = stream->Push(scan);
    if (absl::IsResourceExhausted(pushed)) {
      // The server is behind and this stream holds its most unanswered scans: the scan is
      // dropped, as a sensor's newest data would be.
      std::lock_guard<std::mutex> lock(online->mutex);
      ++online->errors[absl::StrCat("dropped by the client: ", pushed.message())];
      ++online->answered;
      ++online->received;
      continue;
    }
    if (!pushed.ok()) return pushed;
    bar->Update(i + 1, absl::StrCat(online->predictions, " predictions"));
  }
  return absl::OkStatus();
}

// Prints the per-step Chamfer distances and puts them under `key` in the summary.
void PrintChamfer(const std::map<int, std::vector<double>>& by_step, const char* title,
                  const char* key, nlohmann::json* summary) {
  if (by_step.empty()) return;
  std::printf("\n%s\n%-6s %10s %10s %8s\n", title, "step", "CD mean", "CD std", "samples");
  for (const auto& [step, values] : by_step) {
    double mean = 0, var = 0;
    for (double v : values) mean += v / values.size();
    for (double v : values) var += (v - mean) * (v - mean) / values.size();
    std::printf("%-6d %10.4f %10.4f %8zu\n", step, mean, std::sqrt(var), values.size());
    (*summary)[key][std::to_string(step)] = {
        {"mean_m2", mean}, {"std_m2", std::sqrt(var)}, {"samples", values.size()}};
  }
}

// Prints the summary, writes its JSON and says whether every scan got its answer and file.
absl::Status ReportSummary(const ClientToolOptions& options, const std::string& target,
                           const v1::SessionOptions& session, int frames, double seconds,
                           absl::Status closed, Online* online) {
  std::lock_guard<std::mutex> lock(online->mutex);
  const char* gap_policy = session.gap_policy() == v1::GAP_POLICY_FILL ? "fill" : "rewarm";
  nlohmann::json summary = {
      {"target", target},
      {"sequence", options.sequence},
      {"predictor", online->answered_by.empty() ? session.predictor() : online->answered_by},
      {"requested_predictor", session.predictor()},
      {"sensor_mismatch", online->sensor_mismatch},
      {"frames", frames},
      {"answered", online->answered.load()},
      {"predictions", online->predictions},
      {"warming_up", online->warming},
      {"dropped", online->dropped},
      {"gap_policy", gap_policy},
      {"predictions_filled_window", online->filled_predictions},
      {"rewarms_after_gap", online->rewarms},
      {"errors", online->errors},
      {"seconds", seconds},
      {"latency", ToJson(Summarize(online->latency))},
      {"server_total", ToJson(Summarize(online->server_total))},
      {"inference", ToJson(Summarize(online->inference))}};
  PrintChamfer(online->chamfer_by_step, "windows of sent scans only", "chamfer", &summary);
  PrintChamfer(online->chamfer_filled_by_step, "windows with filled inputs (--gap_policy fill)",
               "chamfer_filled_window", &summary);
  const LatencySummary lat = Summarize(online->latency);
  const int answered = online->answered.load();
  std::printf("answered %d of %d scans: %d predictions, %d warming up, %zu kinds of error\n",
              answered, frames, online->predictions, online->warming, online->errors.size());
  std::printf("latency  p50 %.1f ms  p99 %.1f ms  max %.1f ms (send to answer)\n", lat.p50 * 1e3,
              lat.p99 * 1e3, lat.max * 1e3);
  for (const auto& [what, n] : online->errors) std::printf("  error x%d: %s\n", n, what.c_str());
  for (const auto& [reason, n] : online->sensor_mismatch) {
    std::printf("  answers flagged unlike the model's sensor (%s) x%d: they may be wrong\n",
                reason.c_str(), n);
  }
  if (online->dropped > 0) {
    std::printf(
        "dropped %d scans (gap policy %s): %d predictions from filled windows, %d "
        "warm-ups after a gap\n",
        online->dropped, gap_policy, online->filled_predictions, online->rewarms);
  }
  std::string json_path = options.json_out;
  if (json_path.empty() && !options.out.empty()) {
    json_path = (fs::path(options.out) / "client_summary.json").string();
  }
  if (!json_path.empty()) {
    LIDARCAST_RETURN_IF_ERROR(tools::WriteJsonFile(json_path, summary));
  }
  if (online->write_failed)
    return absl::DataLossError("some prediction files could not be written");
  if (answered != frames) {
    return absl::DataLossError(absl::StrCat(frames - answered, " scans got no answer"));
  }
  return closed;
}

// Streams the drive through the server, evaluating the answers as they come.
absl::Status StreamDrive(const ClientToolOptions& options, const std::string& target,
                         Client* client, const v1::ModelInfo& info,
                         const v1::SessionOptions& session, const DriveToStream& drive,
                         const RangeProjector& projector) {
  const int frames = drive.frames;
  const AnswerContext ctx{&options,
                          &info,
                          &projector,
                          &drive,
                          fs::path(options.out),
                          options.bev_frame >= 0 ? options.bev_frame : frames / 2};
  Online online;
  online.sent.resize(frames);
  SensorStreamOptions so;
  so.sensor_id = options.sensor_id;
  so.session = session;
  so.replay_scans = info.past_frames() - 1;
  EvaluationThread evaluator([&](const StreamAnswer& a) { EvaluateAnswer(ctx, a, &online); });
  absl::StatusOr<std::unique_ptr<SensorStream>> stream =
      SensorStream::Open(client, so, [&](const StreamAnswer& a) {
        ++online.received;
        evaluator.Push(a);
      });
  if (!stream.ok()) {
    evaluator.Finish();
    return stream.status();
  }
  absl::StatusOr<ScanDropper> dropper = ScanDropperFromFlags(0);
  if (!dropper.ok()) {
    evaluator.Finish();
    return dropper.status();
  }
  const int64_t period_us = session.period_us() > 0 ? session.period_us()
                            : info.period_us() > 0  ? info.period_us()
                                                    : 100000;
  tools::ProgressBar bar("stream", frames);
  const Clock::time_point start = Clock::now();
  absl::Status sent =
      SendScans(options, drive, period_us, start, &*dropper, stream->get(), &online, &bar);
  if (!sent.ok()) {
    evaluator.Finish();
    return sent;
  }
  absl::Status closed = (*stream)->Close(std::chrono::seconds(30));
  evaluator.Finish();
  bar.Finish();
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  return ReportSummary(options, target, session, frames, seconds, std::move(closed), &online);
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
  if (options.format != "bin" && options.format != "ply") {
    return absl::InvalidArgumentError("--format is bin or ply");
  }
  LIDARCAST_ASSIGN_OR_RETURN(const v1::SessionOptions session, SessionOptionsFromFlags());
  LIDARCAST_ASSIGN_OR_RETURN(const DriveToStream drive, LoadDrive(options));
  LIDARCAST_ASSIGN_OR_RETURN(RangeProjector projector,
                             RangeProjector::Create(SensorFromModelInfo(info)));
  if (!options.out.empty()) fs::create_directories(options.out);
  return StreamDrive(options, connection.target, client.get(), info, session, drive, projector);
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
