// The server's scan decoding (every encoding, sensor ids, poses) on scans a client could send.
#include <fuzzer/FuzzedDataProvider.h>

#include <cstdint>

#include "lidarcast/geometry/range_projector.h"
#include "lidarcast/geometry/sensor_config.h"
#include "lidarcast/server/scan_codec.h"

namespace {

const lidarcast::RangeProjector& Projector() {
  static const lidarcast::RangeProjector* projector = [] {
    lidarcast::SensorConfig sensor = *lidarcast::SensorPreset("hdl64e");
    sensor.width = 512;  // the shipped model's geometry
    return new lidarcast::RangeProjector(*lidarcast::RangeProjector::Create(sensor));
  }();
  return *projector;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  FuzzedDataProvider in(data, size);
  lidarcast::v1::Scan scan;
  const bool as_message = in.ConsumeBool();
  if (as_message) {
    // A whole serialized Scan, as gRPC would hand it over.
    const std::string bytes = in.ConsumeRemainingBytesAsString();
    if (!scan.ParseFromString(bytes)) return 0;
  } else {
    scan.set_sensor_id(in.ConsumeRandomLengthString(160));
    scan.set_encoding(static_cast<lidarcast::v1::ScanEncoding>(in.ConsumeIntegralInRange(0, 6)));
    if (in.ConsumeBool()) {
      const int numbers = in.ConsumeIntegralInRange(0, 13);
      for (int i = 0; i < numbers; ++i) {
        scan.mutable_pose()->add_matrix(in.ConsumeFloatingPoint<double>());
      }
    }
    scan.set_data(in.ConsumeRemainingBytesAsString());
  }
  (void)lidarcast::server::ValidateSensorId(scan.sensor_id());
  (void)lidarcast::server::DecodeScan(scan, Projector(), /*max_points=*/200000);
  return 0;
}
