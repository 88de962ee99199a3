#include "lidarcast/predict/cuda_forward.h"

#include <torch/torch.h>

#include <fstream>
#include <map>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"
#include "absl/synchronization/mutex.h"

#if LIDARCAST_WITH_CUDA
#include <ATen/cuda/CUDAContext.h>
#include <ATen/cuda/CUDAEvent.h>
#include <ATen/cuda/CUDAGraph.h>
#include <c10/cuda/CUDAGuard.h>
#include <c10/cuda/CUDAStream.h>
#endif

namespace lidarcast {

std::vector<int64_t> CapturedBatchSizes(int64_t max_batch) {
  // 1, 2, 3, 4, 6, 8, 12, 16, ...: powers of two and the halfway points, so that at most a third
  // of a padded batch is padding.
  std::vector<int64_t> sizes;
  if (max_batch < 1) return sizes;
  if (max_batch > 1) sizes.push_back(1);
  for (int64_t p = 2; p < max_batch; p *= 2) {
    sizes.push_back(p);
    if (p + p / 2 < max_batch) sizes.push_back(p + p / 2);
  }
  sizes.push_back(max_batch);
  return sizes;
}

int64_t PaddedBatchSize(int64_t batch, int64_t max_batch) {
  for (int64_t size : CapturedBatchSizes(max_batch)) {
    if (size >= batch) return size;
  }
  return batch;
}

namespace {

DeviceDescription DescribeCpu() {
  DeviceDescription d;
  std::ifstream cpuinfo("/proc/cpuinfo");
  std::string line;
  while (std::getline(cpuinfo, line)) {
    if (line.rfind("model name", 0) == 0) {
      const size_t colon = line.find(':');
      if (colon != std::string::npos)
        d.name = std::string(absl::StripAsciiWhitespace(line.substr(colon + 1)));
      break;
    }
  }
  std::ifstream meminfo("/proc/meminfo");
  std::string key;
  int64_t kib = 0;
  if (meminfo >> key >> kib && key == "MemTotal:") d.memory_bytes = kib * 1024;
  if (d.name.empty()) d.name = "cpu";
  return d;
}

}  // namespace

#if LIDARCAST_WITH_CUDA

DeviceDescription DescribeDevice(const std::string& device) {
  try {
    const torch::Device d(device);
    if (!d.is_cuda()) return DescribeCpu();
    if (!torch::cuda::is_available()) return {"cuda (no GPU visible)", 0};
    const cudaDeviceProp* p = at::cuda::getDeviceProperties(d.has_index() ? d.index() : 0);
    return {p->name, static_cast<int64_t>(p->totalGlobalMem)};
  } catch (const c10::Error& e) {
    return {absl::StrCat("unknown device (", e.what_without_backtrace(), ")"), 0};
  }
}

namespace {

// One captured batch size: static device inputs the graph reads, static outputs it writes.
struct Captured {
  std::unique_ptr<at::cuda::CUDAGraph> graph;  // null with graphs off
  at::Tensor past, prior;                      // (b, C, P, H, W), (b, F, H, W) on the device
  at::Tensor range, mask_prob, mask_logits;    // (b, F, H, W) on the device
};

struct Lane {
  explicit Lane(c10::cuda::CUDAStream s) : stream(s) {}
  c10::cuda::CUDAStream stream;
  at::cuda::MempoolId_t pool{0, 0};  // shared by the lane's graphs (never replayed at once)
  std::map<int64_t, Captured> captured;
  at::Tensor host_past, host_prior;  // pinned staging, grown as needed
  at::Tensor host_range, host_mask_prob, host_mask_logits, host_points;
  at::Tensor points;  // (max_batch, F, H, W, 3) on the device, when asked for
};

at::Tensor Pinned(const at::Tensor& have, std::vector<int64_t> shape) {
  if (have.defined() && have.size(0) >= shape[0]) return have;
  return torch::empty(shape, torch::TensorOptions().dtype(torch::kFloat).pinned_memory(true));
}

// Captures of every engine in the process exclude all their other GPU work: a capture in CUDA's
// global mode fails when another thread allocates device or pinned memory, or synchronises.
absl::Mutex& CaptureMutex() {
  static absl::Mutex* mu = new absl::Mutex();
  return *mu;
}

// The lane's stream waits for what the caller's stream has queued (inputs it may still write).
void AfterCallersWork(const c10::cuda::CUDAStream& lane, c10::DeviceIndex device) {
  at::cuda::CUDAEvent ready;
  ready.record(c10::cuda::getCurrentCUDAStream(device));
  ready.block(lane);
}

std::vector<int64_t> WithBatch(int64_t batch, const std::vector<int64_t>& rest) {
  std::vector<int64_t> shape = {batch};
  shape.insert(shape.end(), rest.begin(), rest.end());
  return shape;
}

class CudaForwardImpl final : public CudaForward {
 public:
  CudaForwardImpl(std::function<TCNetOutput(const at::Tensor&, const at::Tensor&)> pass,
                  int device_index, std::vector<int64_t> window, int64_t prior_frames,
                  at::Tensor directions, int64_t max_batch, const CudaForwardOptions& options)
      : pass_(std::move(pass)),
        device_(torch::kCUDA, static_cast<c10::DeviceIndex>(device_index)),
        window_(std::move(window)),
        prior_frames_(prior_frames),
        directions_(std::move(directions)),
        max_batch_(max_batch),
        options_(options) {
    at::globalContext().setBenchmarkCuDNN(options.cudnn_benchmark);
    // The weights were prepared on the default stream, which the lanes' streams do not wait for.
    c10::cuda::getCurrentCUDAStream(device_.index()).synchronize();
    for (int i = 0; i < options.lanes; ++i) {
      lanes_.push_back(std::make_unique<Lane>(
          c10::cuda::getStreamFromPool(/*isHighPriority=*/false, device_.index())));
      if (options.graphs) lanes_.back()->pool = at::cuda::graph_pool_handle();
      free_lanes_.push_back(i);
    }
  }

