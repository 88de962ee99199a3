// One network pass on a CUDA device, run as GPU inference services run it: each of a few lanes
// (concurrent callers) has its own CUDA stream, pinned host buffers and, per batch size, a CUDA
// graph captured once after cuDNN's autotuning warm-up and replayed afterwards, so that a batch
// costs two asynchronous copies, one graph launch and one stream synchronisation at the end.
// Batches are padded up to the next captured size (1, 2, 3, 4, 6, 8, 12, 16, 24, 32, 48, 64, ...;
// at most a third of a padded batch is padding).
// Built only against a LibTorch with CUDA (LIDARCAST_WITH_CUDA); elsewhere Create is UNIMPLEMENTED.
#pragma once

#include <ATen/core/Tensor.h>

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "lidarcast/network/tcnet.h"

namespace lidarcast {

struct CudaForwardOptions {
  int lanes = 1;                // concurrent batches, each on its own stream
  bool graphs = true;           // capture and replay CUDA graphs (else eager on the lane's stream)
  bool cudnn_benchmark = true;  // cuDNN autotuning (process-wide), warmed up per batch size
};

// The outputs of one pass, on the host (pageable memory the caller owns).
struct CudaPassOutput {
  at::Tensor range;        // (B, F, H, W)
  at::Tensor mask_prob;    // (B, F, H, W)
  at::Tensor mask_logits;  // (B, F, H, W)
  at::Tensor points;       // (B, F, H, W, 3) when asked: re-projected on the device
};

// The batch sizes captured for batches up to max_batch: the ladder above, cut at max_batch and
// ending with it.
std::vector<int64_t> CapturedBatchSizes(int64_t max_batch);
// The smallest of CapturedBatchSizes(max) that holds batch (batch itself beyond the ladder).
int64_t PaddedBatchSize(int64_t batch, int64_t max_batch);

// The device's name and memory, e.g. "NVIDIA H100 80GB HBM3"; for the CPU its model name.
struct DeviceDescription {
  std::string name;
  int64_t memory_bytes = 0;
};
DeviceDescription DescribeDevice(const std::string& device);

class CudaForward {
 public:
  // pass: the network on device tensors, (B, C, P, H, W) float and prior (B, F, H, W) or undefined
  // -> range and mask logits. window: (C, P, H, W); prior_frames: F when the model takes a prior,
  // else 0; directions: (H, W, 3) unit rays on the device. max_batch: the largest batch the
  // caller will send (padding and capture bound).
  static absl::StatusOr<std::unique_ptr<CudaForward>> Create(
      std::function<TCNetOutput(const at::Tensor&, const at::Tensor&)> pass, int device_index,
      std::vector<int64_t> window, int64_t prior_frames, at::Tensor directions, int64_t max_batch,
      const CudaForwardOptions& options);
  virtual ~CudaForward() = default;

  // Autotunes and captures the given batch sizes on every lane now (else on first use). Before
  // the first Run.
  virtual absl::Status Warm(const std::vector<int64_t>& batch_sizes) = 0;
  // past: (B, C, P, H, W) float32 on the host or the device; prior: (B, F, H, W) or undefined.
  virtual absl::StatusOr<CudaPassOutput> Run(const at::Tensor& past, const at::Tensor& prior,
                                             bool reproject) = 0;
  // Runs fn on a free lane's stream, excluded from captures (eager work such as roll-outs).
  virtual absl::Status RunOnLane(const std::function<void()>& fn) = 0;
  // How many graphs are captured, over all lanes.
  virtual int captured_graphs() const = 0;
  // Why a capture failed (the batch sizes from then on run eagerly); empty when none did.
  virtual std::string graph_error() const = 0;
};

}  // namespace lidarcast
