#include "lidarcast/network/onednn_tcnet.h"

#include <algorithm>
#include <map>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "torch/version.h"

#if LIDARCAST_WITH_ONEDNN
#include <oneapi/dnnl/dnnl.hpp>

#include "lidarcast/network/batch_norm_folding.h"
#endif

namespace lidarcast {

#if !LIDARCAST_WITH_ONEDNN

struct OneDnnTCNet::Impl {};
bool OneDnnGraphAvailable() { return false; }
absl::StatusOr<std::unique_ptr<OneDnnTCNet>> OneDnnTCNet::Build(TCNet&, torch::Dtype, int64_t) {
  return absl::UnimplementedError("this build has no oneDNN graph (libdnnl-dev was not found)");
}
torch::Tensor OneDnnTCNet::Logits(const torch::Tensor&) const {
  TORCH_CHECK(false, "this build has no oneDNN graph");
}
int OneDnnTCNet::plans_built() const { return 0; }

#else

namespace {

using dnnl::memory;
using Dims = memory::dims;

constexpr float kLeakySlope = 0.01f;
constexpr int64_t kAlignment = 64;

// One activation of the graph without its batch dimension: (C, D, H, W), channels-last.
struct Value {
  int64_t channels = 0, depth = 0, height = 0, width = 0;
};

enum class LayerKind { kConv, kDepthToSpace, kConcat, kWrap };

// kConv: weight float32 in oneDNN's logical order (O, I, KD, KH, KW), bias (O).
// kDepthToSpace: channel (i * up_w + j) * C + c of pixel (h, w) to channel c of pixel
// (h * up_h + i, w * up_w + j); with kConv before it, a transposed convolution (oneDNN's own
// deconvolution is 20-50 times slower at TCNet's strides 2 x 4: measured).
// kWrap: the input with `wrap` columns of the other side added on both sides of the width (the
// circular padding of the convolution that reads it). kConcat: inputs joined along the channels.
struct Layer {
  LayerKind kind = LayerKind::kConv;
  std::vector<int> inputs;
  int output = -1;
  torch::Tensor weight, bias;
  Dims strides{1, 1, 1}, pad_l{0, 0, 0}, pad_r{0, 0, 0};
  int64_t wrap = 0;
  int64_t up_h = 1, up_w = 1;
  bool activation = true;
};

int64_t AlignUp(int64_t n) { return (n + kAlignment - 1) / kAlignment * kAlignment; }

}  // namespace

struct OneDnnTCNet::Impl {
  // The primitives of one batch size with the memory objects they use. Activations live in one
  // arena per call at offsets planned from their lifetimes; weights are owned by the plan.
  struct Plan {
    struct Step {
      dnnl::primitive primitive;
      std::unordered_map<int, dnnl::memory> args;
    };
    std::vector<Step> steps;
    dnnl::stream stream;
    // Memory objects pointing into the arena, with the offset of their buffer.
    std::vector<std::pair<dnnl::memory, int64_t>> arena_memories;
    dnnl::memory input, output;  // the caller's tensors
    int64_t arena_bytes = 0;
  };

  dnnl::engine engine{dnnl::engine::kind::cpu, 0};
  memory::data_type dtype = memory::data_type::f32;
  std::vector<Value> values;  // values[0]: the input
  std::vector<Layer> layers;
  int64_t max_chunk = 1;  // windows per call at most (the arena budget)

  mutable absl::Mutex mu;
  mutable std::map<int64_t, std::vector<std::unique_ptr<Plan>>> idle ABSL_GUARDED_BY(mu);
  mutable int built ABSL_GUARDED_BY(mu) = 0;

  int AddValue(const Value& v) {
    values.push_back(v);
    return static_cast<int>(values.size()) - 1;
  }

  memory::desc Desc(int value, int64_t batch) const {
    const Value& v = values[value];
    return memory::desc({batch, v.channels, v.depth, v.height, v.width}, dtype,
                        memory::format_tag::ndhwc);
  }

