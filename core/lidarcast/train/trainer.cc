#include "lidarcast/train/trainer.h"

#include <torch/torch.h>

#include <chrono>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numeric>
#include <random>

#include "absl/strings/str_cat.h"
#include "lidarcast/base/file_util.h"
#include "lidarcast/base/random.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/geometry/range_projector.h"
#include "lidarcast/network/caching_cpu_allocator.h"
#include "lidarcast/network/model_file.h"
#include "lidarcast/network/range_tensor.h"
#include "lidarcast/network/torch_device.h"
#include "lidarcast/train/losses.h"
#include "lidarcast/train/window_dataset.h"

namespace lidarcast {
namespace {

namespace fs = std::filesystem;

struct Losses {
  torch::Tensor total, range, mask, chamfer;
};

WindowBatch OnDevice(const WindowBatch& batch, const torch::Device& device) {
  if (device.is_cpu()) return batch;
  auto move = [&](const torch::Tensor& t) { return t.defined() ? t.to(device) : t; };
  return {move(batch.past), move(batch.future), move(batch.prior), move(batch.prior_distance)};
}

Losses ComputeLosses(TCNet& net, const WindowBatch& host_batch, const torch::Tensor& directions,
                     const TrainConfig& c, bool with_chamfer) {
  const WindowBatch batch = OnDevice(host_batch, directions.device());
  const torch::Tensor& future = batch.future;
  const TCNetOutput y = net->forward(batch.past.unsqueeze(1), batch.prior);
  Losses l;
  l.range = RangeLoss(y.range, future);
  l.mask = c.mask_distance_weight > 0 && batch.prior_distance.defined()
               ? WeightedMaskLoss(y.mask_logits, future,
                                  1.0 + c.mask_distance_weight * batch.prior_distance)
               : MaskLoss(y.mask_logits, future);
  l.chamfer = with_chamfer ? ChamferLoss(y.range, y.mask_logits, future, directions,
                                         c.network.mask_threshold, c.chamfer_points)
                           : torch::zeros({});
  l.total = c.range_weight * l.range + c.mask_weight * l.mask + c.chamfer_weight * l.chamfer;
  return l;
}

// A model with a prior starts as the prior itself: its output layer at zero.
void ZeroOutputLayer(TCNet& net) {
  torch::NoGradGuard no_grad;
  net->output_layer->conv->weight.zero_();
  if (net->output_layer->conv->bias.defined()) net->output_layer->conv->bias.zero_();
}

std::vector<int64_t> Shuffled(int64_t n, uint64_t seed) {
  std::vector<int64_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  sim::Rng rng(seed);
  for (int64_t i = n - 1; i > 0; --i) std::swap(order[i], order[rng.Int(static_cast<int>(i + 1))]);
  return order;
}

struct Checkpoint {
  int epoch = 0;      // next epoch to run
  int64_t batch = 0;  // next batch within it
  double best_val = 1e30;
  std::vector<EpochLog> log;
};

nlohmann::json LogJson(const EpochLog& e) {
  return {{"epoch", e.epoch},           {"lr", e.learning_rate},
          {"train_loss", e.train_loss}, {"train_range", e.train_range},
          {"train_mask", e.train_mask}, {"train_chamfer", e.train_chamfer},
          {"val_loss", e.val_loss},     {"val_range", e.val_range},
          {"val_mask", e.val_mask},     {"val_chamfer", e.val_chamfer},
          {"seconds", e.seconds}};
}

EpochLog LogFromJson(const nlohmann::json& j) {
  EpochLog e;
  e.epoch = j["epoch"];
  e.learning_rate = j["lr"];
  e.train_loss = j["train_loss"];
  e.train_range = j["train_range"];
  e.train_mask = j["train_mask"];
  e.train_chamfer = j["train_chamfer"];
  e.val_loss = j["val_loss"];
  e.val_range = j["val_range"];
  e.val_mask = j["val_mask"];
  e.val_chamfer = j["val_chamfer"];
  e.seconds = j["seconds"];
  return e;
}

absl::Status WriteLogs(const fs::path& dir, const Checkpoint& ck) {
  std::ofstream csv(dir / "log.csv");
  csv << "epoch,lr,train_loss,train_range,train_mask,train_chamfer,val_loss,val_range,val_mask,"
         "val_chamfer,seconds\n";
  nlohmann::json all = nlohmann::json::array();
  for (const EpochLog& e : ck.log) {
    csv << e.epoch << ',' << e.learning_rate << ',' << e.train_loss << ',' << e.train_range << ','
        << e.train_mask << ',' << e.train_chamfer << ',' << e.val_loss << ',' << e.val_range << ','
        << e.val_mask << ',' << e.val_chamfer << ',' << e.seconds << '\n';
    all.push_back(LogJson(e));
  }
  std::ofstream(dir / "log.json") << all.dump(2) << "\n";
  return csv ? absl::OkStatus() : absl::PermissionDeniedError((dir / "log.csv").string());
}

ModelMetadata Metadata(const TrainConfig& c, int epochs, const std::string& losses) {
  ModelMetadata m;
  m.network = c.network;
  m.sensor = c.sensor;
  m.provenance.data = c.data_note;
  m.provenance.epochs = epochs;
  m.provenance.losses = losses;
  m.provenance.code_version = "lidarcast-train";
  return m;
}

absl::Status SaveCheckpoint(const fs::path& dir, const Checkpoint& ck, TCNet& net,
                            torch::optim::Adam& optimizer, const TrainConfig& c) {
  LIDARCAST_RETURN_IF_ERROR(SaveModel(dir / "checkpoint.lcm", Metadata(c, ck.epoch, ""), net));
  try {
    torch::save(optimizer, (dir / "optimizer.pt").string());
  } catch (const c10::Error& e) {
    return absl::InternalError(absl::StrCat("saving the optimiser: ", e.what_without_backtrace()));
  }
  nlohmann::json j = {{"epoch", ck.epoch},
                      {"batch", ck.batch},
                      {"best_val", ck.best_val},
                      {"log", nlohmann::json::array()}};
  for (const EpochLog& e : ck.log) j["log"].push_back(LogJson(e));
  std::ofstream(dir / "checkpoint.json") << j.dump(2) << "\n";
  return WriteLogs(dir, ck);
}

absl::StatusOr<Checkpoint> LoadCheckpoint(const fs::path& dir, TCNet& net,
                                          torch::optim::Adam& optimizer) {
  absl::StatusOr<std::string> text = ReadFileBytes(dir / "checkpoint.json");
  if (!text.ok()) {
    return absl::NotFoundError(
        absl::StrCat((dir / "checkpoint.json").string(), ": nothing to resume"));
  }
  const nlohmann::json j = nlohmann::json::parse(*text, nullptr, false);
  if (j.is_discarded()) return absl::DataLossError((dir / "checkpoint.json").string());
  LIDARCAST_ASSIGN_OR_RETURN(LoadedModel model, LoadModel(dir / "checkpoint.lcm"));
  LIDARCAST_RETURN_IF_ERROR(SetStateDict(net, GetStateDict(model.net)));
  try {
    torch::load(optimizer, (dir / "optimizer.pt").string());
  } catch (const c10::Error& e) {
    return absl::DataLossError(absl::StrCat("loading the optimiser: ", e.what_without_backtrace()));
  }
  Checkpoint ck;
  ck.epoch = j["epoch"];
  ck.batch = j["batch"];
  ck.best_val = j["best_val"];
  for (const auto& e : j["log"]) ck.log.push_back(LogFromJson(e));
  return ck;
}

}  // namespace

absl::Status InitFromModel(TCNet& net, LoadedModel& init) {
  StateDict dict = GetStateDict(init.net);
  const NetworkConfig& from = init.metadata.network;
  const NetworkConfig& to = net->config();
  const bool adding_prior = from.prior == PriorKind::kNone && to.prior != PriorKind::kNone;
  const int fold = to.column_fold;
  if (from.column_fold != 1 && from.column_fold != fold) {
    return absl::InvalidArgumentError(absl::StrCat(
        "cannot start a column fold of ", fold, " from a model with a fold of ", from.column_fold));
  }
  const bool folding = from.column_fold == 1 && fold > 1;
  if (adding_prior || folding) {
    torch::NoGradGuard no_grad;
    torch::Tensor in = dict["input_layer.conv.weight"];  // (C0, inputs, 1, 1, 1)
    if (adding_prior) {
      in = torch::cat({in, torch::zeros_like(in.narrow(1, 0, 1))}, 1);
    }
    if (folding) {
      in = (in / fold).repeat_interleave(fold, 1);
      dict["output_layer.conv.weight"] =
          dict["output_layer.conv.weight"].repeat_interleave(fold, 0).contiguous();
      dict["output_layer.conv.bias"] =
          dict["output_layer.conv.bias"].repeat_interleave(fold, 0).contiguous();
    }
    dict["input_layer.conv.weight"] = in.contiguous();
  }
  LIDARCAST_RETURN_IF_ERROR(SetStateDict(net, dict));
  if (adding_prior) ZeroOutputLayer(net);
  return absl::OkStatus();
}

absl::StatusOr<TrainResult> Train(const TrainConfig& c,
                                  const std::function<void(const TrainProgress&)>& progress,
                                  const std::atomic<bool>* stop) {
  LIDARCAST_RETURN_IF_ERROR(c.network.Validate());
  if (c.sensor.height != c.network.height || c.sensor.width != c.network.width) {
    return absl::InvalidArgumentError("the sensor's range image must have the network's size");
  }
  if (c.batch_size < 1 || c.accumulation < 1 || c.epochs < 1) {
    return absl::InvalidArgumentError("batch_size, accumulation and epochs must be >= 1");
  }
  std::error_code ec;
  fs::create_directories(c.out_dir, ec);
  if (ec) return absl::PermissionDeniedError(absl::StrCat(c.out_dir.string(), ": ", ec.message()));
  const int past = c.network.past_frames;
  const int future = c.network.future_frames();
  const bool drives = !c.train_drives.empty() || !c.val_drives.empty();
  if (drives && (c.train_drives.empty() || c.val_drives.empty())) {
    return absl::InvalidArgumentError("training and validation drives must both be given");
  }
  const auto on_load = [&](int done, int total) {
    if (progress) progress({0, done, total, 0.0, "load"});
  };
  auto load = [&](const std::vector<std::string>& ids,
                  const std::vector<fs::path>& paths) -> absl::StatusOr<WindowDataset> {
    if (!drives) {
      return WindowDataset::Load(c.dataset, ids, c.sensor, past, future, on_load, c.network.prior,
                                 c.mask_distance_weight > 0);
    }
    std::vector<RecordedDrive> opened;
    for (const fs::path& path : paths) {
      LIDARCAST_ASSIGN_OR_RETURN(RecordedDrive d, OpenRecordedDrive(path, c.drive_options));
      opened.push_back(std::move(d));
    }
    return WindowDataset::Load(opened, c.sensor, past, future, on_load, c.network.prior,
                               c.mask_distance_weight > 0);
  };
  LIDARCAST_ASSIGN_OR_RETURN(WindowDataset train, load(c.train_sequences, c.train_drives));
  LIDARCAST_ASSIGN_OR_RETURN(WindowDataset val, load(c.val_sequences, c.val_drives));
  LIDARCAST_ASSIGN_OR_RETURN(RangeProjector projector, RangeProjector::Create(c.sensor));
  LIDARCAST_ASSIGN_OR_RETURN(const torch::Device device, ParseTorchDevice(c.device));
  const torch::Tensor directions = PixelDirectionTensor(projector, PixelAnchor::kCenter).to(device);

  // Training allocates the same large activation and gradient tensors every step; caching them
  // avoids faulting fresh pages in each time (as in the engine).
  if (device.is_cpu()) InstallCachingCpuAllocator();
  torch::manual_seed(c.seed);
  TCNet net(c.network);
  if (c.network.prior != PriorKind::kNone) ZeroOutputLayer(net);
  if (!c.init_model.empty()) {
    LIDARCAST_ASSIGN_OR_RETURN(LoadedModel init, LoadModel(c.init_model));
    LIDARCAST_RETURN_IF_ERROR(InitFromModel(net, init));
    if (c.zero_output) ZeroOutputLayer(net);
  }
  net->to(device);
  torch::optim::Adam optimizer(net->parameters(), torch::optim::AdamOptions(c.learning_rate));
  const auto started = std::chrono::steady_clock::now();
  auto out_of_time = [&] {
    return c.max_minutes > 0 &&
           std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count() >=
               c.max_minutes * 60.0;
  };
  Checkpoint ck;
  if (c.resume) {
    LIDARCAST_ASSIGN_OR_RETURN(ck, LoadCheckpoint(c.out_dir, net, optimizer));
  }
  const std::string losses = absl::StrCat("range ", c.range_weight, ", mask ", c.mask_weight,
                                          ", chamfer ", c.chamfer_weight);
  TrainResult result;
  const int64_t batches_total = (train.size() + c.batch_size - 1) / c.batch_size;
  const int64_t batches = c.max_batches_per_epoch > 0
                              ? std::min<int64_t>(batches_total, c.max_batches_per_epoch)
                              : batches_total;
  for (int epoch = ck.epoch; epoch < c.epochs; ++epoch) {
    const auto start = std::chrono::steady_clock::now();
    const double lr = c.learning_rate * std::pow(c.lr_decay, epoch);
    for (auto& group : optimizer.param_groups()) {
      static_cast<torch::optim::AdamOptions&>(group.options()).lr(lr);
    }
    const std::vector<int64_t> order = Shuffled(train.size(), sim::HashSeed(c.seed, epoch));
    net->train();
    double sum = 0, sum_range = 0, sum_mask = 0, sum_chamfer = 0;
    int64_t counted = 0;
    optimizer.zero_grad();
    for (int64_t b = ck.batch; b < batches; ++b) {
      std::vector<int64_t> idx(
          order.begin() + b * c.batch_size,
          order.begin() + std::min<int64_t>(train.size(), (b + 1) * c.batch_size));
      WindowBatch batch = train.Batch(idx);
      if (c.mirror_augment &&
          sim::Rng(sim::HashSeed(c.seed, static_cast<uint64_t>(epoch) * 1000003 + b))
              .Bernoulli(0.5)) {
        batch = MirroredBatch(batch);
      }
      const Losses l = ComputeLosses(net, batch, directions, c, c.chamfer_weight > 0);
      (l.total / c.accumulation).backward();
      if ((b + 1) % c.accumulation == 0 || b + 1 == batches) {
        optimizer.step();
        optimizer.zero_grad();
      }
      sum += l.total.item<double>();
      sum_range += l.range.item<double>();
      sum_mask += l.mask.item<double>();
      sum_chamfer += l.chamfer.item<double>();
      ++counted;
      if (progress) progress({epoch + 1, b + 1, batches, sum / counted, "train"});
      const bool timed_out = out_of_time();
      if ((stop != nullptr && stop->load()) || timed_out) {
        ck.epoch = epoch;
        ck.batch = b + 1;
        LIDARCAST_RETURN_IF_ERROR(SaveCheckpoint(c.out_dir, ck, net, optimizer, c));
        if (timed_out) {
          LIDARCAST_RETURN_IF_ERROR(SaveModel(
              c.out_dir / "last.lcm", Metadata(c, epoch, losses + ", stopped mid-epoch"), net));
        }
        result.epochs = ck.log;
        result.best_val_loss = ck.best_val;
        result.interrupted = true;
        result.time_limit_reached = timed_out;
        return result;
      }
    }
    ck.batch = 0;
    // Validation.
    net->eval();
    EpochLog log;
    log.epoch = epoch + 1;
    log.learning_rate = lr;
    log.train_loss = counted ? sum / counted : 0;
    log.train_range = counted ? sum_range / counted : 0;
    log.train_mask = counted ? sum_mask / counted : 0;
    log.train_chamfer = counted ? sum_chamfer / counted : 0;
    {
      torch::NoGradGuard no_grad;
      int64_t vb = (val.size() + c.batch_size - 1) / c.batch_size;
      if (c.max_val_batches > 0) vb = std::min<int64_t>(vb, c.max_val_batches);
      double vs = 0, vr = 0, vm = 0, vc = 0;
      for (int64_t b = 0; b < vb; ++b) {
        std::vector<int64_t> idx;
        for (int64_t i = b * c.batch_size;
             i < std::min<int64_t>(val.size(), (b + 1) * c.batch_size); ++i)
          idx.push_back(i);
        const Losses l = ComputeLosses(net, val.Batch(idx), directions, c, true);
        vs += l.total.item<double>(), vr += l.range.item<double>(), vm += l.mask.item<double>(),
            vc += l.chamfer.item<double>();
        if (progress) progress({epoch + 1, b + 1, vb, vs / (b + 1), "val"});
      }
      log.val_loss = vs / std::max<int64_t>(1, vb);
      log.val_range = vr / std::max<int64_t>(1, vb);
      log.val_mask = vm / std::max<int64_t>(1, vb);
      log.val_chamfer = vc / std::max<int64_t>(1, vb);
    }
    log.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    ck.log.push_back(log);
    ck.epoch = epoch + 1;
    LIDARCAST_RETURN_IF_ERROR(
        SaveModel(c.out_dir / "last.lcm", Metadata(c, epoch + 1, losses), net));
    if (log.val_loss < ck.best_val) {
      ck.best_val = log.val_loss;
      LIDARCAST_RETURN_IF_ERROR(
          SaveModel(c.out_dir / "best.lcm", Metadata(c, epoch + 1, losses), net));
    }
    LIDARCAST_RETURN_IF_ERROR(SaveCheckpoint(c.out_dir, ck, net, optimizer, c));
  }
  result.epochs = ck.log;
  result.best_val_loss = ck.best_val;
  return result;
}

}  // namespace lidarcast
