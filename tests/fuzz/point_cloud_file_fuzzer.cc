// Recorded-drive files: PCD (ascii, binary, binary_compressed) and PLY (ascii, binary either
// endian) files, and ROS PointCloud2 layouts. The first byte picks the reader; for PointCloud2
// the next bytes are the layout (sizes, byte order, up to 8 fields) and the rest its data.
#include <fuzzer/FuzzedDataProvider.h>

#include <cstdint>
#include <string>

#include "lidarcast/io/pcd.h"
#include "lidarcast/io/ply.h"
#include "lidarcast/io/point_cloud2.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const absl::string_view file(reinterpret_cast<const char*>(data + 1), size - 1);
  switch (data[0] % 3) {
    case 0:
      (void)lidarcast::ParsePcd(file, "fuzz.pcd");
      break;
    case 1:
      (void)lidarcast::ParsePly(file, "fuzz.ply");
      break;
    default: {
      FuzzedDataProvider in(data + 1, size - 1);
      static const char* const kNames[] = {"x", "y", "z", "intensity", "ring", "t"};
      lidarcast::PointCloud2Layout layout;
      layout.height = in.ConsumeIntegralInRange<uint32_t>(0, 64);
      layout.width = in.ConsumeIntegral<uint32_t>();
      layout.is_bigendian = in.ConsumeBool();
      layout.point_step = in.ConsumeIntegralInRange<uint32_t>(0, 256);
      layout.row_step = in.ConsumeIntegral<uint32_t>();
      const int fields = in.ConsumeIntegralInRange<int>(0, 8);
      for (int i = 0; i < fields; ++i) {
        lidarcast::PointCloud2Field f;
        f.name = kNames[in.ConsumeIntegralInRange<int>(0, 5)];
        f.offset = in.ConsumeIntegral<uint32_t>();
        f.datatype = in.ConsumeIntegral<uint8_t>();
        f.count = in.ConsumeIntegral<uint32_t>();
        layout.fields.push_back(f);
      }
      const std::string bytes = in.ConsumeRemainingBytesAsString();
      (void)lidarcast::DecodePointCloud2(
          layout,
          absl::MakeConstSpan(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()));
      break;
    }
  }
  return 0;
}