  // A convolution reading `input`; circular width padding becomes a wrap layer before it.
  // Returns the output value.
  int AddConv(int input, torch::Tensor weight, torch::Tensor bias, Dims strides, Dims padding,
              bool circular, bool activation) {
    if (circular && padding[2] > 0) {
      Value wrapped = values[input];
      wrapped.width += 2 * padding[2];
      Layer wrap;
      wrap.kind = LayerKind::kWrap;
      wrap.inputs = {input};
      wrap.wrap = padding[2];
      wrap.output = AddValue(wrapped);
      layers.push_back(wrap);
      input = wrap.output;
      padding[2] = 0;
    }
    const Value& in = values[input];
    Value out;
    out.channels = weight.size(0);
    const int64_t sizes[3] = {in.depth, in.height, in.width};
    int64_t result[3];
    for (int i = 0; i < 3; ++i) {
      const int64_t k = weight.size(2 + i);
      result[i] = (sizes[i] + 2 * padding[i] - k) / strides[i] + 1;
    }
    out.depth = result[0];
    out.height = result[1];
    out.width = result[2];
    Layer layer;
    layer.kind = LayerKind::kConv;
    layer.inputs = {input};
    layer.weight = std::move(weight);
    layer.bias = std::move(bias);
    layer.strides = strides;
    layer.pad_l = padding;
    layer.pad_r = padding;
    layer.activation = activation;
    layer.output = AddValue(out);
    layers.push_back(std::move(layer));
    return layers.back().output;
  }

  int AddDepthToSpace(int input, int64_t up_h, int64_t up_w) {
    Value out = values[input];
    out.channels /= up_h * up_w;
    out.height *= up_h;
    out.width *= up_w;
    Layer layer;
    layer.kind = LayerKind::kDepthToSpace;
    layer.inputs = {input};
    layer.up_h = up_h;
    layer.up_w = up_w;
    const int id = AddValue(out);
    layer.output = id;
    layers.push_back(std::move(layer));
    return id;
  }

  int AddConcat(int a, int b) {
    Value out = values[a];
    out.channels += values[b].channels;
    Layer layer;
    layer.kind = LayerKind::kConcat;
    layer.inputs = {a, b};
    const int id = AddValue(out);
    layer.output = id;
    layers.push_back(std::move(layer));
    return id;
  }

  dnnl::primitive_attr Attributes(bool activation) const {
    dnnl::primitive_attr attr;
    attr.set_scratchpad_mode(dnnl::scratchpad_mode::user);
    if (activation) {
      dnnl::post_ops ops;
      ops.append_eltwise(1.0f, dnnl::algorithm::eltwise_relu, kLeakySlope, 0.0f);
      attr.set_post_ops(ops);
    }
    return attr;
  }

  dnnl::memory Weights(const torch::Tensor& weight, const memory::desc& want,
                       dnnl::stream& stream) const {
    const torch::Tensor w = weight.contiguous();
    Dims dims(w.sizes().begin(), w.sizes().end());
    memory::desc plain(dims, memory::data_type::f32,
                       dims.size() == 1 ? memory::format_tag::a : memory::format_tag::oidhw);
    memory user(plain, engine, w.data_ptr());
    memory out(want, engine);
    dnnl::reorder(user, out).execute(stream, user, out);
    stream.wait();
    return out;
  }

