#include "network_flags.h"

#include <fstream>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace lidarcast::tools {

absl::StatusOr<NetworkConfig> NetworkByName(const std::string& name) {
  if (name == "default") return DefaultNetworkConfig();
  if (name == "small") return SmallNetworkConfig();
  std::ifstream in(name);
  if (!in) {
    return absl::NotFoundError(
        absl::StrCat("network '", name, "' is not default, small or a readable JSON file"));
  }
  std::stringstream text;
  text << in.rdbuf();
  return NetworkConfigFromJson(text.str());
}

SensorConfig SensorForNetwork(SensorConfig sensor, const NetworkConfig& network) {
  if (sensor.height == network.height && sensor.width == network.width) return sensor;
  sensor.height = network.height;
  sensor.width = network.width;
  sensor.name += absl::StrFormat("-%dx%d", network.height, network.width);
  return sensor;
}

}  // namespace lidarcast::tools
