// lidarcast-server-bench: the server's own cost per prediction (end to end at the client minus
// the engine time the server reports) and the batching gain (throughput of 8 concurrent sensors
// against 1), through an in-process server on a loopback gRPC channel. Prints a table and JSON.
#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <cstdio>
#include <thread>

#include "absl/flags/flag.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "lidarcast/base/allocator_tuning.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/cli/json_output.h"
#include "lidarcast/cli/network_flags.h"
#include "lidarcast/cli/tool_main.h"
#include "lidarcast/io/wire_format.h"
#include "lidarcast/predict/engine.h"
#include "lidarcast/server/prediction_service.h"
#include "lidarcast/v1/lidarcast.grpc.pb.h"
#include "synthetic_scan.h"

ABSL_FLAG(std::string, model, "", "Model file (empty: random weights of --network)");
ABSL_FLAG(std::string, network, "default", "default, small or a JSON NetworkConfig (no --model)");
ABSL_FLAG(int, predictions, 20, "Timed predictions per measurement");
ABSL_FLAG(std::string, concurrency, "1,8", "Concurrent sensors for the throughput runs");
ABSL_FLAG(int, max_batch_size, 8, "Server batch limit");
ABSL_FLAG(int, max_queue_delay_us, 0, "Server batching delay");
ABSL_FLAG(std::string, encoding, "points", "Prediction encoding: points or range");
ABSL_FLAG(std::string, json_out, "out/server_bench.json",
          "Where the JSON goes (its folder is made)");
ABSL_FLAG(bool, poses, false,
          "Attach (identity) poses to the scans, as odometry would: a model's prior then needs "
          "no ICP");

