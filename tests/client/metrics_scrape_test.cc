#include "lidarcast/client_tools/metrics_scrape.h"

#include <gtest/gtest.h>

namespace lidarcast::client {
namespace {

TEST(ParsePrometheusText, SumsOverLabelsAndKeepsEachLabelledSample) {
  const MetricSums sums = ParsePrometheusText(
      "# HELP lidarcast_stage_seconds Time per scan in each stage\n"
      "# TYPE lidarcast_stage_seconds histogram\n"
      "lidarcast_stage_seconds_sum{stage=\"decode\"} 0.5\n"
      "lidarcast_stage_seconds_sum{stage=\"encode\"} 0.25\n"
      "lidarcast_stage_seconds_count{stage=\"decode\"} 100\n"
      "lidarcast_batch_size_count 7\n"
      "not a sample\n");
  EXPECT_DOUBLE_EQ(sums.at("lidarcast_stage_seconds_sum"), 0.75);
  EXPECT_DOUBLE_EQ(sums.at("lidarcast_stage_seconds_sum{stage=\"decode\"}"), 0.5);
  EXPECT_DOUBLE_EQ(sums.at("lidarcast_stage_seconds_count{stage=\"decode\"}"), 100);
  EXPECT_DOUBLE_EQ(sums.at("lidarcast_batch_size_count"), 7);
  EXPECT_EQ(sums.count("not"), 0u);
}

}  // namespace
}  // namespace lidarcast::client
