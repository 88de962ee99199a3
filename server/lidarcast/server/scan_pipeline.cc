#include "lidarcast/server/scan_pipeline.h"

#include <algorithm>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/io/wire_format.h"
#include "lidarcast/server/scan_gap.h"
#include "lidarcast/server/structured_log.h"

namespace lidarcast::server {
namespace {

ScanMeta MetaOf(const v1::Scan& scan) {
  ScanMeta meta;
  meta.sensor_id = scan.sensor_id();
  meta.sequence = scan.sequence();
  meta.timestamp_us = scan.timestamp_us();
  return meta;
}

// A window the queue refused, or that waited past its deadline, leaves a PredictNext session as
// it was before its scan, so that the client's retry of the same scan is accepted.
bool Retryable(const absl::Status& status) {
  return absl::IsResourceExhausted(status) || absl::IsDeadlineExceeded(status) ||
         absl::IsUnavailable(status);
}

}  // namespace

Clock::time_point SteadyDeadline(std::chrono::system_clock::time_point deadline) {
  const auto now = std::chrono::system_clock::now();
  if (deadline >= now + std::chrono::hours(24 * 365)) return Clock::time_point::max();
  return Clock::now() + std::chrono::duration_cast<Clock::duration>(deadline - now);
}

absl::StatusOr<SessionSettings> ScanPipeline::ResolveSettings(
    const v1::SessionOptions& options) const {
  SessionSettings s;
  // The session's model: named, or the one for the named sensor, or the default.
  LIDARCAST_ASSIGN_OR_RETURN(s.model_index, models_->Find(options.model(), options.sensor()));
  s.predictor = PredictorName(options.predictor());
  if (!models_->Serves(s.model_index, s.predictor)) {
    return absl::InvalidArgumentError(
        absl::StrCat("unknown predictor '", BoundedEcho(options.predictor()), "'; this server has ",
                     absl::StrJoin(models_->predictors(), ", ")));
  }
  if (options.model_version() < 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "model_version must be 0 (the default) or a version, not ", options.model_version()));
  }
  if (s.predictor == kNetworkPredictor) {
    s.model = options.model();
    s.model_version = options.model_version();
    LIDARCAST_RETURN_IF_ERROR(models_->Resolve(s.model_index, s.model, s.model_version).status());
  } else if (options.model_version() != 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "model_version names a network's version; the predictor '", s.predictor, "' has none"));
  }
  LIDARCAST_ASSIGN_OR_RETURN(v1::PredictionEncoding encoding,
                             ResolveEncoding(options.prediction_encoding()));
  s.prediction_encoding = encoding;
  s.latest_wins = options.latest_wins();
  s.max_sequence_jump = options_.max_sequence_jump;
  s.gap_tolerance = options_.gap_tolerance;
  switch (options.gap_policy()) {
    case v1::GAP_POLICY_REWARM:
      s.gap_policy = GapPolicy::kRewarm;
      break;
    case v1::GAP_POLICY_FILL:
      s.gap_policy = GapPolicy::kFill;
      break;
    default:
      return absl::InvalidArgumentError(
          absl::StrCat("unknown gap policy ", static_cast<int>(options.gap_policy())));
  }
  if (options.period_us() == 0) {
    s.period_us = models_->model(s.model_index).period_us();
  } else if (options.period_us() < 1000 || options.period_us() > 10000000) {
    return absl::InvalidArgumentError(absl::StrCat(
        "period_us must be 0 (the model's) or 1,000 to 10,000,000, not ", options.period_us()));
  } else {
    s.period_us = options.period_us();
  }
  return s;
}

