#include "lidarcast/predict/engine.h"

#include <torch/torch.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "lidarcast/base/parallel_for.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/geometry/range_projector.h"
#include "lidarcast/network/caching_cpu_allocator.h"
#include "lidarcast/network/constant_prior_outputs.h"
#include "lidarcast/network/fast_tcnet.h"
#include "lidarcast/network/onednn_tcnet.h"
#include "lidarcast/network/range_tensor.h"
#include "lidarcast/network/torch_device.h"
#include "lidarcast/predict/cuda_forward.h"

namespace lidarcast {
namespace {

absl::StatusOr<torch::Dtype> ParsePrecision(const std::string& name, const torch::Device& device) {
  if (name == "fp32") return torch::kFloat32;
  if (name == "bf16") return torch::kBFloat16;
  if (name == "fp16") {
    if (!device.is_cuda())
      return absl::InvalidArgumentError("fp16 is offered on CUDA; use bf16 on the CPU");
    return torch::kHalf;
  }
  return absl::InvalidArgumentError(
      absl::StrCat("precision '", name, "' is not fp32, bf16, fp16 or auto"));
}

}  // namespace

namespace {

// The flags line of /proc/cpuinfo, read once.
const std::vector<std::string>& CpuFlags() {
  static const std::vector<std::string> flags = [] {
    std::vector<std::string> out;
    std::ifstream in("/proc/cpuinfo");
    std::string line;
    while (std::getline(in, line)) {
      if (line.rfind("flags", 0) != 0) continue;
      std::istringstream words(line);
      std::string word;
      while (words >> word) out.push_back(word);
      break;
    }
    return out;
  }();
  return flags;
}

bool CpuHas(const std::string& flag) {
  const std::vector<std::string>& flags = CpuFlags();
  return std::find(flags.begin(), flags.end(), flag) != flags.end();
}

}  // namespace

bool CpuHasAvx512Bf16() { return CpuHas("avx512_bf16"); }

std::string ResolvePrecision(const std::string& requested, const std::string& device) {
  if (requested != "auto") return requested;
  const bool cpu = device.empty() || device == "cpu";
  return cpu && CpuHasAvx512Bf16() ? "bf16" : "fp32";
}

struct Engine::Impl {
  LoadedModel model;
  torch::Device device{torch::kCPU};
  std::optional<FastTCNet> fast;
  std::unique_ptr<OneDnnTCNet> graph;
  torch::Dtype dtype = torch::kFloat32;
  std::string precision = "fp32";
  torch::Tensor directions;  // (H, W, 3) on the device
  float mask_threshold = 0.5f;
  std::unique_ptr<CudaForward> cuda;  // on a CUDA device
  DeviceDescription description;

  // (1, C, F, H, W / fold): the logits of a network whose output layer is zero; undefined
  // otherwise.
  torch::Tensor constant_logits;
  // Its outputs per pixel, for a model with a prior on the CPU (EnginePredictor maps windows
  // with them directly).
  std::unique_ptr<ConstantPriorOutputs> constant_prior;

  torch::Tensor Logits(const torch::Tensor& standardized) const {
    if (graph) return graph->Logits(standardized);
    if (fast) return fast->Logits(standardized);
    if (dtype != torch::kFloat32) {
      return model.net.ptr()->Logits(standardized.to(dtype)).to(torch::kFloat);
    }
    return model.net.ptr()->Logits(standardized);
  }

  // One pass of the network: (B, C, P, H, W) -> F frames.
  TCNetOutput Forward(const torch::Tensor& past, const torch::Tensor& prior) const {
    if (constant_logits.defined()) {
      std::vector<int64_t> shape = constant_logits.sizes().vec();
      shape[0] = past.size(0);
      return MapOutputs(constant_logits.expand(shape), model.metadata.network, prior, past);
    }
    return MapOutputs(Logits(model.net->Standardize(past, prior)), model.metadata.network, prior,
                      past);
  }