  absl::Status Warm(const std::vector<int64_t>& batch_sizes) override {
    for (int64_t b : batch_sizes) {
      const int64_t padded = PaddedBatchSize(b, max_batch_);
      for (auto& lane : lanes_) {
        absl::Status s = Capture(*lane, padded);
        if (!s.ok()) return s;
      }
    }
    return absl::OkStatus();
  }

  absl::StatusOr<CudaPassOutput> Run(const at::Tensor& past, const at::Tensor& prior,
                                     bool reproject) override {
    const int64_t batch = past.size(0);
    const int64_t padded = PaddedBatchSize(batch, max_batch_);
    LaneHold hold(this);
    Lane& lane = *hold.lane;
    if (!lane.captured.count(padded)) {
      absl::Status s = Capture(lane, padded);
      if (!s.ok()) return s;
    }
    Captured& cap = lane.captured.at(padded);
    const int64_t rows = std::max(max_batch_, padded);  // of the pinned buffers
    const std::vector<int64_t> frames = {cap.range.size(1), cap.range.size(2), cap.range.size(3)};
    absl::ReaderMutexLock no_capture(&CaptureMutex());
    try {
      c10::cuda::CUDAGuard device_guard(device_);
      if (past.is_cuda() || (prior.defined() && prior.is_cuda())) {
        AfterCallersWork(lane.stream, device_.index());
      }
      c10::cuda::CUDAStreamGuard stream_guard(lane.stream);
      torch::InferenceMode inference;
      // Host inputs pass through pinned buffers so that their copies to the device are
      // asynchronous on the lane's stream; device inputs are copied on the device.
      auto stage_in = [&](const at::Tensor& in, at::Tensor& host, const at::Tensor& dst) {
        if (in.is_cuda()) {
          dst.narrow(0, 0, batch).copy_(in, /*non_blocking=*/true);
          return;
        }
        host = Pinned(
            host, WithBatch(rows, std::vector<int64_t>(in.sizes().begin() + 1, in.sizes().end())));
        host.narrow(0, 0, batch).copy_(in);
        dst.narrow(0, 0, batch).copy_(host.narrow(0, 0, batch), /*non_blocking=*/true);
      };
      stage_in(past, lane.host_past, cap.past);
      if (prior.defined()) stage_in(prior, lane.host_prior, cap.prior);
      if (cap.graph) {
        cap.graph->replay();
      } else {
        Compute(cap);
      }
      const std::vector<int64_t> out_shape = WithBatch(rows, frames);
      lane.host_range = Pinned(lane.host_range, out_shape);
      lane.host_mask_prob = Pinned(lane.host_mask_prob, out_shape);
      lane.host_mask_logits = Pinned(lane.host_mask_logits, out_shape);
      lane.host_range.narrow(0, 0, batch).copy_(cap.range.narrow(0, 0, batch), true);
      lane.host_mask_prob.narrow(0, 0, batch).copy_(cap.mask_prob.narrow(0, 0, batch), true);
      lane.host_mask_logits.narrow(0, 0, batch).copy_(cap.mask_logits.narrow(0, 0, batch), true);
      if (reproject) {
        std::vector<int64_t> points_shape = out_shape;
        points_shape.push_back(3);
        if (!lane.points.defined() || lane.points.size(0) < batch) {
          lane.points = torch::empty(points_shape, cap.range.options());
        }
        at::Tensor points = lane.points.narrow(0, 0, batch);
        at::mul_out(points, cap.range.narrow(0, 0, batch).unsqueeze(-1), directions_);
        lane.host_points = Pinned(lane.host_points, points_shape);
        lane.host_points.narrow(0, 0, batch).copy_(points, true);
      }
      // The one host synchronisation of a batch: its outputs have reached the pinned buffers.
      lane.stream.synchronize();
      CudaPassOutput out;
      out.range = lane.host_range.narrow(0, 0, batch).clone();
      out.mask_prob = lane.host_mask_prob.narrow(0, 0, batch).clone();
      out.mask_logits = lane.host_mask_logits.narrow(0, 0, batch).clone();
      if (reproject) out.points = lane.host_points.narrow(0, 0, batch).clone();
      return out;
    } catch (const c10::Error& e) {
      return absl::InternalError(absl::StrCat("CUDA forward: ", e.what_without_backtrace()));
    }
  }

