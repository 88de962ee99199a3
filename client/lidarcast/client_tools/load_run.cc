#include "lidarcast/client_tools/load_run.h"

#include <sys/resource.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <thread>
#include <utility>

#include "lidarcast/base/status_macros.h"
#include "lidarcast/client_tools/load_sensor_sender.h"
#include "lidarcast/client_tools/load_tally.h"

namespace lidarcast::client {
namespace {

using Clock = std::chrono::steady_clock;

// The running counts on stderr, every half second until the run's end.
void ShowProgress(const LoadTally& tally, int sensors, Clock::time_point end) {
  while (Clock::now() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    const LoadTally::Progress p = tally.progress();
    std::fprintf(stderr,
                 "\rloadtest %d sensors: sent %lld answered %lld predictions %lld late %lld   ",
                 sensors, static_cast<long long>(p.sent), static_cast<long long>(p.answered),
                 static_cast<long long>(p.predictions), static_cast<long long>(p.late));
  }
  std::fprintf(stderr, "\n");
}

double CpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_stime.tv_sec + (u.ru_utime.tv_usec + u.ru_stime.tv_usec) * 1e-6;
}

// The run's schedule: a short lead before the first scan, the warm-up, the measured seconds.
LoadRunContext ScheduleRun(const LoadOptions& options, Client* client, const LoadRunSetup& setup) {
  LoadRunContext ctx;
  ctx.options = &options;
  ctx.client = client;
  ctx.session = &setup.session;
  ctx.sensors = setup.sensors;
  ctx.replay = setup.replay;
  ctx.capture_period_us = setup.capture_period_us;
  ctx.unary = setup.mode == LoadMode::kUnary;
  ctx.start = Clock::now() + std::chrono::milliseconds(200);
  ctx.measure_from =
      ctx.start + std::chrono::microseconds(static_cast<int64_t>(options.warmup_s * 1e6));
  ctx.end =
      ctx.measure_from + std::chrono::microseconds(static_cast<int64_t>(options.duration_s * 1e6));
  ctx.period = std::chrono::microseconds(static_cast<int64_t>(1e6 / options.rate));
  return ctx;
}

}  // namespace

absl::StatusOr<MetricSums> ScrapeMetrics(const std::string& url) {
  if (url.empty()) return MetricSums{};
  LIDARCAST_ASSIGN_OR_RETURN(std::string text, HttpGet(url));
  return ParsePrometheusText(text);
}

absl::StatusOr<LoadRunResult> RunLoad(const LoadOptions& options, Client* client,
                                      const std::vector<std::vector<v1::Scan>>& sequences,
                                      LoadRunSetup setup) {
  LIDARCAST_ASSIGN_OR_RETURN(setup.mode, ParseLoadMode(options.mode));
  LoadRunMeasurements measured;
  LIDARCAST_ASSIGN_OR_RETURN(measured.before, ScrapeMetrics(options.metrics_url));
  const double cpu_before = CpuSeconds();
  std::atomic<int> unary_in_flight{0};
  LoadRunContext ctx = ScheduleRun(options, client, setup);
  LoadTally tally(setup.sensors, ctx.start, ctx.measure_from, options.budget_ms / 1e3);
  ctx.tally = &tally;
  ctx.unary_in_flight = &unary_in_flight;
  std::vector<std::thread> senders;
  senders.reserve(setup.sensors);
  for (int s = 0; s < setup.sensors; ++s) {
    senders.emplace_back(
        [&ctx, &sequences, s] { SensorSender(ctx, sequences[s % sequences.size()], s).Run(); });
  }
  std::thread progress([&] { ShowProgress(tally, setup.sensors, ctx.end); });
  for (auto& t : senders) t.join();
  progress.join();
  for (int i = 0; i < 1000 && unary_in_flight.load() > 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  measured.client_cpu_s = CpuSeconds() - cpu_before;
  measured.after = ScrapeMetrics(options.metrics_url);
  measured.counts = tally.Take();
  return SummarizeLoadRun(options, setup, std::move(measured));
}

}  // namespace lidarcast::client
