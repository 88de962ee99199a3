// Whole model files (.lcm: LibTorch's pickle archive of metadata and weights), as a server loads
// them at start-up and the tools load them for evaluation.
#include <cstdint>

#include "fuzz_file.h"
#include "lidarcast/network/model_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  (void)lidarcast::LoadModel(lidarcast::fuzz::WriteInput(data, size, ".lcm"));
  return 0;
}
