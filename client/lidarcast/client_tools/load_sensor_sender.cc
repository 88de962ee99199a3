#include "lidarcast/client_tools/load_sensor_sender.h"

#include <thread>
#include <utility>

#include "absl/strings/str_cat.h"
#include "lidarcast/client_tools/load_sequences.h"
#include "lidarcast/client_tools/scan_hooks.h"
#include "lidarcast/rpc/grpc_status.h"

namespace lidarcast::client {

SensorSender::SensorSender(const LoadRunContext& ctx, const std::vector<v1::Scan>& scans,
                           int sensor)
    : ctx_(ctx),
      scans_(scans),
      s_(sensor),
      id_(absl::StrCat(ctx.options->sensor_prefix, "-", sensor)),
      disconnect_s_(ctx.options->disconnect_every_s),
      rng_(7919 + sensor),
      disconnect_gap_(disconnect_s_ > 0 ? 1 / disconnect_s_ : 1) {}

void SensorSender::Run() {
  const auto offset = ctx_.period * s_ / ctx_.sensors;  // spread the sensors over the period
  if (!ctx_.unary && !OpenStream()) return;
  Clock::time_point next_disconnect = NextDisconnectAfter(ctx_.start);
  absl::StatusOr<ScanDropper> dropper = DropperFor(ctx_.options->dropper_for, s_);
  if (!dropper.ok()) return;  // checked before the run
  for (int64_t k = 0;; ++k) {
    const Clock::time_point when = ctx_.start + offset + k * ctx_.period;
    if (when >= ctx_.end) break;
    std::this_thread::sleep_until(when);
    if (when >= next_disconnect) {
      Disconnect();
      next_disconnect = NextDisconnectAfter(when);
      if (!OpenStream()) return;
    }
    if (dropper->Drop()) {
      ctx_.tally->CountDropped();
      continue;
    }
    v1::Scan scan = ReplayFrame(scans_, k + 3 * s_);
    scan.set_sensor_id(id_);
    scan.set_sequence(k + 1);
    // Capture times one sensor period apart, however fast the load sends them.
    scan.set_timestamp_us(k * ctx_.capture_period_us);
    scheduled_[(k + 1) % scheduled_.size()] = when;
    ctx_.tally->CountSent();
    if (ctx_.unary) {
      SendUnary(std::move(scan), when);
    } else {
      PushOnStream(scan, when);
    }
  }
  Finish();
}

bool SensorSender::OpenStream() {
  SensorStreamOptions so;
  so.sensor_id = id_;
  so.session = *ctx_.session;
  so.replay_scans = ctx_.replay;
  stream_answered_ = std::make_shared<std::atomic<int64_t>>(0);
  stream_sent_ = 0;
  auto opened = SensorStream::Open(
      ctx_.client, so, [this, answered = stream_answered_](const StreamAnswer& a) {
        ++*answered;
        ctx_.tally->RecordAnswer(s_, a.response, scheduled_[a.sequence % scheduled_.size()],
                                 a.received);
      });
  if (!opened.ok()) {
    ctx_.tally->CountError(rpc::StatusCodeName(opened.status().code()));
    return false;
  }
  stream_ = std::move(*opened);
  return true;
}

void SensorSender::Disconnect() {
  stream_.reset();  // cancels the call; its reader threads are joined
  ctx_.tally->CountDisconnect(stream_sent_ - stream_answered_->load());
}

SensorSender::Clock::time_point SensorSender::NextDisconnectAfter(Clock::time_point t) {
  if (ctx_.unary || disconnect_s_ <= 0) return Clock::time_point::max();
  return t + std::chrono::microseconds(static_cast<int64_t>(disconnect_gap_(rng_) * 1e6));
}

void SensorSender::PushOnStream(const v1::Scan& scan, Clock::time_point when) {
  ++stream_sent_;
  if (absl::Status st = stream_->Push(scan); !st.ok()) {
    ++*stream_answered_;
    v1::StreamPredictResponse r;
    r.mutable_error()->set_code(static_cast<int>(st.code()));
    ctx_.tally->RecordAnswer(s_, r, when, Clock::now());
  }
}

void SensorSender::SendUnary(v1::Scan scan, Clock::time_point when) {
  auto* ctx = new grpc::ClientContext;
  ctx_.client->PrepareContext(ctx, id_);
  auto* req = new v1::PredictNextRequest;
  *req->mutable_scan() = std::move(scan);
  *req->mutable_options() = *ctx_.session;
  auto* resp = new v1::PredictNextResponse;
  ++*ctx_.unary_in_flight;
  const LoadRunContext* run = &ctx_;
  ctx_.client->stub().async()->PredictNext(
      ctx, req, resp, [run, s = s_, ctx, req, resp, when](const grpc::Status& st) {
        v1::StreamPredictResponse r;
        if (!st.ok()) {
          r.mutable_error()->set_code(static_cast<int>(st.error_code()));
        } else if (resp->has_prediction()) {
          *r.mutable_prediction() = resp->prediction();
        } else {
          *r.mutable_warming_up() = resp->warming_up();
        }
        run->tally->RecordAnswer(s, r, when, Clock::now());
        delete ctx;
        delete req;
        delete resp;
        --*run->unary_in_flight;
      });
}

void SensorSender::Finish() {
  if (stream_) {
    const int reconnects = stream_->reconnects();
    stream_->Close(std::chrono::seconds(10)).IgnoreError();
    ctx_.tally->SetReconnects(s_, reconnects);
  }
  if (ctx_.unary) {
    v1::CloseSessionRequest close;
    close.set_sensor_id(id_);
    v1::CloseSessionResponse closed;
    grpc::ClientContext ctx;
    ctx_.client->PrepareContext(&ctx, id_);
    ctx_.client->stub().CloseSession(&ctx, close, &closed);
  }
}

}  // namespace lidarcast::client
