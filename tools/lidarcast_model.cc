// lidarcast-model: inspect model files, import models trained with the reference
// implementation, and predict from a window without the server.
#include <torch/torch.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "absl/flags/flag.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/cli/json_output.h"
#include "lidarcast/cli/network_flags.h"
#include "lidarcast/cli/sensor_flags.h"
#include "lidarcast/cli/tool_main.h"
#include "lidarcast/geometry/range_projector.h"
#include "lidarcast/io/kitti_io.h"
#include "lidarcast/io/npy.h"
#include "lidarcast/io/ply.h"
#include "lidarcast/predict/engine.h"
#include "lidarcast/predict/engine_predictor.h"

ABSL_FLAG(std::string, state_dict, "",
          "import: a plain PyTorch state dict (tools/convert_checkpoint.py)");
ABSL_FLAG(std::string, network, "default",
          "import: default, small, or a JSON file of NetworkConfig");
ABSL_FLAG(std::string, out, "", "import: the model file to write; predict: the .npy to write");
ABSL_FLAG(std::string, data, "", "import: provenance, what the model was trained on");
ABSL_FLAG(int, epochs, 0, "import: provenance, epochs trained");
ABSL_FLAG(std::string, input, "",
          "predict: (P, H, W) .npy of ranges (-1 invalid) or a folder of P .bin scans");
ABSL_FLAG(std::string, ply_dir, "", "predict: also write the masked predicted clouds as PLY here");
ABSL_FLAG(std::string, device, "cpu", "predict: cpu or cuda[:N]");
ABSL_FLAG(std::string, precision, "fp32", "predict: fp32, bf16, fp16 (CUDA)");
ABSL_FLAG(int, horizon, 0, "predict: frames to predict (0: the model's F; more roll out)");
ABSL_FLAG(std::string, json_out, "", "info: also write the description as JSON here");
ABSL_FLAG(uint64_t, seed, 0, "init: seed of the random weights");

