// lidarcast-train: self-supervised training of TCNet on recorded drives.
#include <torch/torch.h>

#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "absl/flags/flag.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "lidarcast/base/parallel_for.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/cli/drive_flags.h"
#include "lidarcast/cli/network_flags.h"
#include "lidarcast/cli/progress_bar.h"
#include "lidarcast/cli/sensor_flags.h"
#include "lidarcast/cli/tool_main.h"
#include "lidarcast/io/kitti_sequence.h"
#include "lidarcast/train/trainer.h"

ABSL_FLAG(std::string, dataset, "",
          "Dataset root holding sequences/NN, each a KITTI sequence (or --train_drives)");
ABSL_FLAG(std::string, train, "00-05", "Training sequences of --dataset");
ABSL_FLAG(std::string, val, "06-07", "Validation sequences of --dataset");
ABSL_FLAG(std::string, train_drives, "",
          "Instead of --dataset: training drives, comma-separated, each a KITTI sequence folder, "
          "a folder of PCD or PLY files or a ROS bag (--topic, --pose_topic)");
ABSL_FLAG(std::string, val_drives, "", "Validation drives, as --train_drives");
ABSL_FLAG(std::string, out, "train-out",
          "Folder for checkpoint, best.lcm, last.lcm, log.csv, log.json");
ABSL_FLAG(std::string, network, "default", "default, small, or a JSON file of NetworkConfig");
ABSL_FLAG(std::string, prior, "",
          "Override the network's prior: none, or ray_tracing (the network refines the "
          "ray-tracing baseline's prediction)");
ABSL_FLAG(std::string, init, "", "Start from this model file (fine-tuning)");
ABSL_FLAG(int, epochs, 50, "Epochs");
ABSL_FLAG(int, batch, 4, "Samples per batch");
ABSL_FLAG(int, accumulate, 4, "Batches per optimiser step (4 x 4 = 16 samples)");
ABSL_FLAG(double, lr, 1e-3, "Adam learning rate");
ABSL_FLAG(double, lr_decay, 0.99, "Learning-rate factor per epoch");
ABSL_FLAG(double, w_range, 1.0, "Range loss weight");
ABSL_FLAG(double, w_mask, 1.0, "Mask loss weight");
ABSL_FLAG(double, w_chamfer, 0.0, "Chamfer loss weight (0: pre-training, 1: fine-tuning)");
ABSL_FLAG(int64_t, chamfer_points, 0,
          "The Chamfer loss (training and validation) on at most this many points a side, drawn "
          "at random (0: all; 16384 keeps it affordable at 64 x 2048)");
ABSL_FLAG(double, mask_distance_weight, 0,
          "With a prior: weight each pixel's mask loss by 1 + this x the squared distance (m^2, "
          "capped at 9) of its point to the other cloud (prior to truth, truth to prior)");
ABSL_FLAG(int, max_batches, 0, "Batches per epoch at most (0: all)");
ABSL_FLAG(int, max_val_batches, 0, "Validation batches at most (0: all)");
ABSL_FLAG(bool, resume, false, "Continue from <out>/checkpoint.*");
ABSL_FLAG(uint64_t, seed, 0, "Seed of the initial weights and the shuffling");
ABSL_FLAG(int, threads, 0, "CPU threads (0: all cores)");
ABSL_FLAG(
    bool, zero_output, false,
    "With --init: the output layer starts at zero (a model with a prior begins as its prior)");
ABSL_FLAG(bool, mirror, false, "Mirror half of the training batches left-right (augmentation)");
ABSL_FLAG(std::string, device, "cpu", "Where to train: cpu, cuda or cuda:N");
ABSL_FLAG(double, max_minutes, 0,
          "Stop after this many minutes with a checkpoint and last.lcm (0: no limit)");

