// lidarcast-bench engine: forward-pass speed of the plain LibTorch module against the fast path,
// per batch size and precision, as JSON and a table.
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "absl/flags/flag.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/cli/json_output.h"
#include "lidarcast/cli/network_flags.h"
#include "lidarcast/cli/progress_bar.h"
#include "lidarcast/cli/tool_main.h"
#include "lidarcast/geometry/chamfer.h"
#include "lidarcast/geometry/range_projector.h"
#include "lidarcast/io/kitti_sequence.h"
#include "lidarcast/predict/engine.h"
#include "lidarcast/train/precision_comparison.h"
#include "lidarcast/train/window_dataset.h"

ABSL_FLAG(std::string, model, "", "Model file to time (default: random weights, see --configs)");
ABSL_FLAG(std::string, configs, "default,small",
          "Architectures with random weights: default, small");
ABSL_FLAG(std::string, batches, "1,2,4,8", "Batch sizes");
ABSL_FLAG(std::string, paths, "plain,fast,onednn",
          "plain (the LibTorch module), fast (FastTCNet on ATen), onednn (the oneDNN graph)");
ABSL_FLAG(std::string, precisions, "fp32", "fp32, bf16, fp16 (CUDA)");
ABSL_FLAG(int, repeats, 5, "Timed forwards per point (the median is reported)");
ABSL_FLAG(int, warmup, 1, "Untimed forwards first");
ABSL_FLAG(int, plain_max_batch, 8, "Largest batch timed on the plain path (it is slow on CPU)");
ABSL_FLAG(std::string, device, "cpu", "cpu or cuda[:N]");
ABSL_FLAG(std::string, cuda_graphs, "on",
          "CUDA: on, off or on,off (each batch size's pass captured once and replayed)");
ABSL_FLAG(int, threads, 0, "CPU threads (0: all cores)");
ABSL_FLAG(std::string, json_out, "out/engine_bench.json",
          "Where the JSON goes (its folder is made)");
ABSL_FLAG(std::string, dataset, "", "precision: dataset root holding sequences/");
ABSL_FLAG(std::string, sequences, "", "precision: sequences to evaluate on");
ABSL_FLAG(int, samples, 50, "precision: windows to evaluate (evenly spread)");

