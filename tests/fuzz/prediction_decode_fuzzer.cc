// The client's decoding of a server's answer (points and range images) against the model info
// the same server described: a broken or hostile server must give an error, never a crash.
#include <fuzzer/FuzzedDataProvider.h>

#include <cstdint>

#include "lidarcast/client/client.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  FuzzedDataProvider in(data, size);
  lidarcast::v1::ModelInfo model;
  if (!model.ParseFromString(in.ConsumeRandomLengthString(512))) return 0;
  lidarcast::v1::Prediction prediction;
  if (!prediction.ParseFromString(in.ConsumeRemainingBytesAsString())) return 0;
  (void)lidarcast::client::PredictionClouds(prediction, model);
  return 0;
}