  std::unique_ptr<Plan> BuildPlan(int64_t batch) const {
    auto plan = std::make_unique<Plan>();
    plan->stream = dnnl::stream(engine);
    // Lifetimes: step of definition and of last use per value (the input is step 0).
    const int n_values = static_cast<int>(values.size());
    std::vector<int> first(n_values, 0), last(n_values, 0);
    for (int i = 0; i < static_cast<int>(layers.size()); ++i) {
      first[layers[i].output] = i + 1;
      last[layers[i].output] = i + 1;
      for (int v : layers[i].inputs) last[v] = i + 1;
    }
    const int output_value = layers.back().output;
    last[output_value] = static_cast<int>(layers.size()) + 1;
    std::vector<int64_t> bytes(n_values), offset(n_values, -1);
    for (int v = 0; v < n_values; ++v) bytes[v] = AlignUp(Desc(v, batch).get_size());
    // Greedy placement, largest first, at the lowest offset free for the value's lifetime.
    std::vector<int> order(n_values);
    for (int v = 0; v < n_values; ++v) order[v] = v;
    std::sort(order.begin(), order.end(), [&](int a, int b) { return bytes[a] > bytes[b]; });
    std::vector<int> placed;
    int64_t end = 0;
    for (int v : order) {
      std::vector<std::pair<int64_t, int64_t>> taken;
      for (int u : placed) {
        if (first[u] <= last[v] && first[v] <= last[u]) {
          taken.push_back({offset[u], offset[u] + bytes[u]});
        }
      }
      std::sort(taken.begin(), taken.end());
      int64_t at = 0;
      for (const auto& [lo, hi] : taken) {
        if (at + bytes[v] <= lo) break;
        at = std::max(at, hi);
      }
      offset[v] = at;
      end = std::max(end, at + bytes[v]);
      placed.push_back(v);
    }
    const int64_t scratch_offset = end;
    int64_t scratch_bytes = 0;

    auto arena_memory = [&](const memory::desc& desc, int64_t at) {
      memory m(desc, engine, DNNL_MEMORY_NONE);
      plan->arena_memories.push_back({m, at});
      return m;
    };
    auto value_memory = [&](int v) { return arena_memory(Desc(v, batch), offset[v]); };
    auto scratchpad = [&](const memory::desc& desc) {
      scratch_bytes = std::max(scratch_bytes, AlignUp(desc.get_size()));
      return arena_memory(desc, scratch_offset);
    };

    // The input: the caller's (B, C, P, H, W) float32 tensor, reordered into value 0.
    const Value& in = values[0];
    plan->input = memory({{batch, in.channels, in.depth, in.height, in.width},
                          memory::data_type::f32,
                          memory::format_tag::ncdhw},
                         engine, DNNL_MEMORY_NONE);
    {
      memory dst = value_memory(0);
      plan->steps.push_back(
          {dnnl::reorder(plan->input, dst), {{DNNL_ARG_SRC, plan->input}, {DNNL_ARG_DST, dst}}});
    }
    for (const Layer& layer : layers) {
      switch (layer.kind) {
        case LayerKind::kWrap: {
          const memory::desc whole = Desc(layer.output, batch);
          const Value& v = values[layer.inputs[0]];
          const int64_t p = layer.wrap;
          const Dims inner{batch, v.channels, v.depth, v.height, v.width};
          const Dims edge{batch, v.channels, v.depth, v.height, p};
          memory src = value_memory(layer.inputs[0]);
          memory interior =
              arena_memory(whole.submemory_desc(inner, {0, 0, 0, 0, p}), offset[layer.output]);
          plan->steps.push_back(
              {dnnl::reorder(src, interior), {{DNNL_ARG_SRC, src}, {DNNL_ARG_DST, interior}}});
          // Columns W - p .. W - 1 before column 0, columns 0 .. p - 1 after column W - 1.
          const std::pair<int64_t, int64_t> copies[2] = {{v.width, 0}, {p, v.width + p}};
          for (const auto& [from, to] : copies) {
            memory a =
                arena_memory(whole.submemory_desc(edge, {0, 0, 0, 0, from}), offset[layer.output]);
            memory b =
                arena_memory(whole.submemory_desc(edge, {0, 0, 0, 0, to}), offset[layer.output]);
            plan->steps.push_back({dnnl::reorder(a, b), {{DNNL_ARG_SRC, a}, {DNNL_ARG_DST, b}}});
          }
          break;
        }
        case LayerKind::kDepthToSpace: {
          // Both as (N * D * H, up_h, W, up_w * C) with strides: one strided copy.
          const Value& v = values[layer.inputs[0]];
          const int64_t c = values[layer.output].channels, row = layer.up_w * c;
          const Dims dims{batch * v.depth * v.height, layer.up_h, v.width, row};
          const memory::desc from(dims, dtype,
                                  Dims{layer.up_h * v.width * row, row, layer.up_h * row, 1});
          const memory::desc to(dims, dtype,
                                Dims{layer.up_h * v.width * row, v.width * row, row, 1});
          memory src = arena_memory(from, offset[layer.inputs[0]]);
          memory dst = arena_memory(to, offset[layer.output]);
          plan->steps.push_back(
              {dnnl::reorder(src, dst), {{DNNL_ARG_SRC, src}, {DNNL_ARG_DST, dst}}});
          break;
        }
        case LayerKind::kConcat: {
          std::vector<memory::desc> srcs;
          for (int v : layer.inputs) srcs.push_back(Desc(v, batch));
          dnnl::primitive_attr attr;
          attr.set_scratchpad_mode(dnnl::scratchpad_mode::user);
          dnnl::concat::primitive_desc pd(Desc(layer.output, batch), 1, srcs, engine, attr);
          Plan::Step step{dnnl::concat(pd), {}};
          for (size_t i = 0; i < layer.inputs.size(); ++i) {
            step.args[DNNL_ARG_MULTIPLE_SRC + static_cast<int>(i)] = value_memory(layer.inputs[i]);
          }
          step.args[DNNL_ARG_DST] = value_memory(layer.output);
          step.args[DNNL_ARG_SCRATCHPAD] = scratchpad(pd.scratchpad_desc());
          plan->steps.push_back(std::move(step));
          break;
        }
        case LayerKind::kConv: {
          Dims wdims(layer.weight.sizes().begin(), layer.weight.sizes().end());
          const memory::desc src = Desc(layer.inputs[0], batch);
          const memory::desc dst = Desc(layer.output, batch);
          const memory::desc wei(wdims, dtype, memory::format_tag::any);
          const memory::desc bias({wdims[0]}, memory::data_type::f32, memory::format_tag::a);
          const dnnl::primitive_attr attr = Attributes(layer.activation);
          Plan::Step step;
          dnnl::convolution_forward::desc d(dnnl::prop_kind::forward_inference,
                                            dnnl::algorithm::convolution_direct, src, wei, bias,
                                            dst, layer.strides, layer.pad_l, layer.pad_r);
          dnnl::convolution_forward::primitive_desc pd(d, attr, engine);
          step.primitive = dnnl::convolution_forward(pd);
          step.args[DNNL_ARG_SRC] = value_memory(layer.inputs[0]);
          step.args[DNNL_ARG_WEIGHTS] = Weights(layer.weight, pd.weights_desc(), plan->stream);
          step.args[DNNL_ARG_BIAS] = Weights(layer.bias, bias, plan->stream);
          step.args[DNNL_ARG_DST] = value_memory(layer.output);
          step.args[DNNL_ARG_SCRATCHPAD] = scratchpad(pd.scratchpad_desc());
          plan->steps.push_back(std::move(step));
          break;
        }
      }
    }
    const Value& out = values[output_value];
    plan->output = memory({{batch, out.channels, out.depth, out.height, out.width},
                           memory::data_type::f32,
                           memory::format_tag::ncdhw},
                          engine, DNNL_MEMORY_NONE);
    {
      memory src = value_memory(output_value);
      plan->steps.push_back(
          {dnnl::reorder(src, plan->output), {{DNNL_ARG_SRC, src}, {DNNL_ARG_DST, plan->output}}});
    }
    plan->arena_bytes = scratch_offset + scratch_bytes;
    return plan;
  }