namespace lidarcast {
namespace {

absl::StatusOr<std::vector<int>> IntList(const std::string& text) {
  std::vector<int> out;
  for (absl::string_view part : absl::StrSplit(text, ',', absl::SkipEmpty())) {
    int v = 0;
    if (!absl::SimpleAtoi(part, &v) || v < 1 || v > 256) {
      return absl::InvalidArgumentError(
          absl::StrCat("'", part, "' is not a batch size in [1, 256]"));
    }
    out.push_back(v);
  }
  return out;
}

absl::StatusOr<LoadedModel> RandomModel(const std::string& name) {
  LoadedModel m;
  if (name == "default") {
    m.metadata.network = DefaultNetworkConfig();
  } else if (name == "small") {
    m.metadata.network = SmallNetworkConfig();
  } else {
    return absl::InvalidArgumentError(absl::StrCat("config '", name, "' is not default or small"));
  }
  m.metadata.sensor = tools::SensorForNetwork(*SensorPreset("hdl64e"), m.metadata.network);
  torch::manual_seed(1);
  m.net = TCNet(m.metadata.network);
  m.net->eval();
  return m;
}

absl::StatusOr<LoadedModel> GetModel(const std::string& config) {
  if (!absl::GetFlag(FLAGS_model).empty()) return LoadModel(absl::GetFlag(FLAGS_model));
  return RandomModel(config);
}

absl::StatusOr<double> MedianMs(const Engine& engine, const torch::Tensor& input) {
  // A model with a prior gets one of the input's shape (P = F): the network's time only.
  const torch::Tensor prior =
      engine.metadata().network.prior == PriorKind::kNone ? torch::Tensor() : input.clone();
  for (int i = 0; i < absl::GetFlag(FLAGS_warmup); ++i) {
    LIDARCAST_RETURN_IF_ERROR(engine.Predict(input, {}, prior).status());
  }
  std::vector<double> ms;
  for (int i = 0; i < std::max(1, absl::GetFlag(FLAGS_repeats)); ++i) {
    const auto start = std::chrono::steady_clock::now();
    absl::StatusOr<EnginePrediction> p = engine.Predict(input, {}, prior);
    if (!p.ok()) return p.status();  // a failed forward is not timed
    if (p->range.is_cuda()) torch::cuda::synchronize();
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
                     .count());
  }
  std::sort(ms.begin(), ms.end());
  return ms[ms.size() / 2];
}

// Chamfer distance per step of each precision's predictions against the true future, on
// windows of a dataset: what reduced precision costs in accuracy.
absl::Status Precision() {
  const std::string model_path = absl::GetFlag(FLAGS_model);
  if (model_path.empty() || absl::GetFlag(FLAGS_dataset).empty() ||
      absl::GetFlag(FLAGS_sequences).empty()) {
    return absl::InvalidArgumentError(
        "usage: lidarcast-bench precision --model M --dataset D --sequences S");
  }
  LIDARCAST_ASSIGN_OR_RETURN(ModelMetadata meta, ReadModelMetadata(model_path));
  LIDARCAST_ASSIGN_OR_RETURN(std::vector<std::string> ids,
                             ParseSequenceList(absl::GetFlag(FLAGS_sequences)));
  LIDARCAST_ASSIGN_OR_RETURN(
      WindowDataset data,
      WindowDataset::Load(absl::GetFlag(FLAGS_dataset), ids, meta.sensor, meta.network.past_frames,
                          meta.network.future_frames(), {}, meta.network.prior));
  const std::vector<std::string> precisions =
      absl::StrSplit(absl::GetFlag(FLAGS_precisions), ',', absl::SkipEmpty());
  const int64_t n = std::min<int64_t>(data.size(), std::max(1, absl::GetFlag(FLAGS_samples)));
  tools::ProgressBar bar("precision", n);
  LIDARCAST_ASSIGN_OR_RETURN(
      PrecisionComparison cmp,
      ComparePrecisions(model_path, data, precisions, n, absl::GetFlag(FLAGS_device),
                        [&](int64_t k) { bar.Update(k); }));
  bar.Finish();
  nlohmann::json rows = nlohmann::json::array();
  std::printf("%-6s", "step");
  for (const auto& p : cmp.precisions) std::printf(" %14s", (p + " CD m^2").c_str());
  std::printf(" %16s\n", "rel. to first");
  for (size_t f = 0; f < cmp.windows_per_step.size(); ++f) {
    std::printf("%-6zu", f + 1);
    nlohmann::json row = {{"step", f + 1}, {"samples", cmp.windows_per_step[f]}};
    for (size_t e = 0; e < cmp.precisions.size(); ++e) {
      row[cmp.precisions[e]] = cmp.chamfer[e][f];
      std::printf(" %14.5f", cmp.chamfer[e][f]);
    }
    const double base = cmp.chamfer.front()[f], last = cmp.chamfer.back()[f];
    row["relative_difference_last_vs_first"] = base > 0 ? (last - base) / base : 0.0;
    std::printf(" %+15.3f%%\n", base > 0 ? 100.0 * (last - base) / base : 0.0);
    rows.push_back(row);
  }
  const nlohmann::json out = {{"benchmark", "precision"},
                              {"model", model_path},
                              {"sequences", absl::GetFlag(FLAGS_sequences)},
                              {"windows", n},
                              {"steps", rows}};
  return tools::WriteJsonFile(absl::GetFlag(FLAGS_json_out), out);
}

absl::Status Run(const std::vector<std::string>& args) {
  if (!args.empty() && args[0] == "precision") return Precision();
  if (args.empty() || args[0] != "engine") {
    return absl::InvalidArgumentError(
        "usage: lidarcast-bench engine|precision [flags] (see --help)");
  }
  LIDARCAST_ASSIGN_OR_RETURN(std::vector<int> batches, IntList(absl::GetFlag(FLAGS_batches)));
  std::vector<std::string> configs =
      absl::StrSplit(absl::GetFlag(FLAGS_configs), ',', absl::SkipEmpty());
  if (!absl::GetFlag(FLAGS_model).empty()) configs = {"model"};
  const std::vector<std::string> paths =
      absl::StrSplit(absl::GetFlag(FLAGS_paths), ',', absl::SkipEmpty());
  const std::vector<std::string> precisions =
      absl::StrSplit(absl::GetFlag(FLAGS_precisions), ',', absl::SkipEmpty());
  struct Point {
    std::string config, path, precision;
    int batch;
    bool graphs;
  };
  const bool cuda = absl::StartsWith(absl::GetFlag(FLAGS_device), "cuda");
  std::vector<bool> graph_modes;
  for (absl::string_view mode : absl::StrSplit(absl::GetFlag(FLAGS_cuda_graphs), ',')) {
    if (mode != "on" && mode != "off")
      return absl::InvalidArgumentError("--cuda_graphs takes on, off or on,off");
    if (cuda || graph_modes.empty()) graph_modes.push_back(cuda && mode == "on");
  }
  std::vector<Point> points;
  for (const auto& c : configs) {
    for (const auto& precision : precisions) {
      for (const auto& path : paths) {
        if (path != "plain" && path != "fast" && path != "onednn")
          return absl::InvalidArgumentError("--paths takes plain, fast and onednn");
        for (int b : batches) {
          if (path == "plain" && b > absl::GetFlag(FLAGS_plain_max_batch)) continue;
          for (bool graphs : graph_modes) points.push_back({c, path, precision, b, graphs});
        }
      }
    }
  }
  tools::ProgressBar bar("bench", static_cast<int64_t>(points.size()));
  nlohmann::json rows = nlohmann::json::array();
  // Written after every point, so that a run stopped at a time limit keeps what it measured.
  auto write_json = [&](bool complete) {
    const nlohmann::json out = {{"benchmark", "engine"},
                                {"threads", torch::get_num_threads()},
                                {"repeats", absl::GetFlag(FLAGS_repeats)},
                                {"complete", complete},
                                {"results", rows}};
    return tools::WriteJsonFile(absl::GetFlag(FLAGS_json_out), out);
  };
  for (size_t i = 0; i < points.size(); ++i) {
    const Point& pt = points[i];
    bar.Update(static_cast<int64_t>(i),
               absl::StrCat(pt.config, " ", pt.path, " ", pt.precision, " b", pt.batch));
    LIDARCAST_ASSIGN_OR_RETURN(LoadedModel model, GetModel(pt.config));
    const NetworkConfig net = model.metadata.network;
    EngineOptions options;
    options.device = absl::GetFlag(FLAGS_device);
    options.threads = absl::GetFlag(FLAGS_threads);
    options.fast_path = pt.path != "plain";
    options.onednn_graph = pt.path == "onednn";
    options.precision = pt.precision;
    options.cuda_graphs = pt.graphs;
    options.max_batch_size = pt.batch;
    absl::StatusOr<std::unique_ptr<Engine>> made = Engine::FromModel(std::move(model), options);
    if (!made.ok()) {
      std::fprintf(stderr, "\nskipped %s %s %s b%d: %s\n", pt.config.c_str(), pt.path.c_str(),
                   pt.precision.c_str(), pt.batch, std::string(made.status().message()).c_str());
      continue;
    }
    const std::unique_ptr<Engine> engine = std::move(*made);
    if (pt.path == "onednn" && engine->network_path() != "onednn-graph") {
      std::fprintf(stderr,
                   "\nskipped %s %s b%d: no oneDNN graph here (CPU builds with "
                   "libdnnl-dev only; bf16 needs AVX-512)\n",
                   pt.config.c_str(), pt.precision.c_str(), pt.batch);
      continue;
    }
    torch::manual_seed(2);
    const torch::Tensor input =
        torch::rand({pt.batch, net.past_frames, net.height, net.width}) * 50 + 1;
    const absl::StatusOr<double> timed = MedianMs(*engine, input);
    if (!timed.ok()) {
      std::fprintf(stderr, "\nfailed %s %s %s b%d: %s\n", pt.config.c_str(), pt.path.c_str(),
                   pt.precision.c_str(), pt.batch, std::string(timed.status().message()).c_str());
      continue;
    }
    const double ms = *timed;
    const double gflops = 2.0 * static_cast<double>(net.Macs()) * pt.batch / (ms * 1e-3) / 1e9;
    rows.push_back({{"config", pt.config},
                    {"height", net.height},
                    {"width", net.width},
                    {"path", pt.path},
                    {"precision", pt.precision},
                    {"batch", pt.batch},
                    {"ms_per_forward", ms},
                    {"predictions_per_s", pt.batch * 1000.0 / ms},
                    {"gflop_per_s", gflops},
                    {"gmac_per_window", net.Macs() / 1e9},
                    {"cuda_graphs", pt.graphs},
                    {"network_path", engine->network_path()},
                    {"device", engine->device()},
                    {"device_name", engine->device_name()},
                    {"cuda_graph_error", engine->cuda_graph_error()}});
    LIDARCAST_RETURN_IF_ERROR(write_json(false));
  }
  bar.Finish();
  std::printf("%-8s %-10s %-17s %-5s %6s %12s %14s %10s\n", "config", "size", "path", "prec",
              "batch", "ms/forward", "predictions/s", "GFLOP/s");
  for (const auto& r : rows) {
    std::printf("%-8s %4dx%-5d %-17s %-5s %6d %12.2f %14.2f %10.1f\n",
                r["config"].get<std::string>().c_str(), r["height"].get<int>(),
                r["width"].get<int>(), r["network_path"].get<std::string>().c_str(),
                r["precision"].get<std::string>().c_str(), r["batch"].get<int>(),
                r["ms_per_forward"].get<double>(), r["predictions_per_s"].get<double>(),
                r["gflop_per_s"].get<double>());
  }
  return write_json(true);
}

}  // namespace
}  // namespace lidarcast

int main(int argc, char** argv) {
  const std::vector<std::string> args = lidarcast::tools::InitTool(
      argc, argv,
      "Benchmarks of the inference engine.\n"
      "  lidarcast-bench engine [--configs default,small] [--batches 1,2,4,8] [--paths "
      "plain,fast,onednn]\n"
      "                         [--precisions fp32,bf16] [--device cpu]\n"
      "Prints ms per forward (median), predictions per second and GFLOP/s, and writes JSON.\n"
      "  lidarcast-bench precision --model M --dataset D --sequences S [--precisions fp32,bf16]\n"
      "Chamfer distance per step of each precision's predictions against the true future.");
  return lidarcast::tools::ExitWith(lidarcast::Run(args));
}