namespace lidarcast {
namespace {

std::atomic<bool> g_stop{false};

void OnSignal(int) { g_stop = true; }

absl::Status Run() {
  TrainConfig c;
  c.dataset = absl::GetFlag(FLAGS_dataset);
  for (absl::string_view d :
       absl::StrSplit(absl::GetFlag(FLAGS_train_drives), ',', absl::SkipEmpty()))
    c.train_drives.emplace_back(std::string(d));
  for (absl::string_view d :
       absl::StrSplit(absl::GetFlag(FLAGS_val_drives), ',', absl::SkipEmpty()))
    c.val_drives.emplace_back(std::string(d));
  const bool drives = !c.train_drives.empty() || !c.val_drives.empty();
  if (drives == !c.dataset.empty()) {
    return absl::InvalidArgumentError(
        "give --dataset (KITTI sequences) or --train_drives and --val_drives (see --help)");
  }
  if (drives && (c.train_drives.empty() || c.val_drives.empty())) {
    return absl::InvalidArgumentError("--train_drives and --val_drives go together");
  }
  c.drive_options = tools::DriveOptionsFromFlags();
  if (!drives) {
    LIDARCAST_ASSIGN_OR_RETURN(c.train_sequences, ParseSequenceList(absl::GetFlag(FLAGS_train)));
    LIDARCAST_ASSIGN_OR_RETURN(c.val_sequences, ParseSequenceList(absl::GetFlag(FLAGS_val)));
  }
  LIDARCAST_ASSIGN_OR_RETURN(c.network, tools::NetworkByName(absl::GetFlag(FLAGS_network)));
  if (!absl::GetFlag(FLAGS_prior).empty()) {
    LIDARCAST_ASSIGN_OR_RETURN(c.network.prior, ParsePriorKind(absl::GetFlag(FLAGS_prior)));
  }
  LIDARCAST_ASSIGN_OR_RETURN(c.sensor, tools::SensorFromFlags());
  if (c.sensor.height != c.network.height || c.sensor.width != c.network.width) {
    return absl::InvalidArgumentError(
        absl::StrFormat("the sensor gives %dx%d range images, the network takes %dx%d: set "
                        "--sensor_height/--sensor_width",
                        c.sensor.height, c.sensor.width, c.network.height, c.network.width));
  }
  c.network.min_range_m = static_cast<float>(c.sensor.min_range_m);
  c.network.max_range_m = static_cast<float>(c.sensor.max_range_m);
  c.out_dir = absl::GetFlag(FLAGS_out);
  c.init_model = absl::GetFlag(FLAGS_init);
  c.epochs = absl::GetFlag(FLAGS_epochs);
  c.batch_size = absl::GetFlag(FLAGS_batch);
  c.accumulation = absl::GetFlag(FLAGS_accumulate);
  c.learning_rate = absl::GetFlag(FLAGS_lr);
  c.lr_decay = absl::GetFlag(FLAGS_lr_decay);
  c.range_weight = absl::GetFlag(FLAGS_w_range);
  c.mask_weight = absl::GetFlag(FLAGS_w_mask);
  c.chamfer_weight = absl::GetFlag(FLAGS_w_chamfer);
  c.chamfer_points = absl::GetFlag(FLAGS_chamfer_points);
  c.mask_distance_weight = absl::GetFlag(FLAGS_mask_distance_weight);
  if (c.mask_distance_weight > 0 && c.network.prior == PriorKind::kNone)
    return absl::InvalidArgumentError("--mask_distance_weight needs a model with a prior");
  c.max_batches_per_epoch = absl::GetFlag(FLAGS_max_batches);
  c.max_val_batches = absl::GetFlag(FLAGS_max_val_batches);
  c.resume = absl::GetFlag(FLAGS_resume);
  c.seed = absl::GetFlag(FLAGS_seed);
  c.zero_output = absl::GetFlag(FLAGS_zero_output);
  c.mirror_augment = absl::GetFlag(FLAGS_mirror);
  c.device = absl::GetFlag(FLAGS_device);
  c.max_minutes = absl::GetFlag(FLAGS_max_minutes);
  if (c.zero_output && c.network.prior == PriorKind::kNone)
    return absl::InvalidArgumentError("--zero_output needs a model with a prior (--prior)");
  c.data_note = drives ? absl::StrCat("train ", absl::GetFlag(FLAGS_train_drives), " val ",
                                      absl::GetFlag(FLAGS_val_drives))
                       : absl::StrCat(c.dataset.string(), " train ", absl::GetFlag(FLAGS_train),
                                      " val ", absl::GetFlag(FLAGS_val));
  // LibTorch 1.13 may count one core on CPUs its cpuinfo does not know (see engine.cc).
  if (absl::GetFlag(FLAGS_threads) > 0 || std::getenv("OMP_NUM_THREADS") == nullptr) {
    torch::set_num_threads(internal::ResolveThreads(absl::GetFlag(FLAGS_threads)));
  }
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);

  std::unique_ptr<tools::ProgressBar> bar;
  std::string phase;
  int epoch = -1;
  int64_t bar_total = -1;
  LIDARCAST_ASSIGN_OR_RETURN(
      TrainResult result,
      Train(
          c,
          [&](const TrainProgress& p) {
            if (p.phase != phase || p.epoch != epoch || !bar || p.batches != bar_total) {
              if (bar) bar->Finish();
              phase = p.phase;
              epoch = p.epoch;
              bar_total = p.batches;
              bar = std::make_unique<tools::ProgressBar>(
                  p.epoch > 0 ? absl::StrCat(phase, " epoch ", p.epoch) : std::string("load"),
                  p.batches);
            }
            bar->Update(p.batch, p.phase == std::string("load")
                                     ? ""
                                     : absl::StrFormat("loss %.4f", p.running_loss));
          },
          &g_stop));
  if (bar) bar->Finish();
  std::printf("%6s %10s %11s %11s %11s %11s %9s\n", "epoch", "lr", "train_loss", "val_loss",
              "val_range", "val_mask", "seconds");
  for (const EpochLog& e : result.epochs) {
    std::printf("%6d %10.2e %11.4f %11.4f %11.4f %11.4f %9.1f\n", e.epoch, e.learning_rate,
                e.train_loss, e.val_loss, e.val_range, e.val_mask, e.seconds);
  }
  std::printf("%s: best validation loss %.4f; logs in %s/log.csv and log.json\n",
              result.time_limit_reached
                  ? "time limit reached, checkpoint and last.lcm written (--resume continues)"
              : result.interrupted ? "interrupted, checkpoint written (--resume continues)"
                                   : "done",
              result.best_val_loss, c.out_dir.c_str());
  return absl::OkStatus();
}

}  // namespace
}  // namespace lidarcast

int main(int argc, char** argv) {
  lidarcast::tools::InitTool(
      argc, argv,
      "Self-supervised training of TCNet (range L1 + mask BCE, optionally Chamfer).\n"
      "  lidarcast-train --dataset DIR [--train 00-05 --val 06-07] [--network "
      "default|small|net.json]\n"
      "  lidarcast-train --train_drives A,B --val_drives C [--sensor ...] (any recorded drive)\n"
      "                  [--out DIR] [--epochs 50] [--w_chamfer 0] [--resume]\n"
      "Checkpoints after every epoch and on Ctrl-C; --resume continues. Writes best.lcm, last.lcm, "
      "log.csv, log.json.");
  return lidarcast::tools::ExitWith(lidarcast::Run());
}