namespace lidarcast {
namespace {

namespace fs = std::filesystem;

nlohmann::json Describe(const ModelMetadata& m) {
  nlohmann::json d = nlohmann::json::parse(ModelMetadataToJson(m));
  d["parameters"] = m.network.ParameterCount();
  d["gmac_per_window"] = m.network.Macs() / 1e9;
  d["past_frames"] = m.network.past_frames;
  d["future_frames"] = m.network.future_frames();
  return d;
}

absl::Status Info(const std::vector<std::string>& args) {
  if (args.size() != 2) return absl::InvalidArgumentError("usage: lidarcast-model info MODEL");
  LIDARCAST_ASSIGN_OR_RETURN(ModelMetadata m, ReadModelMetadata(args[1]));
  const nlohmann::json d = Describe(m);
  std::printf("model        %s\n", args[1].c_str());
  std::printf("network      P=%d F=%d %dx%d channels %s skips %s norm %s circular %s\n",
              m.network.past_frames, m.network.future_frames(), m.network.height, m.network.width,
              d["network"]["channels"].dump().c_str(), d["network"]["skip_channels"].dump().c_str(),
              std::string(NormKindName(m.network.norm)).c_str(),
              m.network.circular_padding ? "yes" : "no");
  const char* prior = "none (predicts from the past scans alone)";
  if (m.network.prior == PriorKind::kRayTracing) {
    prior = "ray_tracing (refines the ray-tracing baseline)";
  } else if (m.network.prior == PriorKind::kFusion) {
    prior = "fusion (a learned per-pixel choice among the baselines' points)";
  }
  std::printf("prior        %s\n", prior);
  if (m.fusion) {
    std::string widths;
    for (const DenseLayer& l : m.fusion->layers) absl::StrAppend(&widths, l.inputs, "-");
    absl::StrAppend(&widths, kFusionChoices);
    std::printf("selector     %s, %lld parameters\n", widths.c_str(),
                static_cast<long long>(m.fusion->ParameterCount()));
  }
  std::printf("parameters   %lld\n", static_cast<long long>(m.network.ParameterCount()));
  std::printf("compute      %.2f GMAC per window\n", m.network.Macs() / 1e9);
  std::printf("range        %.1f-%.1f m, mask threshold %.2f\n", m.network.min_range_m,
              m.network.max_range_m, m.network.mask_threshold);
  std::printf("sensor       %s %dx%d fov %+.1f/%+.1f deg\n", m.sensor.name.c_str(), m.sensor.height,
              m.sensor.width, m.sensor.fov_up_deg, m.sensor.fov_down_deg);
  std::printf("provenance   data '%s', %d epochs, losses '%s', lidarcast %s\n",
              m.provenance.data.c_str(), m.provenance.epochs, m.provenance.losses.c_str(),
              m.provenance.code_version.c_str());
  if (!absl::GetFlag(FLAGS_json_out).empty()) {
    return tools::WriteJsonFile(absl::GetFlag(FLAGS_json_out), d);
  }
  return absl::OkStatus();
}

absl::Status Import() {
  if (absl::GetFlag(FLAGS_state_dict).empty() || absl::GetFlag(FLAGS_out).empty()) {
    return absl::InvalidArgumentError(
        "usage: lidarcast-model import --state_dict FILE --out MODEL [--network ...]");
  }
  ModelMetadata m;
  LIDARCAST_ASSIGN_OR_RETURN(m.network, tools::NetworkByName(absl::GetFlag(FLAGS_network)));
  LIDARCAST_ASSIGN_OR_RETURN(SensorConfig sensor, tools::SensorFromFlags());
  m.sensor = tools::SensorForNetwork(sensor, m.network);
  m.provenance.data = absl::GetFlag(FLAGS_data);
  m.provenance.epochs = absl::GetFlag(FLAGS_epochs);
  m.provenance.code_version = LIDARCAST_VERSION;
  m.provenance.notes = absl::StrCat("imported from ", absl::GetFlag(FLAGS_state_dict));
  LIDARCAST_ASSIGN_OR_RETURN(StateDict weights,
                             ReadTorchStateDict(absl::GetFlag(FLAGS_state_dict)));
  TCNet net(m.network);
  LIDARCAST_RETURN_IF_ERROR(SetStateDict(net, weights));
  LIDARCAST_RETURN_IF_ERROR(SaveModel(absl::GetFlag(FLAGS_out), m, net));
  std::printf("wrote %s: %lld parameters, %dx%d, P=%d F=%d\n", absl::GetFlag(FLAGS_out).c_str(),
              static_cast<long long>(m.network.ParameterCount()), m.network.height, m.network.width,
              m.network.past_frames, m.network.future_frames());
  return absl::OkStatus();
}

// (P, H, W) ranges from an .npy or from the first P scans of a folder of .bin files.
absl::StatusOr<torch::Tensor> ReadWindow(const fs::path& input, const ModelMetadata& m) {
  const NetworkConfig& c = m.network;
  if (fs::is_directory(input)) {
    std::vector<fs::path> scans;
    for (const auto& e : fs::directory_iterator(input)) {
      if (e.path().extension() == ".bin") scans.push_back(e.path());
    }
    std::sort(scans.begin(), scans.end());
    if (static_cast<int>(scans.size()) < c.past_frames) {
      return absl::InvalidArgumentError(absl::StrCat(
          input.string(), ": ", scans.size(), " .bin scans, the model needs ", c.past_frames));
    }
    LIDARCAST_ASSIGN_OR_RETURN(RangeProjector projector, RangeProjector::Create(m.sensor));
    torch::Tensor window = torch::empty({c.past_frames, c.height, c.width});
    for (int t = 0; t < c.past_frames; ++t) {
      LIDARCAST_ASSIGN_OR_RETURN(PointCloud cloud, ReadKittiScan(scans[t]));
      const RangeImage image = projector.Project(cloud, {false});
      std::memcpy(window[t].data_ptr<float>(), image.range.data(),
                  image.range.size() * sizeof(float));
    }
    return window;
  }
  LIDARCAST_ASSIGN_OR_RETURN(NpyArray array, ReadNpy(input));
  const std::vector<int64_t> want = {c.past_frames, c.height, c.width};
  if (array.dtype != NpyDtype::kFloat32 || array.shape != want) {
    return absl::InvalidArgumentError(absl::StrFormat("%s: expected float32 of shape (%d, %d, %d)",
                                                      input.string(), c.past_frames, c.height,
                                                      c.width));
  }
  return torch::from_blob(array.f32.data(), want, torch::kFloat).clone();
}

absl::Status Predict(const std::vector<std::string>& args) {
  if (args.size() != 2 || absl::GetFlag(FLAGS_input).empty() || absl::GetFlag(FLAGS_out).empty()) {
    return absl::InvalidArgumentError(
        "usage: lidarcast-model predict MODEL --input WINDOW --out PRED.npy");
  }
  EngineOptions options;
  options.device = absl::GetFlag(FLAGS_device);
  options.precision = absl::GetFlag(FLAGS_precision);
  LIDARCAST_ASSIGN_OR_RETURN(std::unique_ptr<Engine> engine, Engine::Load(args[1], options));
  const ModelMetadata& m = engine->metadata();
  LIDARCAST_ASSIGN_OR_RETURN(torch::Tensor window, ReadWindow(absl::GetFlag(FLAGS_input), m));
  PredictOptions po;
  po.horizon = absl::GetFlag(FLAGS_horizon);
  // A model with a prior refines a baseline's prediction of this window (motion by ICP).
  LIDARCAST_ASSIGN_OR_RETURN(std::unique_ptr<Predictor> prior_predictor, MakePriorPredictor(m));
  torch::Tensor prior;
  if (prior_predictor != nullptr) {
    PredictorInput in;
    const int64_t pixels = static_cast<int64_t>(m.network.height) * m.network.width;
    for (int t = 0; t < m.network.past_frames; ++t) {
      const float* r = window[t].contiguous().data_ptr<float>();
      in.past_ranges.emplace_back(r, r + pixels);
    }
    LIDARCAST_ASSIGN_OR_RETURN(PredictorOutput o, PredictPrior(*prior_predictor, in));
    prior = StackRangeImages({&o.ranges}, m.network.height, m.network.width);
  }
  LIDARCAST_ASSIGN_OR_RETURN(EnginePrediction p, engine->Predict(window.unsqueeze(0), po, prior));
  const torch::Tensor out = torch::stack({p.range[0], p.mask_prob[0]}).to(torch::kCPU).contiguous();
  const int64_t frames = out.size(1);
  LIDARCAST_RETURN_IF_ERROR(WriteNpy(absl::GetFlag(FLAGS_out),
                                     {2, frames, m.network.height, m.network.width},
                                     absl::MakeConstSpan(out.data_ptr<float>(), out.numel())));
  if (!absl::GetFlag(FLAGS_ply_dir).empty()) {
    const fs::path dir = absl::GetFlag(FLAGS_ply_dir);
    std::error_code ec;
    fs::create_directories(dir, ec);
    LIDARCAST_ASSIGN_OR_RETURN(RangeProjector projector, RangeProjector::Create(m.sensor));
    ReprojectionOptions ro;
    ro.mask_threshold = m.network.mask_threshold;
    const int64_t pixels = static_cast<int64_t>(m.network.height) * m.network.width;
    for (int64_t f = 0; f < frames; ++f) {
      const float* r = out.data_ptr<float>() + f * pixels;
      const float* mask = out.data_ptr<float>() + (frames + f) * pixels;
      LIDARCAST_RETURN_IF_ERROR(
          WritePly(dir / absl::StrFormat("future_%02d.ply", f + 1),
                   projector.Reproject(absl::MakeConstSpan(r, pixels),
                                       absl::MakeConstSpan(mask, pixels), ro)));
    }
  }
  std::printf("wrote %s: (2, %lld, %d, %d) predicted ranges and mask probabilities\n",
              absl::GetFlag(FLAGS_out).c_str(), static_cast<long long>(frames), m.network.height,
              m.network.width);
  return absl::OkStatus();
}

// A model with random weights: for trying the tools, the engine and the server before training.
absl::Status Init() {
  if (absl::GetFlag(FLAGS_out).empty()) {
    return absl::InvalidArgumentError("usage: lidarcast-model init --network small --out MODEL");
  }
  ModelMetadata m;
  LIDARCAST_ASSIGN_OR_RETURN(m.network, tools::NetworkByName(absl::GetFlag(FLAGS_network)));
  LIDARCAST_ASSIGN_OR_RETURN(SensorConfig sensor, tools::SensorFromFlags());
  m.sensor = tools::SensorForNetwork(sensor, m.network);
  m.provenance.data = "none: random weights, untrained";
  m.provenance.code_version = LIDARCAST_VERSION;
  torch::manual_seed(absl::GetFlag(FLAGS_seed));
  TCNet net(m.network);
  net->eval();
  LIDARCAST_RETURN_IF_ERROR(SaveModel(absl::GetFlag(FLAGS_out), m, net));
  std::printf("wrote %s: UNTRAINED (random weights), %lld parameters, %dx%d\n",
              absl::GetFlag(FLAGS_out).c_str(), static_cast<long long>(m.network.ParameterCount()),
              m.network.height, m.network.width);
  return absl::OkStatus();
}

absl::Status Run(const std::vector<std::string>& args) {
  if (args.empty())
    return absl::InvalidArgumentError("usage: lidarcast-model info|import|predict (see --help)");
  if (args[0] == "info") return Info(args);
  if (args[0] == "import") return Import();
  if (args[0] == "predict") return Predict(args);
  if (args[0] == "init") return Init();
  return absl::InvalidArgumentError(
      absl::StrCat("unknown command '", args[0], "': info, import, predict or init"));
}

}  // namespace
}  // namespace lidarcast

int main(int argc, char** argv) {
  const std::vector<std::string> args = lidarcast::tools::InitTool(
      argc, argv,
      "Model files of lidarcast.\n"
      "  lidarcast-model info MODEL\n"
      "  lidarcast-model import --state_dict SD.pt --network default|small|net.json --out MODEL\n"
      "      (reference checkpoints first through tools/convert_checkpoint.py)\n"
      "  lidarcast-model predict MODEL --input WINDOW.npy|SCAN_FOLDER --out PRED.npy [--ply_dir "
      "D]\n"
      "      WINDOW: (P, H, W) float32 ranges, -1 invalid; PRED: (2, F, H, W) ranges, mask "
      "probabilities\n"
      "  lidarcast-model init --network default|small --out MODEL   (random weights, untrained)");
  return lidarcast::tools::ExitWith(lidarcast::Run(args));
}