namespace lidarcast::server {
namespace {

using Stream = grpc::ClientReaderWriter<v1::StreamPredictRequest, v1::StreamPredictResponse>;
using SteadyClock = std::chrono::steady_clock;

absl::StatusOr<std::unique_ptr<Engine>> LoadEngine() {
  if (!absl::GetFlag(FLAGS_model).empty()) return Engine::Load(absl::GetFlag(FLAGS_model));
  LIDARCAST_ASSIGN_OR_RETURN(const NetworkConfig net,
                             tools::NetworkByName(absl::GetFlag(FLAGS_network)));
  LoadedModel m;
  m.metadata.network = net;
  m.metadata.sensor = tools::SensorForNetwork(*SensorPreset("hdl64e"), net);
  m.metadata.provenance.data = "random weights (benchmark)";
  m.net = TCNet(net);
  m.net->eval();
  return Engine::FromModel(std::move(m));
}

struct StreamResult {
  std::vector<double> end_to_end, inference, server_total;
  double seconds = 0;
  int predictions = 0;
};

// One sensor, closed loop: each scan is sent when the answer to the one before has arrived.
StreamResult RunSensor(v1::LidarCast::Stub& stub, const std::vector<std::string>& scans,
                       const std::string& id, int past, int predictions, int encoding) {
  StreamResult r;
  grpc::ClientContext ctx;
  std::unique_ptr<Stream> stream = stub.StreamPredict(&ctx);
  const auto start = SteadyClock::now();
  for (int i = 0; i < past - 1 + predictions; ++i) {
    v1::StreamPredictRequest req;
    v1::Scan* scan = req.mutable_scan();
    scan->set_sensor_id(id);
    scan->set_sequence(i + 1);
    scan->set_encoding(v1::SCAN_ENCODING_POINTS_XYZ_F32);
    scan->set_data(scans[i % scans.size()]);
    if (absl::GetFlag(FLAGS_poses)) {
      for (int k = 0; k < 12; ++k) scan->mutable_pose()->add_matrix(k % 5 == 0 ? 1.0 : 0.0);
    }
    if (i == 0)
      req.mutable_options()->set_prediction_encoding(static_cast<v1::PredictionEncoding>(encoding));
    const auto sent = SteadyClock::now();
    if (!stream->Write(req)) break;
    v1::StreamPredictResponse resp;
    if (!stream->Read(&resp)) break;
    if (!resp.has_prediction()) continue;
    r.end_to_end.push_back(std::chrono::duration<double>(SteadyClock::now() - sent).count());
    r.inference.push_back(resp.prediction().timings().inference_seconds());
    r.server_total.push_back(resp.prediction().timings().total_seconds());
    ++r.predictions;
  }
  r.seconds = std::chrono::duration<double>(SteadyClock::now() - start).count();
  stream->WritesDone();
  stream->Finish();
  return r;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

absl::Status Main() {
  LIDARCAST_ASSIGN_OR_RETURN(const std::unique_ptr<Engine> engine, LoadEngine());
  const ModelMetadata& m = engine->metadata();
  ServiceOptions options;
  options.stream_scan_timeout_ms = 0;
  options.batcher.max_batch_size = absl::GetFlag(FLAGS_max_batch_size);
  options.batcher.max_queue_delay_us = absl::GetFlag(FLAGS_max_queue_delay_us);
  ServerMetrics metrics(
      {"bench", m.sensor.name, "cpu", "fp32", m.network.past_frames, m.network.future_frames()});
  LIDARCAST_ASSIGN_OR_RETURN(std::unique_ptr<ServiceState> state,
                             ServiceState::Create(options, engine.get(), m, &metrics));
  PredictionService service(state.get());
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
  builder.SetMaxReceiveMessageSize(64 << 20);
  builder.SetMaxSendMessageSize(64 << 20);
  builder.RegisterService(&service);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(64 << 20);
  auto channel = grpc::CreateCustomChannel(absl::StrCat("127.0.0.1:", port),
                                           grpc::InsecureChannelCredentials(), args);
  auto stub = v1::LidarCast::NewStub(channel);

  std::vector<std::string> scans;
  for (int i = 0; i < 8; ++i) {
    testing::SyntheticScanOptions so;
    so.azimuth_steps = m.sensor.width * 2;
    so.seed = i + 1;
    scans.push_back(EncodePoints(testing::SyntheticScan(m.sensor, so), false));
  }
  const int encoding = absl::GetFlag(FLAGS_encoding) == "range"
                           ? v1::PREDICTION_ENCODING_RANGE_IMAGE_U16
                           : v1::PREDICTION_ENCODING_POINTS_F32;
  const int past = m.network.past_frames, n = absl::GetFlag(FLAGS_predictions);
  RunSensor(*stub, scans, "warmup", past, 3, encoding);

  StreamResult one = RunSensor(*stub, scans, "overhead", past, n, encoding);
  std::vector<double> overhead;
  for (size_t i = 0; i < one.end_to_end.size(); ++i) {
    overhead.push_back(one.end_to_end[i] - one.inference[i]);
  }
  const double engine_s = Median(one.inference), overhead_s = Median(overhead);
  const double target_s = std::max(0.005, 0.05 * engine_s);
  std::printf("model %dx%d, %.2f GMAC, %zu points per scan, encoding %s\n", m.network.height,
              m.network.width, m.network.Macs() * 1e-9, scans[0].size() / 12,
              absl::GetFlag(FLAGS_encoding).c_str());
  std::printf("end to end %.2f ms, engine %.2f ms, server overhead %.2f ms (target %.2f ms): %s\n",
              Median(one.end_to_end) * 1e3, engine_s * 1e3, overhead_s * 1e3, target_s * 1e3,
              overhead_s <= target_s ? "met" : "MISSED");
  nlohmann::json out = {{"network", NetworkConfigToJson(m.network)},
                        {"points_per_scan", scans[0].size() / 12},
                        {"encoding", absl::GetFlag(FLAGS_encoding)},
                        {"poses", absl::GetFlag(FLAGS_poses)},
                        {"end_to_end_ms", Median(one.end_to_end) * 1e3},
                        {"engine_ms", engine_s * 1e3},
                        {"overhead_ms", overhead_s * 1e3},
                        {"overhead_target_ms", target_s * 1e3}};
  std::printf("%10s %14s %12s %12s\n", "sensors", "predictions/s", "p50 ms", "gain");
  double base = 0;
  for (absl::string_view part : absl::StrSplit(absl::GetFlag(FLAGS_concurrency), ',')) {
    int sensors = 1;
    if (!absl::SimpleAtoi(part, &sensors) || sensors < 1) {
      return absl::InvalidArgumentError("--concurrency is a list of sensor counts");
    }
    std::vector<StreamResult> results(sensors);
    std::vector<std::thread> threads;
    const auto start = SteadyClock::now();
    for (int s = 0; s < sensors; ++s) {
      threads.emplace_back([&, s] {
        results[s] = RunSensor(*stub, scans, absl::StrCat("t", sensors, "-", s), past, n, encoding);
      });
    }
    for (auto& t : threads) t.join();
    const double seconds = std::chrono::duration<double>(SteadyClock::now() - start).count();
    int total = 0;
    std::vector<double> lat;
    for (auto& r : results) {
      total += r.predictions;
      lat.insert(lat.end(), r.end_to_end.begin(), r.end_to_end.end());
    }
    // Warm-up scans are in `seconds` too; P-1 per sensor, negligible against n predictions.
    const double throughput = total / seconds;
    if (base == 0) base = throughput;
    std::printf("%10d %14.2f %12.1f %11.2fx\n", sensors, throughput, Median(lat) * 1e3,
                throughput / base);
    out["throughput"].push_back({{"sensors", sensors},
                                 {"predictions_per_s", throughput},
                                 {"p50_ms", Median(lat) * 1e3},
                                 {"gain", throughput / base}});
  }
  server->Shutdown();
  state->batcher().Stop();
  return tools::WriteJsonFile(absl::GetFlag(FLAGS_json_out), out);
}

}  // namespace
}  // namespace lidarcast::server

int main(int argc, char** argv) {
  lidarcast::TuneAllocatorForWindows();
  lidarcast::tools::InitTool(
      argc, argv,
      "lidarcast-server-bench: server overhead per prediction and batching gain.\n"
      "  lidarcast-server-bench [--model M.lcm | --network default] [--predictions 20]\n"
      "                         [--concurrency 1,8] [--json_out server_bench.json]");
  return lidarcast::tools::ExitWith(lidarcast::server::Main());
}