absl::StatusOr<AcceptedScan> ScanPipeline::Take(ScanJob job) {
  const v1::Scan& scan = *job.scan;
  const bool stream = job.stream_session != nullptr;
  // A stream's settings are its own, fixed by its first message: not copied for every scan.
  SessionSettings resolved;
  if (job.settings == nullptr) {
    LIDARCAST_ASSIGN_OR_RETURN(resolved, ResolveSettings(*job.options));
  }
  const SessionSettings& settings = job.settings != nullptr ? *job.settings : resolved;
  LIDARCAST_ASSIGN_OR_RETURN(DecodedScan decoded, Decode(scan, settings));
  LIDARCAST_ASSIGN_OR_RETURN(
      std::shared_ptr<SensorSession> session,
      stream ? StreamSessionFor(job, settings) : UnarySessionFor(job, std::move(resolved)));
  LogSensorMismatch(*session, decoded);
  PredictorInput window;
  LIDARCAST_ASSIGN_OR_RETURN(
      AcceptedScan accepted,
      session->Accept(scan.sequence(), scan.timestamp_us(), decoded.ranges, decoded.pose, &window));
  RecordAccepted(accepted);
  if (accepted.scans_needed > 0) return accepted;

  const uint64_t sequence = scan.sequence();
  Clock::time_point deadline = SteadyDeadline(job.context->deadline());
  const bool latest_wins = stream && session->settings().latest_wins;
  if (stream) {
    if (options_.stream_scan_timeout_ms > 0) {
      deadline = std::min(
          deadline, job.accepted + std::chrono::milliseconds(options_.stream_scan_timeout_ms));
    }
    if (unwritten_bytes() > options_.max_unwritten_bytes) {
      metrics_->RecordDropped("unwritten_budget");
      return absl::ResourceExhaustedError(
          absl::StrCat("the server holds ", unwritten_bytes() >> 20,
                       " MB of answers its clients have not read yet (budget ",
                       options_.max_unwritten_bytes >> 20, " MB); scan not computed"));
    }
    // The older queued window is withdrawn before the newer one is submitted, so that under a
    // full queue the newer one takes its place.
    if (latest_wins) WithdrawSuperseded(*session, sequence);
  }
  PredictionCallback done = std::move(job.done);
  if (!stream) {
    done = [session, sequence, done = std::move(done)](absl::StatusOr<v1::Prediction> p) {
      if (!p.ok() && Retryable(p.status())) session->Revert(sequence);
      done(std::move(p));
    };
  }
  ScanMeta meta = MetaOf(scan);
  meta.filled_inputs = accepted.filled_inputs;
  meta.sensor_mismatch = std::move(decoded.mismatches);
  absl::StatusOr<std::shared_ptr<WorkItem>> item =
      Submit(std::move(window), session->settings(), std::move(meta), job.accepted, deadline,
             std::move(job.cancelled), std::move(done), session);
  if (!item.ok()) {
    if (!stream && Retryable(item.status())) session->Revert(sequence);
    return item.status();
  }
  if (latest_wins) session->ExchangeLatestWindow(*item);
  return accepted;
}

absl::Status ScanPipeline::TakeWindow(const v1::PredictRequest& request,
                                      const grpc::ServerContextBase& context,
                                      Clock::time_point accepted, std::function<bool()> cancelled,
                                      PredictionCallback done) {
  LIDARCAST_ASSIGN_OR_RETURN(SessionSettings settings, ResolveSettings(request.options()));
  ScanMeta meta;
  LIDARCAST_ASSIGN_OR_RETURN(PredictorInput window, DecodeWindow(request, settings, &meta));
  LIDARCAST_RETURN_IF_ERROR(authoriser_->Identify(context, meta.sensor_id).status());
  return Submit(std::move(window), settings, std::move(meta), accepted,
                SteadyDeadline(context.deadline()), std::move(cancelled), std::move(done), nullptr)
      .status();
}

absl::StatusOr<DecodedScan> ScanPipeline::Decode(const v1::Scan& scan,
                                                 const SessionSettings& settings) {
  const ServedModel& model = models_->model(settings.model_index);
  const auto start = Clock::now();
  absl::StatusOr<DecodedScan> decoded =
      DecodeScan(scan, model.projector, options_.max_points_per_scan,
                 options_.sensor_mismatch.mode != SensorMismatchMode::kOff);
  metrics_->RecordStage("decode", std::chrono::duration<double>(Clock::now() - start).count());
  if (!decoded.ok()) return decoded;
  if (decoded->points > 0) metrics_->RecordPointsPerScan(decoded->points);
  decoded->mismatches =
      FindSensorMismatches(decoded->fit, model.projector.config(), options_.sensor_mismatch);
  for (const SensorMismatch& m : decoded->mismatches) {
    metrics_->RecordSensorMismatch(model.name, m.reason);
  }
  if (!decoded->mismatches.empty() &&
      options_.sensor_mismatch.mode == SensorMismatchMode::kRefuse) {
    return absl::FailedPreconditionError(
        DescribeSensorMismatches(decoded->mismatches, model.name, model.projector.config()));
  }
  return decoded;
}

std::shared_ptr<SensorSession> ScanPipeline::NewSession(const std::string& sensor_id,
                                                        const SessionSettings& settings) const {
  const ServedModel& model = models_->model(settings.model_index);
  return std::make_shared<SensorSession>(
      sensor_id, model.past_frames(), model.projector.height() * model.projector.width(), settings,
      options_.session_odometry ? &model.projector : nullptr);
}

