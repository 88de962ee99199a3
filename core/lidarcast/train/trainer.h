// Self-supervised training of TCNet on recorded drives, resumable across sessions:
// a checkpoint after every epoch and on interrupt, `resume` continues where it stopped.
#pragma once

#include <atomic>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "lidarcast/drive/recorded_drive.h"
#include "lidarcast/geometry/sensor_config.h"
#include "lidarcast/model/network_config.h"
#include "lidarcast/network/model_file.h"

namespace lidarcast {

struct TrainConfig {
  // The drives: KITTI sequences of a dataset (`dataset` holds sequences/), or recorded drives of
  // any kind (train_drives and val_drives, read with drive_options; RecordedDrive).
  std::filesystem::path dataset;
  std::vector<std::string> train_sequences;
  std::vector<std::string> val_sequences;
  std::vector<std::filesystem::path> train_drives;
  std::vector<std::filesystem::path> val_drives;
  DriveOptions drive_options;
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
  double chamfer_weight = 0.0;  // 0 for pre-training, 1 for fine-tuning
  int64_t chamfer_points = 0;   // the Chamfer loss on at most this many points a side (0: all)
  // With a prior: the mask loss of each pixel weighted by 1 + this x its prior distance
  // (WindowBatch::prior_distance, m^2), so that the mask learns first where the Chamfer
  // distance is made: points far from the truth, true points far from the prior. 0: plain BCE.
  double mask_distance_weight = 0.0;
  int max_batches_per_epoch = 0;  // 0: the whole split
  int max_val_batches = 0;        // 0: the whole split
  bool resume = false;
  uint64_t seed = 0;
  // With init_model: start the output layer at zero, so that a model with a prior begins as
  // exactly its prior (its other layers keep init_model's weights).
  bool zero_output = false;
  // Each training batch mirrored left-right (y to -y) with probability 1/2: the range images'
  // columns reversed, which is exact for the projection (pixel centres are symmetric in yaw).
  bool mirror_augment = false;
  std::string data_note;       // provenance: what the data is
  std::string device = "cpu";  // "cpu", "cuda" or "cuda:N": where the network and batches live
  // Wall-clock limit (0: none): when it passes, training stops after the current batch with a
  // checkpoint (resumable) and last.lcm, as on interrupt.
  double max_minutes = 0.0;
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
  bool interrupted = false;         // stopped by `stop` or by max_minutes
  bool time_limit_reached = false;  // by max_minutes
};

// stop, when set (e.g. by SIGINT), ends training after the current batch with a checkpoint.
// Copies `init`'s weights into net (fine-tuning). A model without a prior can start one with a
// prior (the prior's input channel and the output layer at zero, so that it begins as the prior);
// a model with a column fold can start from one without (each input channel's weight shared by
// its fold phases, divided by the fold, and each output repeated, so that it begins as the
// narrower model applied to the phases' mean).
absl::Status InitFromModel(TCNet& net, LoadedModel& init);

absl::StatusOr<TrainResult> Train(const TrainConfig& config,
                                  const std::function<void(const TrainProgress&)>& progress,
                                  const std::atomic<bool>* stop = nullptr);

}  // namespace lidarcast
