#include "lidarcast/client_tools/drive_streaming.h"

#include <atomic>
#include <chrono>
#include <memory>
#include <string>
#include <thread>
#include <utility>

#include "absl/strings/str_cat.h"
#include "lidarcast/cli/progress_bar.h"
#include "lidarcast/client/sensor_stream.h"
#include "lidarcast/client_tools/capture_period.h"
#include "lidarcast/client_tools/evaluation_thread.h"
#include "lidarcast/client_tools/scan_dropper.h"
#include "lidarcast/client_tools/scan_hooks.h"

namespace lidarcast::client {
namespace {

using Clock = std::chrono::steady_clock;

// Where the scans go and what counts them.
struct ScanSink {
  SensorStream* stream = nullptr;
  OnlineEvaluator* evaluator = nullptr;
  std::atomic<int>* received = nullptr;  // answers arrived, and scans that will get none
  tools::ProgressBar* bar = nullptr;
};

// Sends the drive's scans at --rate (or as fast as the answers come), dropping those that the
// dropper or a full stream drop.
absl::Status SendScans(const ClientToolOptions& options, const DriveToStream& drive,
                       int64_t period_us, Clock::time_point start, ScanDropper* dropper,
                       const ScanSink& sink) {
  const double rate = options.rate;
  for (int i = 0; i < drive.frames; ++i) {
    if (rate > 0) {
      std::this_thread::sleep_until(
          start + std::chrono::microseconds(static_cast<int64_t>(i * 1e6 / rate)));
    } else {
      while (sink.received->load() < i) {
        std::this_thread::sleep_for(std::chrono::microseconds(200));
      }
    }
    sink.evaluator->MarkSent(i, Clock::now());
    if (dropper->Drop()) {
      sink.evaluator->CountDropped();
      ++*sink.received;
      continue;
    }
    v1::Scan scan = MakeScan(options.sensor_id, static_cast<uint64_t>(i),
                             ScanTimestampUs(drive, i, period_us), drive.scans[i]);
    if (i < static_cast<int>(drive.poses.size())) SetScanPose(drive.poses[i], &scan);
    absl::Status pushed = sink.stream->Push(scan);
    if (absl::IsResourceExhausted(pushed)) {
      // The server is behind and this stream holds its most unanswered scans: the scan is
      // dropped, as a sensor's newest data would be.
      sink.evaluator->CountRefused(std::string(pushed.message()));
      ++*sink.received;
      continue;
    }
    if (!pushed.ok()) return pushed;
    sink.bar->Update(i + 1, absl::StrCat(sink.evaluator->predictions(), " predictions"));
  }
  return absl::OkStatus();
}

EvaluationSetup EvaluationSetupOf(const ClientToolOptions& options, int frames) {
  EvaluationSetup setup;
  setup.out = options.out;
  setup.format = options.format;
  setup.bev_png = options.bev_png;
  setup.bev_frame = options.bev_frame >= 0 ? options.bev_frame : frames / 2;
  return setup;
}

}  // namespace

absl::StatusOr<StreamedDrive> StreamDrive(const ClientToolOptions& options, Client* client,
                                          const v1::ModelInfo& info,
                                          const v1::SessionOptions& session,
                                          const DriveToStream& drive,
                                          const RangeProjector& projector) {
  OnlineEvaluator online(EvaluationSetupOf(options, drive.frames), info, projector, drive.scans);
  std::atomic<int> received{0};
  SensorStreamOptions so;
  so.sensor_id = options.sensor_id;
  so.session = session;
  so.replay_scans = info.past_frames() - 1;
  EvaluationThread evaluator([&](const StreamAnswer& a) { online.Evaluate(a); });
  absl::StatusOr<std::unique_ptr<SensorStream>> stream =
      SensorStream::Open(client, so, [&](const StreamAnswer& a) {
        ++received;
        evaluator.Push(a);
      });
  if (!stream.ok()) {
    evaluator.Finish();
    return stream.status();
  }
  absl::StatusOr<ScanDropper> dropper = DropperFor(options.dropper_for, 0);
  if (!dropper.ok()) {
    evaluator.Finish();
    return dropper.status();
  }
  tools::ProgressBar bar("stream", drive.frames);
  const Clock::time_point start = Clock::now();
  absl::Status sent = SendScans(options, drive, CapturePeriodUs(session, info), start, &*dropper,
                                {stream->get(), &online, &received, &bar});
  if (!sent.ok()) {
    evaluator.Finish();
    return sent;
  }
  StreamedDrive out;
  out.closed = (*stream)->Close(std::chrono::seconds(30));
  evaluator.Finish();
  bar.Finish();
  out.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  out.results = online.Results();
  return out;
}

}  // namespace lidarcast::client
