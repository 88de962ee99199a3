// Reads a Prometheus text endpoint (plain HTTP GET, e.g. http://127.0.0.1:9464/metrics) and sums
// the samples of a metric over its label sets; each labelled sample is also kept by its full
// name (e.g. lidarcast_stage_seconds_sum{stage="decode"}).
#pragma once

#include <map>
#include <string>

#include "absl/status/statusor.h"

namespace lidarcast::client {

// Sample name (labels stripped) -> the sum of its values; sample name with its labels as the
// text has them -> its value.
using MetricSums = std::map<std::string, double>;

absl::StatusOr<std::string> HttpGet(const std::string& url, int timeout_ms = 3000);
MetricSums ParsePrometheusText(const std::string& text);

}  // namespace lidarcast::client
