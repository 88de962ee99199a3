// Self-supervised training of TCNet on KITTI-layout sequences, resumable across sessions:
// a checkpoint after every epoch and on interrupt, `resume` continues where it stopped.
#pragma once

#include <atomic>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "lidarcast/network_config.h"
#include "lidarcast/sensor_config.h"

namespace lidarcast {

struct TrainConfig {
  std::filesystem::path dataset;  // holds sequences/
  std::vector<std::string> train_sequences;
  std::vector<std::string> val_sequences;
  NetworkConfig network;
  SensorConfig sensor;
  std::filesystem::path out_dir;     // checkpoint, best.lcm, last.lcm, log.csv, log.json
  std::filesystem::path init_model;  // fine-tune from this model file (optional)
  int epochs = 50;
  int batch_size = 4;
  int accumulation = 4;  // batches per optimiser step (16 samples by default)
  double learning_rate = 1e-3;
  double lr_decay = 0.99;  // per epoch
  double range_weight = 1.0;
  double mask_weight = 1.0;
  double chamfer_weight = 0.0;    // 0 for pre-training, 1 for fine-tuning
  int max_batches_per_epoch = 0;  // 0: the whole split
  int max_val_batches = 0;        // 0: the whole split
  bool resume = false;
  uint64_t seed = 0;
  std::string data_note;  // provenance: what the data is
};

struct EpochLog {
  int epoch = 0;
  double learning_rate = 0.0;
  double train_loss = 0.0, train_range = 0.0, train_mask = 0.0, train_chamfer = 0.0;
  double val_loss = 0.0, val_range = 0.0, val_mask = 0.0, val_chamfer = 0.0;
  double seconds = 0.0;
};

struct TrainProgress {
  int epoch = 0;
  int64_t batch = 0;
  int64_t batches = 0;
  double running_loss = 0.0;
  const char* phase = "train";  // "load", "train" or "val"
};

struct TrainResult {
  std::vector<EpochLog> epochs;
  double best_val_loss = 0.0;
  bool interrupted = false;
};

// stop, when set (e.g. by SIGINT), ends training after the current batch with a checkpoint.
absl::StatusOr<TrainResult> Train(const TrainConfig& config,
                                  const std::function<void(const TrainProgress&)>& progress,
                                  const std::atomic<bool>* stop = nullptr);

}  // namespace lidarcast
