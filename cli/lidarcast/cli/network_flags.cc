#include "lidarcast/cli/network_flags.h"

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "lidarcast/base/file_util.h"

namespace lidarcast::tools {

absl::StatusOr<NetworkConfig> NetworkByName(const std::string& name) {
  if (name == "default") return DefaultNetworkConfig();
  if (name == "small") return SmallNetworkConfig();
  absl::StatusOr<std::string> text = ReadFileBytes(name);
  if (!text.ok()) {
    return absl::NotFoundError(absl::StrCat("network '", name,
                                            "' is not default, small or a readable JSON file (",
                                            text.status().message(), ")"));
  }
  return NetworkConfigFromJson(*text);
}

SensorConfig SensorForNetwork(SensorConfig sensor, const NetworkConfig& network) {
  if (sensor.height == network.height && sensor.width == network.width) return sensor;
  sensor.height = network.height;
  sensor.width = network.width;
  sensor.name += absl::StrFormat("-%dx%d", network.height, network.width);
  return sensor;
}

}  // namespace lidarcast::tools
