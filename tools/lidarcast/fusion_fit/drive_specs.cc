#include "lidarcast/fusion_fit/drive_specs.h"

#include <utility>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"

namespace lidarcast {

absl::StatusOr<std::vector<DriveSpec>> ParseDrives(const std::string& spec) {
  std::vector<DriveSpec> out;
  for (absl::string_view item : absl::StrSplit(spec, ',', absl::SkipEmpty())) {
    std::pair<std::string, std::string> kv = absl::StrSplit(item, absl::MaxSplits('=', 1));
    if (kv.first.empty() || kv.second.empty()) {
      return absl::InvalidArgumentError(
          absl::StrCat("--drives: '", item, "' is not NAME=SEQUENCE_DIR"));
    }
    for (const DriveSpec& d : out) {
      if (d.name == kv.first)
        return absl::InvalidArgumentError(absl::StrCat("--drives: '", d.name, "' twice"));
    }
    out.push_back({kv.first, kv.second});
  }
  if (out.size() < 2) return absl::InvalidArgumentError("--drives needs at least two drives");
  return out;
}

absl::StatusOr<std::vector<int>> ParseHidden(const std::string& spec) {
  std::vector<int> out;
  for (absl::string_view s : absl::StrSplit(spec, ',', absl::SkipEmpty())) {
    int v = 0;
    if (!absl::SimpleAtoi(s, &v) || v < 1 || v > 1024)
      return absl::InvalidArgumentError("--hidden: widths in [1, 1024], comma-separated");
    out.push_back(v);
  }
  if (out.size() > 6) return absl::InvalidArgumentError("--hidden: at most 6 layers");
  return out;
}

}  // namespace lidarcast