absl::StatusOr<std::shared_ptr<SensorSession>> ScanPipeline::StreamSessionFor(
    const ScanJob& job, const SessionSettings& stream_settings) {
  const std::string& sensor_id = job.scan->sensor_id();
  std::shared_ptr<SensorSession>& current = *job.stream_session;
  if (current != nullptr) {
    if (sensor_id != current->sensor_id()) {
      return absl::InvalidArgumentError(absl::StrCat("this stream is the session of sensor '",
                                                     current->sensor_id(), "', not '", sensor_id,
                                                     "'"));
    }
    return current;
  }
  SessionSettings settings = stream_settings;
  LIDARCAST_ASSIGN_OR_RETURN(settings.owner, authoriser_->Identify(*job.context, sensor_id));
  std::shared_ptr<SensorSession> session = NewSession(sensor_id, settings);
  LIDARCAST_RETURN_IF_ERROR(sessions_->Replace(session));
  current = session;
  session_log_->Opened(*session, "StreamPredict");
  return session;
}

absl::StatusOr<std::shared_ptr<SensorSession>> ScanPipeline::UnarySessionFor(
    const ScanJob& job, SessionSettings settings) {
  const std::string& id = job.scan->sensor_id();
  LIDARCAST_ASSIGN_OR_RETURN(settings.owner, authoriser_->Identify(*job.context, id));
  bool created = false;
  LIDARCAST_ASSIGN_OR_RETURN(std::shared_ptr<SensorSession> session,
                             sessions_->GetOrCreate(id, [&] {
                               created = true;
                               return NewSession(id, settings);
                             }));
  LIDARCAST_RETURN_IF_ERROR(Authoriser::CheckUnaryAccess(*session, settings.owner));
  if (session->settings().model_index != settings.model_index) {
    return absl::FailedPreconditionError(
        absl::StrCat("sensor '", BoundedEcho(id), "' has a session for the model '",
                     models_->model(session->settings().model_index).name,
                     "'; close it (CloseSession) before sending scans for another model"));
  }
  if (created) session_log_->Opened(*session, "PredictNext");
  return session;
}

absl::StatusOr<PredictorInput> ScanPipeline::DecodeWindow(const v1::PredictRequest& request,
                                                          const SessionSettings& settings,
                                                          ScanMeta* last) {
  const int past = models_->model(settings.model_index).past_frames();
  if (request.scans_size() != past) {
    return absl::InvalidArgumentError(absl::StrCat("Predict takes a window of exactly ", past,
                                                   " scans, not ", request.scans_size()));
  }
  PredictorInput window;
  std::vector<SensorMismatch> mismatches;  // the newest scan's, answered with the window
  for (int i = 0; i < past; ++i) {
    const v1::Scan& scan = request.scans(i);
    if (i > 0 && scan.sensor_id() != request.scans(0).sensor_id()) {
      return absl::InvalidArgumentError("all scans of a window must come from one sensor");
    }
    if (i > 0 && scan.sequence() <= request.scans(i - 1).sequence()) {
      return absl::InvalidArgumentError(
          absl::StrCat("scan ", i,
                       " of the window does not have a higher sequence number than "
                       "the scan before it"));
    }
    if (i > 0) {
      const v1::Scan& before = request.scans(i - 1);
      const ScanGap gap = FindGap(before.sequence(), before.timestamp_us(), scan.sequence(),
                                  scan.timestamp_us(), settings.period_us, settings.gap_tolerance);
      if (gap.found) {
        return absl::InvalidArgumentError(
            absl::StrCat("the window's scans must be consecutive, one period (", settings.period_us,
                         " us) apart: ", gap.why));
      }
    }
    absl::StatusOr<DecodedScan> decoded = Decode(scan, settings);
    if (!decoded.ok()) {
      return absl::Status(decoded.status().code(),
                          absl::StrCat("scan ", i, ": ", decoded.status().message()));
    }
    window.past_ranges.push_back(std::move(decoded->ranges));
    if (decoded->pose) window.past_poses.push_back(*decoded->pose);
    if (i == past - 1) mismatches = std::move(decoded->mismatches);
  }
  if (static_cast<int>(window.past_poses.size()) != past) window.past_poses.clear();
  *last = MetaOf(request.scans(past - 1));
  last->sensor_mismatch = std::move(mismatches);
  return window;
}

void ScanPipeline::LogSensorMismatch(SensorSession& session, const DecodedScan& scan) const {
  if (scan.mismatches.empty() || !session.FirstSensorMismatch()) return;
  const ServedModel& model = models_->model(session.settings().model_index);
  LogEvent(
      LogLevel::kWarning, "sensor_mismatch",
      {{"sensor_id", session.sensor_id()},
       {"model", model.name},
       {"what", DescribeSensorMismatches(scan.mismatches, model.name, model.projector.config())}});
}

