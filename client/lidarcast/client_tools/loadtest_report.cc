#include "lidarcast/client_tools/loadtest_report.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "lidarcast/client_tools/svg_chart.h"

namespace lidarcast::client {
namespace {

// Tableau-like colours, one per sensor (repeating past ten).
const char* const kPalette[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
                                "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"};
constexpr const char* kBudget = "#c00000";
constexpr int kLegendSensors = 8;  // sensors named in a legend; the rest share its colours

double Get(const nlohmann::json& j, const char* key, const char* sub = nullptr) {
  const nlohmann::json* v = j.contains(key) ? &j.at(key) : nullptr;
  if (v != nullptr && sub != nullptr) v = v->contains(sub) ? &v->at(sub) : nullptr;
  return v != nullptr && v->is_number() ? v->get<double>() : 0.0;
}

int64_t ErrorCount(const nlohmann::json& run) {
  int64_t errors = 0;
  if (run.contains("errors")) {
    for (const auto& [code, n] : run.at("errors").items()) errors += n.get<int64_t>();
  }
  return errors;
}

std::string Cell(double v, int decimals = 1) { return absl::StrFormat("%.*f", decimals, v); }

std::string SummaryTable(const LoadReportInput& in) {
  std::string html =
      "<table><tr><th>sensors</th><th>offered /s</th><th>achieved /s</th><th>p50 ms</th>"
      "<th>p90 ms</th><th>p99 ms</th><th>max ms</th><th>late</th><th>errors</th>"
      "<th>within budget</th></tr>\n";
  for (const LoadRunRecord& run : in.runs) {
    const nlohmann::json& r = run.summary;
    const int64_t errors = ErrorCount(r);
    const bool held = Get(r, "latency", "p99_ms") <= in.budget_ms && errors == 0 &&
                      Get(r, "latency", "count") > 0;
    absl::StrAppend(
        &html, "<tr><td>", static_cast<int>(Get(r, "sensors")), "</td><td>",
        Cell(Get(r, "offered_predictions_per_s")), "</td><td>",
        Cell(Get(r, "achieved_predictions_per_s")), "</td><td>", Cell(Get(r, "latency", "p50_ms")),
        "</td><td>", Cell(Get(r, "latency", "p90_ms")), "</td><td>",
        Cell(Get(r, "latency", "p99_ms")), "</td><td>", Cell(Get(r, "latency", "max_ms")),
        "</td><td>", Cell(100 * Get(r, "late_share")), "%</td><td>", errors, "</td><td class=\"",
        held ? "ok\">yes" : "bad\">no", "</td></tr>\n");
  }
  return html + "</table>\n";
}

std::string SweepCharts(const LoadReportInput& in) {
  std::vector<const LoadRunRecord*> runs;
  for (const LoadRunRecord& r : in.runs) runs.push_back(&r);
  std::sort(runs.begin(), runs.end(), [](const LoadRunRecord* a, const LoadRunRecord* b) {
    return Get(a->summary, "sensors") < Get(b->summary, "sensors");
  });
  SvgChart latency("Latency against sensors", "sensors", "latency [ms]");
  SvgChart::Series p50, p99, offered, achieved;
  for (const LoadRunRecord* r : runs) {
    const double n = Get(r->summary, "sensors");
    p50.emplace_back(n, Get(r->summary, "latency", "p50_ms"));
    p99.emplace_back(n, Get(r->summary, "latency", "p99_ms"));
    offered.emplace_back(n, Get(r->summary, "offered_predictions_per_s"));
    achieved.emplace_back(n, Get(r->summary, "achieved_predictions_per_s"));
  }
  const double most = runs.empty() ? 1 : Get(runs.back()->summary, "sensors");
  latency.SetXRange(0, most + 1);
  latency.AddLine(p50, kPalette[0], "p50");
  latency.AddLine(p99, kPalette[1], "p99");
  latency.AddHorizontalLine(in.budget_ms, kBudget, absl::StrCat("budget ", in.budget_ms, " ms"));
  const std::string capacity = absl::StrCat("capacity: ", in.capacity_sensors, " sensors");
  if (in.capacity_sensors > 0) latency.AddVerticalLine(in.capacity_sensors, "#2ca02c", capacity);
  SvgChart load("Achieved against offered load", "sensors", "predictions per second");
  load.SetXRange(0, most + 1);
  load.AddLine(offered, "#7f7f7f", "offered", true);
  load.AddLine(achieved, kPalette[0], "achieved");
  if (in.capacity_sensors > 0) load.AddVerticalLine(in.capacity_sensors, "#2ca02c", capacity);
  return absl::StrCat("<h2>Sweep</h2>\n<p>", HtmlEscape(capacity), " at ", in.budget_ms,
                      " ms p99 without errors.</p>\n", latency.Render(), load.Render());
}

std::string RunSection(const LoadReportInput& in, const LoadRunRecord& run, bool open) {
  const nlohmann::json& r = run.summary;
  const int sensors = static_cast<int>(Get(r, "sensors"));
  std::string html = absl::StrCat(
      "<details", open ? " open" : "", "><summary>", sensors, " sensor", sensors == 1 ? "" : "s",
      " at ", Get(r, "rate_hz"), " Hz: p99 ", Cell(Get(r, "latency", "p99_ms")), " ms, ",
      Cell(Get(r, "achieved_predictions_per_s")), " of ", Cell(Get(r, "offered_predictions_per_s")),
      " predictions/s</summary>\n");
  // Latency over time, per sensor.
  SvgChart timeline("Latency over time (predictions)", "scheduled send time [s]", "latency [ms]");
  std::map<int, SvgChart::Series> by_sensor;
  std::vector<double> latencies;
  std::map<std::string, int64_t> outcomes;
  double t_max = 0;
  for (const LoadSample& s : run.samples) {
    ++outcomes[s.outcome];
    t_max = std::max(t_max, s.sent_s);
    if (s.outcome != "prediction") continue;
    by_sensor[s.sensor].emplace_back(s.sent_s, s.latency_ms);
    if (s.sent_s >= in.warmup_s) latencies.push_back(s.latency_ms);
  }
  for (const auto& [sensor, points] : by_sensor) {
    timeline.AddPoints(points, kPalette[sensor % 10],
                       sensor < kLegendSensors    ? absl::StrCat("sensor ", sensor)
                       : sensor == kLegendSensors ? "sensors 8+ (colours repeat)"
                                                  : "");
  }
  timeline.AddHorizontalLine(in.budget_ms, kBudget, "budget");
  if (in.warmup_s > 0) timeline.AddVerticalLine(in.warmup_s, "#7f7f7f", "end of warm-up");
  timeline.SetXRange(0, std::max(1.0, t_max));
  // The histogram of the measured latencies.
  SvgChart histogram("Latency histogram (after the warm-up)", "latency [ms]", "predictions");
  if (!latencies.empty()) {
    const double hi =
        std::max(*std::max_element(latencies.begin(), latencies.end()), in.budget_ms * 1.1);
    const int bins = 40;
    const double width = hi / bins;
    std::vector<int64_t> counts(bins, 0);
    for (double l : latencies) ++counts[std::min(bins - 1, static_cast<int>(l / width))];
    std::vector<std::array<double, 3>> bars;
    bars.reserve(bins);
    for (int i = 0; i < bins; ++i) {
      bars.push_back({i * width, (i + 1) * width, static_cast<double>(counts[i])});
    }
    histogram.AddBars(bars, kPalette[0], "predictions");
    histogram.SetXRange(0, hi);
  }
  histogram.AddVerticalLine(in.budget_ms, kBudget, absl::StrCat("budget ", in.budget_ms, " ms"));
  // Answers by outcome.
  std::string table = "<table><tr><th>outcome</th><th>answers</th></tr>\n";
  for (const auto& [name, n] : outcomes) {
    absl::StrAppend(&table, "<tr><td>", HtmlEscape(name), "</td><td>", n, "</td></tr>\n");
  }
  absl::StrAppend(&table, "</table>\n");
  const int64_t errors = ErrorCount(r);
  // Errors by code over time.
  std::string error_chart;
  if (errors > 0) {
    const int bins = 30;
    const double width = std::max(1.0, t_max) / bins;
    std::map<std::string, std::vector<double>> per_code;
    for (const LoadSample& s : run.samples) {
      if (s.outcome == "prediction" || s.outcome == "warming_up") continue;
      std::vector<double>& counts = per_code[s.outcome];
      counts.resize(bins, 0.0);
      counts[std::min(bins - 1, static_cast<int>(s.sent_s / width))] += 1.0 / width;
    }
    SvgChart chart("Errors by code over time", "scheduled send time [s]", "errors per second");
    int colour = 3;
    for (const auto& [code, counts] : per_code) {
      SvgChart::Series series;
      for (int b = 0; b < bins; ++b) series.emplace_back((b + 0.5) * width, counts[b]);
      chart.AddLine(series, kPalette[colour++ % 10], code);
    }
    chart.SetXRange(0, std::max(1.0, t_max));
    error_chart = chart.Render();
  }
  absl::StrAppend(&html, timeline.Render(), histogram.Render(), error_chart,
                  "<h3>Answers by outcome</h3>\n",
                  errors == 0 ? "<p>No errors.</p>\n"
                              : absl::StrCat("<p class=\"bad\">", errors, " errors.</p>\n"),
                  table, "</details>\n");
  return html;
}

}  // namespace

std::string RenderLoadReportHtml(const LoadReportInput& in) {
  std::string title = "lidarcast-loadtest report";
  std::string html = absl::StrCat(
      "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>", title,
      "</title>\n<style>body{font-family:sans-serif;margin:24px;max-width:980px}"
      "table{border-collapse:collapse;margin:8px 0}td,th{border:1px solid #ccc;padding:3px 8px;"
      "text-align:right}th{background:#f4f4f4}.ok{color:#1a7f1a}.bad{color:#c00000}"
      "svg{display:block;margin:10px 0}summary{font-weight:bold;cursor:pointer;margin:12px 0}"
      "</style></head><body>\n<h1>",
      title, "</h1>\n<p>");
  for (const auto& [key, value] : in.header.items()) {
    absl::StrAppend(&html, "<b>", HtmlEscape(key), "</b>: ",
                    HtmlEscape(value.is_string() ? value.get<std::string>() : value.dump()),
                    "<br>\n");
  }
  absl::StrAppend(&html, "<b>budget</b>: ", in.budget_ms, " ms p99; latency counts from each ",
                  "scan's scheduled send time (open loop)</p>\n<h2>Runs</h2>\n", SummaryTable(in));
  if (in.sweep && !in.runs.empty()) absl::StrAppend(&html, SweepCharts(in));
  absl::StrAppend(&html, "<h2>Each run</h2>\n");
  for (size_t i = 0; i < in.runs.size(); ++i) {
    absl::StrAppend(&html, RunSection(in, in.runs[i], i + 1 == in.runs.size()));
  }
  absl::StrAppend(&html, "</body></html>\n");
  return html;
}

absl::Status WriteLoadReport(const std::filesystem::path& dir, const LoadReportInput& input) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec)
    return absl::InternalError(absl::StrCat("cannot make ", dir.string(), ": ", ec.message()));
  const std::filesystem::path path = dir / "index.html";
  std::ofstream out(path, std::ios::binary);
  out << RenderLoadReportHtml(input);
  out.close();
  if (!out) return absl::InternalError(absl::StrCat("cannot write ", path.string()));
  return absl::OkStatus();
}

}  // namespace lidarcast::client
