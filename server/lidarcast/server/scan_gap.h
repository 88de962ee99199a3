// Whether two scans a session received in turn are consecutive: one sequence number and, when
// both carry a timestamp, one period apart.
#pragma once

#include <cstdint>
#include <string>

namespace lidarcast::server {

struct ScanGap {
  bool found = false;
  // Scans lost between the two, by sequence number or by time (the larger).
  int64_t missing = 0;
  // The missing scans can stand in the window at their places: sequence numbers and time agree on
  // a whole number of periods. A timestamp going back or an irregular step is not fillable.
  bool fillable = true;
  std::string why;  // for the client: what was missing or wrong
};

// `sequence` is above `previous_sequence` (the session checked). A timestamp of 0 is "not given".
// `tolerance`: how far (a fraction of the period) a step may be off a whole number of periods.
ScanGap FindGap(uint64_t previous_sequence, int64_t previous_timestamp_us, uint64_t sequence,
                int64_t timestamp_us, int64_t period_us, double tolerance);

}  // namespace lidarcast::server
