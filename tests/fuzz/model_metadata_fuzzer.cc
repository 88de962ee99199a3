// The JSON a model file carries: its whole metadata (network, sensor, provenance) and the network
// and sensor configurations alone (also the --sensor and --network files of the tools). The
// first byte picks which.
#include <cstdint>
#include <string>

#include "lidarcast/geometry/sensor_config.h"
#include "lidarcast/model/model_metadata.h"
#include "lidarcast/model/network_config.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::string text(reinterpret_cast<const char*>(data) + 1, size - 1);
  switch (data[0] % 3) {
    case 0:
      (void)lidarcast::NetworkConfigFromJson(text);
      break;
    case 1:
      (void)lidarcast::SensorConfigFromJson(text);
      break;
    default:
      (void)lidarcast::ModelMetadataFromJson(text, "fuzz");
      break;
  }
  return 0;
}
