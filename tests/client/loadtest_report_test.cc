#include "lidarcast/client_tools/loadtest_report.h"

#include <gtest/gtest.h>

#include <string>

#include "lidarcast/client_tools/svg_chart.h"

namespace lidarcast::client {
namespace {

int Count(const std::string& text, const std::string& what) {
  int n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

TEST(SvgChart, TicksAreRoundAndEscapingCoversMarkup) {
  EXPECT_EQ(NiceTicks(0, 97, 6), (std::vector<double>{0, 20, 40, 60, 80}));
  const std::vector<double> fifths = NiceTicks(0, 1, 5);
  ASSERT_EQ(fifths.size(), 6u);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(fifths[i], 0.2 * i, 1e-12);
  EXPECT_EQ(NiceTicks(3, 3, 5), (std::vector<double>{3}));
  EXPECT_EQ(HtmlEscape("<a href='x'>&\"</a>"), "&lt;a href=&#39;x&#39;&gt;&amp;&quot;&lt;/a&gt;");
  SvgChart chart("t <1>", "x", "y");
  chart.AddLine({{0, 1}, {1, 2}}, "#000", "line");
  chart.AddHorizontalLine(5, "#f00", "budget");
  const std::string svg = chart.Render();
  EXPECT_EQ(Count(svg, "<svg"), 1);
  EXPECT_NE(svg.find("t &lt;1&gt;"), std::string::npos);
  EXPECT_NE(svg.find(">budget</text>"), std::string::npos);
}

TEST(LoadReport, ShowsEveryRunTheSweepAndErrorsWithoutFetchingAnything) {
  LoadReportInput in;
  in.header = {{"model", "<script>alert(1)</script>.lcm"}, {"target", "127.0.0.1:1"}};
  in.sweep = true;
  in.capacity_sensors = 1;
  in.budget_ms = 100;
  in.warmup_s = 1;
  for (int sensors : {1, 2}) {
    LoadRunRecord run;
    run.summary = {
        {"sensors", sensors},
        {"rate_hz", 10},
        {"offered_predictions_per_s", 10.0 * sensors},
        {"achieved_predictions_per_s", sensors == 1 ? 10.0 : 14.0},
        {"late_share", sensors == 1 ? 0.0 : 0.3},
        {"latency", {{"count", 20}, {"p50_ms", 40.0 * sensors}, {"p99_ms", 90.0 * sensors}}}};
    for (int i = 0; i < 20; ++i) {
      run.samples.push_back({i % sensors, 0.1 * i, 30.0 + 5 * i, "prediction"});
    }
    if (sensors == 2) {
      run.summary["errors"] = {{"RESOURCE_EXHAUSTED", 3}};
      for (int i = 0; i < 3; ++i) run.samples.push_back({1, 1.5, 1.0, "RESOURCE_EXHAUSTED"});
    }
    in.runs.push_back(run);
  }
  const std::string html = RenderLoadReportHtml(in);
  EXPECT_EQ(Count(html, "<script"), 0);
  EXPECT_NE(html.find("&lt;script&gt;alert(1)"), std::string::npos);
  EXPECT_EQ(Count(html, "http://www.w3.org/2000/svg"), Count(html, "<svg"));
  EXPECT_EQ(Count(html, "src="), 0);
  // Sweep: latency and load against sensors; each run: its timeline and histogram; the run with
  // errors also its errors over time.
  EXPECT_EQ(Count(html, "<svg"), 2 + 2 + 3);
  EXPECT_NE(html.find("capacity: 1 sensors"), std::string::npos);
  EXPECT_NE(html.find("Errors by code over time"), std::string::npos);
  EXPECT_NE(html.find("<td>RESOURCE_EXHAUSTED</td><td>3</td>"), std::string::npos);
  EXPECT_NE(html.find("budget 100 ms"), std::string::npos);
  EXPECT_EQ(Count(html, "<details"), 2);
}

}  // namespace
}  // namespace lidarcast::client