  absl::Status RunOnLane(const std::function<void()>& fn) override {
    LaneHold hold(this);
    absl::ReaderMutexLock no_capture(&CaptureMutex());
    try {
      c10::cuda::CUDAGuard device_guard(device_);
      AfterCallersWork(hold.lane->stream, device_.index());
      c10::cuda::CUDAStreamGuard stream_guard(hold.lane->stream);
      fn();
      hold.lane->stream.synchronize();
    } catch (const c10::Error& e) {
      return absl::InternalError(absl::StrCat("CUDA: ", e.what_without_backtrace()));
    }
    return absl::OkStatus();
  }

  int captured_graphs() const override {
    absl::MutexLock lock(&lanes_mu_);
    return captured_graphs_;
  }

  std::string graph_error() const override {
    absl::MutexLock lock(&lanes_mu_);
    return graph_error_;
  }

 private:
  // A lane taken from the free list for the lifetime of the hold.
  struct LaneHold {
    explicit LaneHold(CudaForwardImpl* f) : forward(f) {
      absl::MutexLock lock(&f->lanes_mu_);
      f->lanes_mu_.Await(absl::Condition(
          +[](std::vector<int>* free) { return !free->empty(); }, &f->free_lanes_));
      index = f->free_lanes_.back();
      f->free_lanes_.pop_back();
      lane = f->lanes_[index].get();
    }
    ~LaneHold() {
      absl::MutexLock lock(&forward->lanes_mu_);
      forward->free_lanes_.push_back(index);
    }
    CudaForwardImpl* forward;
    int index = 0;
    Lane* lane = nullptr;
  };

  void Compute(Captured& cap) {
    const TCNetOutput y = pass_(cap.past, cap.prior);
    if (cap.range.defined()) {
      cap.range.copy_(y.range);
      cap.mask_logits.copy_(y.mask_logits);
      cap.mask_prob.copy_(torch::sigmoid(y.mask_logits));
    } else {
      cap.range = y.range;
      cap.mask_logits = y.mask_logits;
      cap.mask_prob = torch::sigmoid(y.mask_logits);
    }
  }

  // Warm-up (cuDNN autotunes each new shape on its first call) and capture of one batch size on
  // one lane, while every other GPU call of every CudaForward waits (CaptureMutex).
  absl::Status Capture(Lane& lane, int64_t batch) {
    if (lane.captured.count(batch)) return absl::OkStatus();
    absl::MutexLock exclusive(&CaptureMutex());
    try {
      c10::cuda::CUDAGuard device_guard(device_);
      c10::cuda::CUDAStreamGuard stream_guard(lane.stream);
      torch::InferenceMode inference;
      Captured cap;
      const auto on_device = torch::TensorOptions().dtype(torch::kFloat).device(device_);
      cap.past = torch::full(WithBatch(batch, window_), 10.0f, on_device);
      if (prior_frames_ > 0) {
        cap.prior = torch::full({batch, prior_frames_, window_[2], window_[3]}, 10.0f, on_device);
      }
      for (int i = 0; i < 3; ++i) Compute(cap);
      lane.stream.synchronize();
      bool graphed = false;
      if (options_.graphs && graph_error().empty()) {
        std::string error;
        graphed = TryGraph(lane, cap, &error);
        if (!graphed) {
          absl::MutexLock lock(&lanes_mu_);
          graph_error_ = absl::StrCat("batch ", batch, ": ", error);
        }
      }
      lane.captured.emplace(batch, std::move(cap));
      absl::MutexLock lock(&lanes_mu_);
      if (graphed) ++captured_graphs_;
    } catch (const c10::Error& e) {
      return absl::InternalError(
          absl::StrCat("CUDA warm-up at batch ", batch, ": ", e.what_without_backtrace()));
    }
    return absl::OkStatus();
  }

