// The inference engine the server batches onto: a model file loaded onto a device, run in
// inference mode on batches of windows. Predict may be called from several threads at once.
#pragma once

#include <ATen/core/Tensor.h>

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "lidarcast/network/model_file.h"

namespace lidarcast {

class ConstantPriorOutputs;

struct EngineOptions {
  std::string device = "cpu";  // "cpu", "cuda" or "cuda:N"
  int threads = 0;  // intra-op CPU threads (process-wide in LibTorch); 0: the hardware threads
  bool fast_path = true;  // FastTCNet (folded batch norm, oneDNN) instead of the plain module
  // With fast_path on the CPU: the whole network as one oneDNN graph (onednn_tcnet.h) where the
  // build has it and the model suits it, else FastTCNet's ATen path.
  bool onednn_graph = true;
  // "fp32", "bf16" (CPU with AVX-512 BF16, CUDA), "fp16" (CUDA) or "auto" (ResolvePrecision).
  std::string precision = "fp32";
  // Install the process-wide caching CPU allocator (caching_cpu_allocator.h) on a CPU engine.
  bool cache_cpu_memory = true;
  // CUDA (cuda_forward.h): batches run at once, each on its own stream with its own pinned
  // buffers and graphs; CUDA graphs per batch size; cuDNN autotuning; the batch sizes warmed up
  // and captured at load (others on first use); the largest batch the caller sends.
  int cuda_streams = 1;
  bool cuda_graphs = true;
  bool cudnn_benchmark = true;
  std::vector<int> warm_batch_sizes;
  int max_batch_size = 64;
  // A network whose output layer is all zeros (a fusion model's, or a prior model's before
  // training) gives its output bias whatever the input: its forward is skipped and the bias
  // stands for the logits. Off runs the network anyway (tests compare the two).
  bool skip_constant_network = true;
};

// Whether this CPU has AVX-512 BF16 (the avx512_bf16 flag of /proc/cpuinfo).
bool CpuHasAvx512Bf16();

// "auto" becomes "bf16" on a CPU device with AVX-512 BF16 (about 1.5x faster for the shipped model,
// Chamfer distance within 1%: docs/PERFORMANCE.md) and "fp32" elsewhere (CUDA included, until
// measured there); any other name is returned as it is.
std::string ResolvePrecision(const std::string& requested, const std::string& device);

struct PredictOptions {
  // Frames to predict: 0 for the network's F; fewer are cut, more are rolled out
  // auto-regressively (predicted frames, masked, are fed back as the newest past frames).
  int horizon = 0;
  bool reproject = false;  // also return the points (re-projected on the engine's device)
};

// On the CPU engine's device or, for a CUDA engine, copied back to the host.
struct EnginePrediction {
  at::Tensor range;        // (B, F', H, W) metres
  at::Tensor mask_prob;    // (B, F', H, W) probability that the pixel holds a point
  at::Tensor mask_logits;  // (B, F', H, W), the network's raw mask output
  at::Tensor points;       // (B, F', H, W, 3) when reproject; use with mask_prob >= threshold
};

class Engine {
 public:
  static absl::StatusOr<std::unique_ptr<Engine>> Load(const std::filesystem::path& model_path,
                                                      const EngineOptions& options = {});
  static absl::StatusOr<std::unique_ptr<Engine>> FromModel(LoadedModel model,
                                                           const EngineOptions& options = {});
  ~Engine();

  const ModelMetadata& metadata() const;
  // Whether the network's forward is skipped (EngineOptions::skip_constant_network).
  bool network_skipped() const;
  // For a skipped network with a prior on the CPU: its outputs per pixel, which give what
  // Predict() gives at horizon F without tensors (nullptr otherwise).
  const ConstantPriorOutputs* constant_prior_outputs() const;
  std::string device() const;
  // The device's model name ("NVIDIA H100 80GB HBM3", or the CPU's) and memory in bytes.
  std::string device_name() const;
  int64_t device_memory_bytes() const;
  std::string precision() const;  // as resolved: "fp32", "bf16" or "fp16"
  // What runs the network: "onednn-graph", "fast" (FastTCNet on ATen or cuDNN), "plain" (the
  // module), with "+cuda-graphs" when CUDA graphs replay it.
  std::string network_path() const;
  // CUDA: why capturing a CUDA graph failed (those batch sizes then run eagerly); else empty.
  std::string cuda_graph_error() const;
  int past_frames() const;
  int future_frames() const;

  // past: (B, P, H, W) ranges with -1 at invalid pixels (range-only models), or
  // (B, C, P, H, W) with the model's input channels; on any device, float32. prior: for models
  // with a prior (metadata().network.prior), its (B, F, H, W) range images; horizons beyond F
  // are then refused.
  absl::StatusOr<EnginePrediction> Predict(const at::Tensor& past,
                                           const PredictOptions& options = {},
                                           const at::Tensor& prior = {}) const;

 private:
  struct Impl;
  absl::Status CheckPrior(const at::Tensor& prior, int64_t batch, int horizon) const;
  // Eager passes until horizon frames (fed back auto-regressively beyond F).
  absl::Status RollOut(const at::Tensor& past, const at::Tensor& prior, int horizon, bool reproject,
                       EnginePrediction* out) const;
  explicit Engine(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace lidarcast