  std::unique_ptr<Plan> TakePlan(int64_t batch) const {
    {
      absl::MutexLock lock(&mu);
      auto& free = idle[batch];
      if (!free.empty()) {
        std::unique_ptr<Plan> plan = std::move(free.back());
        free.pop_back();
        return plan;
      }
      ++built;
    }
    return BuildPlan(batch);
  }

  void ReturnPlan(int64_t batch, std::unique_ptr<Plan> plan) const {
    absl::MutexLock lock(&mu);
    idle[batch].push_back(std::move(plan));
  }
};

bool OneDnnGraphAvailable() { return true; }

namespace {

// A ConvTranspose3d with kernel (t, sh, sw), stride (1, sh, sw) and no padding, weight
// (I, O, t, sh, sw), as a convolution over time (kernel flipped in time, t - 1 frames of zero
// padding) to sh * sw * O channels, ordered (i, j, o) for kDepthToSpace.
FoldedConv FoldTransposed(torch::nn::ConvTranspose3dImpl& conv, const Normalization& norm) {
  const torch::Tensor w = conv.weight.detach().to(torch::kCPU, torch::kFloat);
  const int64_t ci = w.size(0), co = w.size(1), t = w.size(2), sh = w.size(3), sw = w.size(4);
  const torch::Tensor k = w.flip({2}).permute({3, 4, 1, 0, 2}).reshape({sh * sw * co, ci, t, 1, 1});
  const torch::Tensor b =
      conv.bias.defined() ? conv.bias.detach().to(torch::kCPU, torch::kFloat) : torch::zeros({co});
  auto [scale, shift] = BatchNormAffine(norm, co);
  const torch::Tensor row_scale = scale.repeat(sh * sw);
  return {(k * row_scale.view({-1, 1, 1, 1, 1})).contiguous(), (b * scale + shift).repeat(sh * sw)};
}

// Whether a convolution's options hold no padding, unit dilation and one group: TCNet's pad
// beforehand (CustomConv3d::padding), and its transposed convolutions have none.
template <typename Options>
bool Plain(const Options& o) {
#if TORCH_VERSION_MAJOR >= 2
  const auto* padding = std::get_if<torch::ExpandingArray<3>>(&o.padding());
#else
  const auto* padding = c10::get_if<torch::ExpandingArray<3>>(&o.padding());
#endif
  bool plain = o.groups() == 1 && padding != nullptr;
  for (int i = 0; plain && i < 3; ++i) plain = (**padding)[i] == 0 && (*o.dilation())[i] == 1;
  return plain;
}

}  // namespace

absl::StatusOr<std::unique_ptr<OneDnnTCNet>> OneDnnTCNet::Build(TCNet& net, torch::Dtype dtype,
                                                                int64_t arena_budget_bytes) {
  if (net->is_training()) {
    return absl::FailedPreconditionError("the oneDNN graph needs the net in eval mode");
  }
  if (dtype != torch::kFloat32 && dtype != torch::kBFloat16) {
    return absl::InvalidArgumentError("the oneDNN graph runs fp32 or bf16");
  }
  const auto isa = static_cast<unsigned>(dnnl::get_effective_cpu_isa());
  const auto avx512 = static_cast<unsigned>(dnnl::cpu_isa::avx512_core);
  if (dtype == torch::kBFloat16 && (isa & avx512) != avx512) {
    // oneDNN 2.x has bf16 convolutions from AVX-512 on; the engine then takes the ATen path.
    return absl::UnimplementedError("oneDNN has no bf16 convolutions on this CPU (no AVX-512)");
  }
  torch::NoGradGuard no_grad;
  auto impl = std::make_unique<Impl>();
  impl->dtype = dtype == torch::kBFloat16 ? memory::data_type::bf16 : memory::data_type::f32;
  const NetworkConfig& c = net->config();
  Value input;
  input.channels = c.network_inputs();
  input.depth = c.past_frames;
  input.height = c.height;
  input.width = c.network_width();
  int x = impl->AddValue(input);

  auto conv = [&](CustomConv3dImpl& layer, const Normalization& norm, bool activation,
                  int from) -> absl::StatusOr<int> {
    if (!Foldable(norm)) {
      return absl::UnimplementedError(
          "the oneDNN graph folds batch norm only (not group or "
          "instance norm)");
    }
    if (!Plain(layer.conv->options)) {
      return absl::UnimplementedError("the oneDNN graph takes TCNet's convolutions only");
    }
    FoldedConv f = FoldConv(layer, norm);
    const auto stride = *layer.conv->options.stride();
    return impl->AddConv(
        from, std::move(f.weight), std::move(f.bias), {stride[0], stride[1], stride[2]},
        {layer.padding[0], layer.padding[1], layer.padding[2]}, layer.circular, activation);
  };
  try {
    absl::StatusOr<int> y = conv(*net->input_layer, Normalization(nullptr), false, x);
    if (!y.ok()) return y.status();
    x = *y;
    std::vector<int> skips;
    for (const auto& module : *net->DownLayers) {
      auto block = module->as<DownBlockImpl>();
      y = conv(*block->conv0, block->norm0, true, x);
      if (y.ok()) y = conv(*block->conv1, block->norm1, true, *y);
      if (!y.ok()) return y.status();
      x = *y;
      if (block->skip) skips.push_back(x);
    }
    for (const auto& module : *net->UpLayers) {
      auto block = module->as<UpBlockImpl>();
      if (block->skip) {
        if (skips.empty()) return absl::InternalError("decoder skip without an encoder output");
        y = conv(*block->conv_skip, block->norm_skip, true, impl->AddConcat(x, skips.back()));
        if (!y.ok()) return y.status();
        x = *y;
        skips.pop_back();
      }
      torch::nn::ConvTranspose3dImpl& up = *block->conv0;
      const auto& o = up.options;
      bool plain = Plain(o);
      for (int i = 0; i < 3; ++i) plain = plain && (*o.output_padding())[i] == 0;
      if (!plain) {
        return absl::UnimplementedError(
            "the oneDNN graph takes TCNet's transposed convolutions "
            "only (no padding, dilation or groups)");
      }
      if (!Foldable(block->norm0)) {
        return absl::UnimplementedError("the oneDNN graph folds batch norm only");
      }
      const auto stride = *o.stride();
      const auto kernel = *o.kernel_size();
      if (stride[0] != 1 || kernel[1] != stride[1] || kernel[2] != stride[2]) {
        return absl::UnimplementedError(
            "the oneDNN graph takes transposed convolutions whose "
            "spatial kernel equals their stride, over time 1");
      }
      FoldedConv f = FoldTransposed(up, block->norm0);
      x = impl->AddConv(x, std::move(f.weight), std::move(f.bias), {1, 1, 1}, {kernel[0] - 1, 0, 0},
                        false, true);
      x = impl->AddDepthToSpace(x, stride[1], stride[2]);
      y = conv(*block->conv1, block->norm1, true, x);
      if (!y.ok()) return y.status();
      x = *y;
    }
    y = conv(*net->output_layer, Normalization(nullptr), false, x);
    if (!y.ok()) return y.status();
    // Build batch 1 now: an architecture oneDNN cannot run fails here, not on the first request.
    std::unique_ptr<Impl::Plan> one = impl->TakePlan(1);
    impl->max_chunk =
        std::max<int64_t>(1, arena_budget_bytes / std::max<int64_t>(1, one->arena_bytes));
    impl->ReturnPlan(1, std::move(one));
  } catch (const dnnl::error& e) {
    return absl::InternalError(absl::StrCat("building the oneDNN graph: ", e.what()));
  } catch (const c10::Error& e) {
    return absl::InternalError(
        absl::StrCat("building the oneDNN graph: ", e.what_without_backtrace()));
  }
  return std::unique_ptr<OneDnnTCNet>(new OneDnnTCNet(std::move(impl)));
}

torch::Tensor OneDnnTCNet::Logits(const torch::Tensor& standardized) const {
  const Value& in = impl_->values[0];
  TORCH_CHECK(standardized.dim() == 5 && standardized.size(1) == in.channels &&
                  standardized.size(2) == in.depth && standardized.size(3) == in.height &&
                  standardized.size(4) == in.width && standardized.device().is_cpu(),
              "the oneDNN graph takes (B, ", in.channels, ", ", in.depth, ", ", in.height, ", ",
              in.width, ") on the CPU, got ", standardized.sizes());
  const int64_t batch = standardized.size(0);
  const torch::Tensor input = standardized.to(torch::kFloat).contiguous();
  const Value& out = impl_->values[impl_->layers.back().output];
  torch::Tensor output = torch::empty({batch, out.channels, out.depth, out.height, out.width},
                                      torch::dtype(torch::kFloat));
  // oneDNN runs as many OpenMP threads as the calling thread's setting, which LibTorch sets to its
  // own count the first time a thread asks for it.
  (void)at::get_num_threads();
  for (int64_t first = 0; first < batch; first += impl_->max_chunk) {
    const int64_t n = std::min(impl_->max_chunk, batch - first);
    std::unique_ptr<Impl::Plan> plan;
    try {
      plan = impl_->TakePlan(n);
      const torch::Tensor arena = torch::empty({plan->arena_bytes}, torch::dtype(torch::kUInt8));
      auto* base = static_cast<uint8_t*>(arena.data_ptr());
      for (auto& [m, at] : plan->arena_memories) m.set_data_handle(base + at);
      plan->input.set_data_handle(input.narrow(0, first, n).data_ptr());
      plan->output.set_data_handle(output.narrow(0, first, n).data_ptr());
      for (auto& step : plan->steps) step.primitive.execute(plan->stream, step.args);
      plan->stream.wait();
    } catch (const dnnl::error& e) {
      TORCH_CHECK(false, "oneDNN: ", e.what());
    }
    impl_->ReturnPlan(n, std::move(plan));
  }
  return output;
}

int OneDnnTCNet::plans_built() const {
  absl::MutexLock lock(&impl_->mu);
  return impl_->built;
}

#endif  // LIDARCAST_WITH_ONEDNN

OneDnnTCNet::OneDnnTCNet(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
OneDnnTCNet::~OneDnnTCNet() = default;

}  // namespace lidarcast