  // Captures cap's pass into a graph whose static outputs replace cap's. Where capture fails,
  // cap stays eager (the error is reported by graph_error()) rather than the engine failing.
  bool TryGraph(Lane& lane, Captured& cap, std::string* error) {
    Captured graphed;
    graphed.past = cap.past;
    graphed.prior = cap.prior;
    graphed.graph = std::make_unique<at::cuda::CUDAGraph>();
    try {
      graphed.graph->capture_begin(lane.pool);
      try {
        Compute(graphed);
      } catch (const c10::Error&) {
        try {
          graphed.graph->capture_end();  // leaves the stream out of capture mode
        } catch (const c10::Error&) {
        }
        throw;
      }
      graphed.graph->capture_end();
      graphed.graph->replay();
      lane.stream.synchronize();
    } catch (const c10::Error& e) {
      *error = e.what_without_backtrace();
      return false;
    }
    cap = std::move(graphed);
    return true;
  }

  const std::function<TCNetOutput(const at::Tensor&, const at::Tensor&)> pass_;
  const torch::Device device_;
  const std::vector<int64_t> window_;
  const int64_t prior_frames_;
  const at::Tensor directions_;
  const int64_t max_batch_;
  const CudaForwardOptions options_;
  mutable absl::Mutex lanes_mu_;
  std::vector<std::unique_ptr<Lane>> lanes_;  // fixed after construction; a lane's own fields
                                              // belong to whoever holds it (LaneHold)
  std::vector<int> free_lanes_ ABSL_GUARDED_BY(lanes_mu_);
  int captured_graphs_ ABSL_GUARDED_BY(lanes_mu_) = 0;
  std::string graph_error_ ABSL_GUARDED_BY(lanes_mu_);  // the first failed capture
};

}  // namespace

absl::StatusOr<std::unique_ptr<CudaForward>> CudaForward::Create(
    std::function<TCNetOutput(const at::Tensor&, const at::Tensor&)> pass, int device_index,
    std::vector<int64_t> window, int64_t prior_frames, at::Tensor directions, int64_t max_batch,
    const CudaForwardOptions& options) {
  if (options.lanes < 1) return absl::InvalidArgumentError("CUDA lanes must be at least 1");
  if (window.size() != 4) return absl::InvalidArgumentError("window must be (C, P, H, W)");
  if (max_batch < 1) return absl::InvalidArgumentError("max_batch must be at least 1");
  try {
    return std::unique_ptr<CudaForward>(
        new CudaForwardImpl(std::move(pass), device_index, std::move(window), prior_frames,
                            std::move(directions), max_batch, options));
  } catch (const c10::Error& e) {
    return absl::InternalError(absl::StrCat("CUDA streams: ", e.what_without_backtrace()));
  }
}

#else  // !LIDARCAST_WITH_CUDA

DeviceDescription DescribeDevice(const std::string& device) {
  if (device.rfind("cuda", 0) == 0) return {"cuda (this build has no CUDA)", 0};
  return DescribeCpu();
}

// NOLINTBEGIN(performance-unnecessary-value-param): the CUDA build moves them.
absl::StatusOr<std::unique_ptr<CudaForward>> CudaForward::Create(
    std::function<TCNetOutput(const at::Tensor&, const at::Tensor&)>, int, std::vector<int64_t>,
    int64_t, at::Tensor, int64_t, const CudaForwardOptions&) {
  return absl::UnimplementedError("this build's LibTorch has no CUDA");
}
// NOLINTEND(performance-unnecessary-value-param)

#endif  // LIDARCAST_WITH_CUDA

}  // namespace lidarcast