  // Where the output layer's weights are all zero, its output is its bias for any (finite)
  // input: one forward of an empty window gives the logits of every window.
  void FindConstantLogits() {
    const torch::Tensor weight = model.net->output_layer->conv->weight;
    if (!weight.eq(0).all().item<bool>()) return;
    torch::NoGradGuard no_grad;
    const NetworkConfig& c = model.metadata.network;
    const auto options = torch::TensorOptions().device(device).dtype(torch::kFloat);
    const torch::Tensor past = torch::zeros(
        {1, static_cast<int64_t>(c.input_channels().size()), c.past_frames, c.height, c.width},
        options);
    const torch::Tensor prior =
        c.prior == PriorKind::kNone
            ? torch::Tensor()
            : torch::zeros({1, c.future_frames(), c.height, c.width}, options);
    constant_logits = Logits(model.net->Standardize(past, prior)).contiguous();
    if (c.prior != PriorKind::kNone && device.is_cpu()) {
      constant_prior = std::make_unique<ConstantPriorOutputs>(constant_logits, c);
    }
  }

  absl::Status StartCuda(const EngineOptions& options) {
    const NetworkConfig& c = model.metadata.network;
    CudaForwardOptions co;
    co.lanes = options.cuda_streams;
    co.graphs = options.cuda_graphs;
    co.cudnn_benchmark = options.cudnn_benchmark;
    const std::vector<int64_t> window = {static_cast<int64_t>(c.input_channels().size()),
                                         c.past_frames, c.height, c.width};
    absl::StatusOr<std::unique_ptr<CudaForward>> created = CudaForward::Create(
        [this](const at::Tensor& past, const at::Tensor& prior) { return Forward(past, prior); },
        device.has_index() ? device.index() : 0, window,
        c.prior == PriorKind::kNone ? 0 : c.future_frames(), directions,
        std::max(1, options.max_batch_size), co);
    if (!created.ok()) return created.status();
    cuda = std::move(*created);
    return cuda->Warm({options.warm_batch_sizes.begin(), options.warm_batch_sizes.end()});
  }
};

Engine::Engine(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Engine::~Engine() = default;

absl::StatusOr<std::unique_ptr<Engine>> Engine::Load(const std::filesystem::path& model_path,
                                                     const EngineOptions& options) {
  LIDARCAST_ASSIGN_OR_RETURN(LoadedModel model, LoadModel(model_path));
  return FromModel(std::move(model), options);
}

absl::StatusOr<std::unique_ptr<Engine>> Engine::FromModel(LoadedModel model,
                                                          const EngineOptions& options) {
  absl::StatusOr<torch::Device> device = ParseTorchDevice(options.device);
  if (!device.ok()) return device.status();
  const std::string precision = ResolvePrecision(options.precision, options.device);
  absl::StatusOr<torch::Dtype> dtype = ParsePrecision(precision, *device);
  if (!dtype.ok()) return dtype.status();
  if (device->is_cpu() && *dtype == torch::kBFloat16 &&
      !(CpuHas("avx512bw") && CpuHas("avx512vl") && CpuHas("avx512dq"))) {
    // oneDNN's bf16 convolutions (the only ones LibTorch has on the CPU) need AVX-512.
    return absl::FailedPreconditionError(
        "bf16 on the CPU needs AVX-512 (avx512bw, avx512vl, avx512dq): use fp32 or auto");
  }
  // LibTorch 1.13's own default is the cores its cpuinfo recognises, which on some CPUs (this
  // project's AMD EPYC VMs) is one: "all cores" is resolved here instead, unless OMP_NUM_THREADS
  // says otherwise (LibTorch follows it).
  if (options.threads > 0 || std::getenv("OMP_NUM_THREADS") == nullptr) {
    torch::set_num_threads(internal::ResolveThreads(options.threads));
  }
  if (device->is_cpu() && options.cache_cpu_memory) InstallCachingCpuAllocator();
  auto impl = std::make_unique<Impl>();
  impl->description = DescribeDevice(options.device);
  impl->device = *device;
  impl->dtype = *dtype;
  impl->precision = precision;
  impl->model = std::move(model);
  impl->model.net->eval();
  impl->mask_threshold = impl->model.metadata.network.mask_threshold;
  try {
    impl->model.net->to(*device);
    if (options.fast_path && options.onednn_graph && device->is_cpu() && OneDnnGraphAvailable()) {
      absl::StatusOr<std::unique_ptr<OneDnnTCNet>> graph =
          OneDnnTCNet::Build(impl->model.net, *dtype);
      if (graph.ok()) {
        impl->graph = std::move(*graph);
      } else if (!absl::IsUnimplemented(graph.status())) {
        return graph.status();
      }
    }
    if (options.fast_path && !impl->graph) {
      absl::StatusOr<FastTCNet> fast =
          FastTCNet::Build(impl->model.net, *device, {true, *dtype, device->is_cuda()});
      if (!fast.ok()) return fast.status();
      impl->fast = std::move(*fast);
    } else if (*dtype != torch::kFloat32) {
      impl->model.net->to(*dtype);
      impl->model.net->mean = impl->model.net->mean.to(torch::kFloat);
      impl->model.net->std = impl->model.net->std.to(torch::kFloat);
    }
    LIDARCAST_ASSIGN_OR_RETURN(RangeProjector projector,
                               RangeProjector::Create(impl->model.metadata.sensor));
    impl->directions = PixelDirectionTensor(projector, PixelAnchor::kCenter).to(*device);
    if (options.skip_constant_network) impl->FindConstantLogits();
    if (device->is_cuda()) {
      LIDARCAST_RETURN_IF_ERROR(impl->StartCuda(options));
    }
  } catch (const c10::Error& e) {
    return absl::InternalError(absl::StrCat("setting up the engine: ", e.what_without_backtrace()));
  }
  return std::unique_ptr<Engine>(new Engine(std::move(impl)));
}

const ModelMetadata& Engine::metadata() const { return impl_->model.metadata; }
bool Engine::network_skipped() const { return impl_->constant_logits.defined(); }
const ConstantPriorOutputs* Engine::constant_prior_outputs() const {
  return impl_->constant_prior.get();
}
std::string Engine::device() const { return impl_->device.str(); }
std::string Engine::precision() const { return impl_->precision; }
std::string Engine::device_name() const { return impl_->description.name; }
int64_t Engine::device_memory_bytes() const { return impl_->description.memory_bytes; }
std::string Engine::network_path() const {
  if (impl_->graph) return "onednn-graph";
  const std::string path = impl_->fast ? "fast" : "plain";
  return impl_->cuda && impl_->cuda->captured_graphs() > 0 ? path + "+cuda-graphs" : path;
}
std::string Engine::cuda_graph_error() const {
  return impl_->cuda ? impl_->cuda->graph_error() : std::string();
}
int Engine::past_frames() const { return impl_->model.metadata.network.past_frames; }
int Engine::future_frames() const { return impl_->model.metadata.network.future_frames(); }

absl::Status Engine::CheckPrior(const at::Tensor& prior, int64_t batch, int horizon) const {
  const NetworkConfig& c = impl_->model.metadata.network;
  if (c.prior == PriorKind::kNone) {
    if (prior.defined()) return absl::InvalidArgumentError("this model takes no prior");
    return absl::OkStatus();
  }
  const std::vector<int64_t> want = {batch, c.future_frames(), c.height, c.width};
  if (!prior.defined() || prior.sizes().vec() != want || prior.scalar_type() != torch::kFloat32) {
    return absl::InvalidArgumentError(absl::StrCat("this model refines a ", PriorKindName(c.prior),
                                                   " prediction: give it as float32 (",
                                                   absl::StrJoin(want, ", "), ")"));
  }
  if (horizon > c.future_frames()) {
    return absl::InvalidArgumentError(
        absl::StrCat("a model with a prior predicts at most ", c.future_frames(), " frames"));
  }
  return absl::OkStatus();
}

absl::StatusOr<EnginePrediction> Engine::Predict(const at::Tensor& past_in,
                                                 const PredictOptions& options,
                                                 const at::Tensor& prior_in) const {
  const NetworkConfig& c = impl_->model.metadata.network;
  const int64_t channels = static_cast<int64_t>(c.input_channels().size());
  if (!past_in.defined()) return absl::InvalidArgumentError("no input tensor");
  at::Tensor past = past_in;
  if (past.dim() == 4 && channels == 1) past = past.unsqueeze(1);
  const std::vector<int64_t> want = {channels, c.past_frames, c.height, c.width};
  if (past.dim() != 5 || past.size(0) < 1 || past.sizes().slice(1).vec() != want) {
    return absl::InvalidArgumentError(absl::StrCat("input must be (B, ", absl::StrJoin(want, ", "),
                                                   ")", channels == 1 ? " or (B, P, H, W)" : "",
                                                   ", got (", absl::StrJoin(past_in.sizes(), ", "),
                                                   ")"));
  }
  if (past.scalar_type() != torch::kFloat32)
    return absl::InvalidArgumentError("input must be float32");
  const int horizon = options.horizon > 0 ? options.horizon : c.future_frames();
  if (horizon > 100) return absl::InvalidArgumentError("horizon must be at most 100 frames");
  LIDARCAST_RETURN_IF_ERROR(CheckPrior(prior_in, past.size(0), horizon));
  EnginePrediction out;
  if (impl_->cuda && horizon <= c.future_frames()) {
    // The common case on a GPU: one pass, graphed, outputs on the host.
    LIDARCAST_ASSIGN_OR_RETURN(CudaPassOutput pass,
                               impl_->cuda->Run(past, prior_in, options.reproject));
    out.range = pass.range.narrow(1, 0, horizon);
    out.mask_prob = pass.mask_prob.narrow(1, 0, horizon);
    out.mask_logits = pass.mask_logits.narrow(1, 0, horizon);
    if (options.reproject) out.points = pass.points.narrow(1, 0, horizon);
    return out;
  }
  if (impl_->cuda) {
    // Roll-outs beyond F run eagerly on a lane's stream.
    absl::Status rolled;
    LIDARCAST_RETURN_IF_ERROR(impl_->cuda->RunOnLane([&] {
      rolled = RollOut(past, prior_in, horizon, options.reproject, &out);
      if (!rolled.ok()) return;
      for (at::Tensor* t : {&out.range, &out.mask_prob, &out.mask_logits, &out.points}) {
        if (t->defined()) *t = t->to(torch::kCPU);
      }
    }));
    return rolled.ok() ? absl::StatusOr<EnginePrediction>(std::move(out)) : rolled;
  }
  LIDARCAST_RETURN_IF_ERROR(RollOut(past, prior_in, horizon, options.reproject, &out));
  return out;
}

absl::Status Engine::RollOut(const at::Tensor& past, const at::Tensor& prior_in, int horizon,
                             bool reproject, EnginePrediction* result) const {
  const NetworkConfig& c = impl_->model.metadata.network;
  const int64_t channels = static_cast<int64_t>(c.input_channels().size());
  EnginePrediction& out = *result;
  try {
    torch::InferenceMode guard;
    torch::Tensor window = past.to(impl_->device);
    const torch::Tensor prior = prior_in.defined() ? prior_in.to(impl_->device) : torch::Tensor();
    std::vector<torch::Tensor> ranges, masks, logits;
    int produced = 0;
    while (produced < horizon) {
      const TCNetOutput y = impl_->Forward(window, prior);
      const torch::Tensor prob = torch::sigmoid(y.mask_logits);
      ranges.push_back(y.range);
      masks.push_back(prob);
      logits.push_back(y.mask_logits);
      produced += static_cast<int>(y.range.size(1));
      if (produced >= horizon) break;
      // Auto-regression (range-only models): the predicted frames, masked, become the newest past.
      if (channels != 1) {
        return absl::InvalidArgumentError("horizons beyond F need a range-only model");
      }
      const torch::Tensor fed = torch::where(prob >= impl_->mask_threshold, y.range,
                                             torch::full({}, -1.0f, y.range.options()));
      window = torch::cat({window.squeeze(1), fed}, 1)
                   .narrow(1, -c.past_frames, c.past_frames)
                   .unsqueeze(1)
                   .contiguous();
    }
    out.range = torch::cat(ranges, 1).narrow(1, 0, horizon);
    out.mask_prob = torch::cat(masks, 1).narrow(1, 0, horizon);
    out.mask_logits = torch::cat(logits, 1).narrow(1, 0, horizon);
    if (reproject) out.points = out.range.unsqueeze(-1) * impl_->directions;
  } catch (const c10::Error& e) {
    return absl::InternalError(absl::StrCat("inference failed: ", e.what_without_backtrace()));
  }
  return absl::OkStatus();
}

}  // namespace lidarcast
