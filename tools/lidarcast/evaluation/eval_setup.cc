#include "lidarcast/evaluation/eval_setup.h"

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "lidarcast/base/status_macros.h"

namespace lidarcast {

absl::Status ValidateEvalOptions(const EvalOptions& options) {
  if (options.odometry != "session" && options.odometry != "window" && options.odometry != "pair") {
    return absl::InvalidArgumentError(
        absl::StrCat("--odometry must be session, window or pair, got '", options.odometry, "'"));
  }
  return absl::OkStatus();
}

absl::StatusOr<SensorConfig> TruthSensor(const SensorConfig& model_sensor,
                                         const std::string& mode) {
  if (mode == "model") return model_sensor;
  if (mode != "full") {
    return absl::InvalidArgumentError(
        absl::StrCat("--truth_resolution must be model or full, got '", mode, "'"));
  }
  // A sensor whose size was overridden is named after its preset: "hdl64e-custom",
  // "hdl64e-16x128". The longest preset name it starts with is its preset.
  std::string name;
  for (const std::string& p : SensorPresetNames()) {
    const bool match = model_sensor.name == p || absl::StartsWith(model_sensor.name, p + "-");
    if (match && p.size() > name.size()) name = p;
  }
  absl::StatusOr<SensorConfig> preset = SensorPreset(name);
  if (!preset.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("--truth_resolution full: the sensor '",
                                                   model_sensor.name, "' is not a preset"));
  }
  SensorConfig full = model_sensor;
  full.height = preset->height;
  full.width = preset->width;
  return full;
}

absl::StatusOr<EvalSetup> LoadModelAndSensors(const EvalOptions& options) {
  EvalSetup s;
  s.future = options.future;
  s.sensor = options.sensor;
  if (!options.model.empty()) {
    LIDARCAST_ASSIGN_OR_RETURN(s.engine, Engine::Load(options.model));
    s.sensor = s.engine->metadata().sensor;
    s.past = s.engine->past_frames();
    s.future = s.engine->future_frames();
  }
  LIDARCAST_ASSIGN_OR_RETURN(s.truth_sensor, TruthSensor(s.sensor, options.truth_resolution));
  s.same_size = s.truth_sensor == s.sensor;
  LIDARCAST_ASSIGN_OR_RETURN(s.projector, RangeProjector::Create(s.sensor));
  LIDARCAST_ASSIGN_OR_RETURN(s.truth_projector, RangeProjector::Create(s.truth_sensor));
  return s;
}

}  // namespace lidarcast
