// lodo.md and lodo.json: the leave-one-drive-out measurement as Markdown tables (per drive, over
// all windows per step, per driving regime; with poses and by ICP) and as JSON.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "absl/status/status.h"
#include "lidarcast/fusion_fit/fusion_lodo.h"
#include "lidarcast/geometry/sensor_config.h"

namespace lidarcast {

// Returns the Markdown; adds to `report` the keys with_poses, icp (drives, windows and each
// method's means), regimes_with_poses, regimes_icp, windows, and one entry per row to "drives".
std::string LodoReport(const LodoResults& results, const SensorConfig& sensor,
                       nlohmann::json* report);

// out_dir/lodo.md (unless `markdown` is empty) and out_dir/lodo.json.
absl::Status WriteLodoFiles(const std::filesystem::path& out_dir, const std::string& markdown,
                            const nlohmann::json& report);

}  // namespace lidarcast
