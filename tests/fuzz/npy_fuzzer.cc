// NumPy .npy files (datasets, ground truth): header parsing, shapes, dtypes, sizes.
#include <cstdint>

#include "fuzz_file.h"
#include "lidarcast/io/npy.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  (void)lidarcast::ReadNpy(lidarcast::fuzz::WriteInput(data, size, ".npy"));
  return 0;
}
