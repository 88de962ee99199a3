// KITTI-layout files: velodyne .bin scans, poses.txt, times.txt and calib.txt. The first byte
// picks the reader, the rest is the file.
#include <cstdint>

#include "fuzz_file.h"
#include "lidarcast/io/kitti_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::filesystem::path path = lidarcast::fuzz::WriteInput(data + 1, size - 1, ".txt");
  switch (data[0] % 4) {
    case 0:
      (void)lidarcast::ReadKittiScan(path);
      break;
    case 1:
      (void)lidarcast::ReadPoses(path);
      break;
    case 2:
      (void)lidarcast::ReadTimes(path);
      break;
    default:
      (void)lidarcast::ReadCalib(path);
      break;
  }
  return 0;
}