void ScanPipeline::RecordAccepted(const AcceptedScan& accepted) {
  if (!accepted.gap.empty()) metrics_->RecordGap(accepted.window_restarted, accepted.missing_scans);
  if (accepted.registration_seconds > 0) {
    metrics_->RecordStage("registration", accepted.registration_seconds);
  }
  if (accepted.scans_needed == 0) metrics_->RecordStage("window", accepted.window_seconds);
}

void ScanPipeline::WithdrawSuperseded(SensorSession& session, uint64_t sequence) {
  std::shared_ptr<WorkItem> older = session.ExchangeLatestWindow(nullptr);
  if (older == nullptr || !batcher_->Withdraw(older)) return;
  metrics_->RecordDropped("superseded");
  // A withdrawn window is never answered by the batcher: its answer is this.
  older->done(absl::AbortedError(absl::StrCat("superseded by the newer scan ", sequence,
                                              " before it was computed (latest wins)")));
}

absl::StatusOr<std::shared_ptr<WorkItem>> ScanPipeline::Submit(
    PredictorInput window, const SessionSettings& settings, ScanMeta meta,
    Clock::time_point accepted, Clock::time_point deadline, std::function<bool()> cancelled,
    PredictionCallback done, const std::shared_ptr<SensorSession>& session) {
  if (session != nullptr && !session->TryReserveWindow(options_.max_queued_per_sensor)) {
    metrics_->RecordDropped("sensor_share");
    return absl::ResourceExhaustedError(
        absl::StrCat("sensor '", meta.sensor_id, "' already has ", options_.max_queued_per_sensor,
                     " windows waiting or computing, its share of the queue; retry later"));
  }
  // A network window goes to the version it resolves to now and holds it until answered.
  std::shared_ptr<const ModelVersion> version;
  if (settings.predictor == kNetworkPredictor) {
    absl::StatusOr<std::shared_ptr<const ModelVersion>> resolved =
        models_->Resolve(settings.model_index, settings.model, settings.model_version);
    if (!resolved.ok()) {
      if (session != nullptr) session->ReleaseWindow();
      return resolved.status();
    }
    version = *std::move(resolved);
  }
  auto item = std::make_shared<WorkItem>();
  const ServedModel& model = models_->model(settings.model_index);
  item->predictor = version ? version->queue : settings.predictor + model.queue_suffix;
  item->sensor_id = meta.sensor_id;
  item->input = std::move(window);
  item->submitted = Clock::now();
  item->deadline = deadline;
  item->cancelled = std::move(cancelled);
  const auto encoding = static_cast<v1::PredictionEncoding>(settings.prediction_encoding);
  meta.period_us = settings.period_us;
  const bool remember = session != nullptr && settings.gap_policy == GapPolicy::kFill;
  const double mask_threshold =
      version ? version->metadata.network.mask_threshold : model.metadata.network.mask_threshold;
  const RangeProjector* projector = &model.projector;
  item->done = [this, meta = std::move(meta), predictor = settings.predictor, encoding, accepted,
                done = std::move(done), session, remember, version, mask_threshold,
                projector](absl::StatusOr<WorkResult> result) {
    if (session != nullptr) session->ReleaseWindow();
    if (!result.ok()) {
      done(result.status());
      return;
    }
    if (remember) {
      std::vector<std::vector<uint16_t>> frames;
      for (size_t f = 0; f < result->output.ranges.size(); ++f) {
        frames.push_back(
            QuantizeRanges(result->output.ranges[f], result->output.mask_prob[f], mask_threshold));
      }
      session->RememberPrediction(meta.sequence, std::move(frames));
    }
    const PredictionStages& stages = result->output.stages;
    if (stages.candidates_seconds > 0) {
      metrics_->RecordStage("candidates", stages.candidates_seconds);
      metrics_->RecordStage("choice", stages.choice_seconds);
    }
    const auto encoding_start = Clock::now();
    v1::Prediction prediction;
    EncodePrediction(result->output, meta, version ? version->predictor : predictor, encoding,
                     *projector, mask_threshold, &prediction);
    metrics_->RecordStage("encode",
                          std::chrono::duration<double>(Clock::now() - encoding_start).count());
    if (version) {
      prediction.set_model(version->name);
      prediction.set_model_version(version->version);
      metrics_->RecordModelPrediction(version->name, version->version);
    }
    v1::Timings* t = prediction.mutable_timings();
    t->set_queue_seconds(result->queue_seconds);
    t->set_inference_seconds(result->inference_seconds);
    t->set_batch_size(result->batch_size);
    t->set_total_seconds(std::chrono::duration<double>(Clock::now() - accepted).count());
    done(std::move(prediction));
  };
  if (absl::Status s = batcher_->Submit(item); !s.ok()) {
    if (session != nullptr) session->ReleaseWindow();
    return s;
  }
  heap_release_->ScanAccepted();
  return item;
}

}  // namespace lidarcast::server
