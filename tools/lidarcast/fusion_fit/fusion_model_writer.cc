#include "lidarcast/fusion_fit/fusion_model_writer.h"

#include <torch/torch.h>

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/fusion_fit/fusion_window.h"
#include "lidarcast/network/model_file.h"
#include "lidarcast/network/tcnet.h"

namespace lidarcast {

NetworkConfig FusionRefinerConfig(const SensorConfig& sensor) {
  NetworkConfig c;
  c.past_frames = kFusionPastFrames;
  c.height = sensor.height;
  c.width = sensor.width;
  c.channels = {4, 8};
  c.skip_channels = {};
  c.temporal_kernels = {1};
  c.column_fold = sensor.width % 32 == 0 ? 8 : 1;
  c.min_range_m = 0.5f;
  c.max_range_m = static_cast<float>(std::max(200.0, sensor.max_range_m));
  c.prior = PriorKind::kFusion;
  return c;
}

ModelMetadata FusionModelMetadata(const TrainFusionOptions& options,
                                  const std::vector<DriveSpec>& specs, const SensorConfig& sensor,
                                  const TrainingSettings& settings, const FusionSelector& selector,
                                  int64_t rows) {
  const FusionExampleOptions& eo = settings.examples;
  const SelectorTrainingOptions& so = settings.selector;
  ModelMetadata m;
  m.network = FusionRefinerConfig(sensor);
  m.sensor = sensor;
  m.fusion = selector;
  std::string names;
  for (const DriveSpec& s : specs) absl::StrAppend(&names, names.empty() ? "" : ", ", s.name);
  m.provenance.data =
      absl::StrCat(options.data_note.empty() ? std::string("real drives") : options.data_note, ": ",
                   names, " (", rows, " sampled pixels)");
  m.provenance.losses =
      absl::StrFormat("expected squared distance, empty pixel %.2f m^2 + %.2f x the frame's mean",
                      eo.empty_cost_m2, eo.empty_cost_relative);
  m.provenance.code_version = "lidarcast-train-fusion";
  m.provenance.notes = absl::StrFormat(
      "selector %s, %d Adam steps of %d pixels, lr %g, seed %d; constant-velocity points kept "
      "in the first %d frames, and alone where the newest motion is under %.2f m; the TCNet "
      "stage's output layer is zero (the answer is the "
      "selector's choice)",
      options.hidden, so.iterations, so.batch, so.learning_rate, options.seed, settings.cv_steps,
      settings.cv_below);
  if (settings.newest_within > 0) {
    absl::StrAppendFormat(&m.provenance.notes,
                          "; the newest scan's points only where they move at most %.2f m",
                          settings.newest_within);
  }
  return m;
}

absl::Status WriteFusionModel(const ModelMetadata& metadata, int seed, const std::string& path) {
  try {
    torch::manual_seed(static_cast<uint64_t>(seed));
    TCNet net(metadata.network);
    torch::NoGradGuard no_grad;
    net->output_layer->conv->weight.zero_();
    if (net->output_layer->conv->bias.defined()) net->output_layer->conv->bias.zero_();
    LIDARCAST_RETURN_IF_ERROR(SaveModel(path, metadata, net));
  } catch (const c10::Error& e) {
    return absl::InternalError(absl::StrCat("writing the model: ", e.what_without_backtrace()));
  }
  return absl::OkStatus();
}

}  // namespace lidarcast
