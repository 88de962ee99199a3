#include "lidarcast/server/scan_gap.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace lidarcast::server {
namespace {

// A time step as text; steps between int64 timestamps may exceed int64, so they stay doubles.
std::string Milliseconds(double us) { return absl::StrFormat("%.1f ms", us / 1000.0); }

std::string MissingBySequence(uint64_t previous, uint64_t sequence) {
  if (sequence - previous == 2) return absl::StrCat("scan ", previous + 1, " is missing");
  return absl::StrCat("scans ", previous + 1, " to ", sequence - 1, " are missing");
}

}  // namespace

ScanGap FindGap(uint64_t previous_sequence, int64_t previous_timestamp_us, uint64_t sequence,
                int64_t timestamp_us, int64_t period_us, double tolerance) {
  ScanGap gap;
  const uint64_t by_sequence = sequence - previous_sequence;
  // The session bounds sequence jumps far below this; the cap only keeps the arithmetic signed.
  gap.missing = static_cast<int64_t>(std::min<uint64_t>(by_sequence, uint64_t{1} << 62)) - 1;
  if (previous_timestamp_us == 0 || timestamp_us == 0) {
    gap.found = by_sequence > 1;
    if (gap.found) gap.why = MissingBySequence(previous_sequence, sequence);
    return gap;
  }
  // Differences of int64 timestamps computed in double: any two fit without overflow.
  const double step_us =
      static_cast<double>(timestamp_us) - static_cast<double>(previous_timestamp_us);
  if (step_us <= 0.0) {
    gap.found = true;
    gap.fillable = false;
    gap.why =
        step_us == 0.0
            ? absl::StrCat("scan ", sequence, " has the timestamp of scan ", previous_sequence)
            : absl::StrCat("the timestamp of scan ", sequence, " is ", Milliseconds(-step_us),
                           " before that of scan ", previous_sequence);
    return gap;
  }
  const double periods = step_us / static_cast<double>(period_us);
  const double whole = std::max(1.0, std::round(periods));
  if (std::abs(periods - whole) > tolerance) {
    gap.found = true;
    gap.fillable = false;
    gap.missing = std::max<int64_t>(gap.missing, static_cast<int64_t>(std::min(whole, 1e15)) - 1);
    gap.why = absl::StrCat("scan ", sequence, " came ", Milliseconds(step_us), " after scan ",
                           previous_sequence, ", not a whole number of the ",
                           Milliseconds(static_cast<double>(period_us)), " period");
    return gap;
  }
  const auto by_time = static_cast<uint64_t>(std::min(whole, 1e15));
  if (by_time != by_sequence) {
    gap.found = true;
    gap.fillable = false;
    gap.missing = std::max<int64_t>(gap.missing, static_cast<int64_t>(by_time) - 1);
    gap.why = absl::StrCat("scan ", sequence, " is ", by_sequence, " sequence numbers but ",
                           by_time, " periods after scan ", previous_sequence);
    return gap;
  }
  gap.found = by_sequence > 1;
  if (gap.found) gap.why = MissingBySequence(previous_sequence, sequence);
  return gap;
}

}  // namespace lidarcast::server
