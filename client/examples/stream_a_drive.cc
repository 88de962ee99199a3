// The C++ client in a few lines: streams a KITTI-layout drive through a lidarcast server at 10 Hz
// and prints each prediction's steps. lidarcast-example-stream SEQUENCE_DIR [TARGET]
#include <chrono>
#include <cstdio>
#include <thread>

#include "lidarcast/client/client.h"
#include "lidarcast/client/sensor_stream.h"
#include "lidarcast/io/kitti_sequence.h"

using namespace lidarcast;  // NOLINT: an example

int main(int argc, char** argv) {
  client::ClientOptions options;
  if (argc > 2) options.target = argv[2];
  auto server = client::Client::Connect(options);
  auto drive =
      argc > 1 ? KittiSequence::Open(argv[1]) : absl::InvalidArgumentError("SEQUENCE_DIR?");
  if (!server.ok() || !drive.ok()) return 1;
  client::SensorStreamOptions car;
  car.sensor_id = "car-1";
  auto stream = client::SensorStream::Open(server->get(), car, [](const client::StreamAnswer& a) {
    if (a.response.has_prediction())
      std::printf("scan %d: %d steps\n", int(a.sequence), a.response.prediction().frames_size());
  });
  if (!stream.ok()) return 1;
  for (int f = 0; f < drive->num_frames(); ++f) {
    (void)(*stream)->Push(client::MakeScan("car-1", f + 1, f * 100000, *drive->Scan(f)));
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return (*stream)->Close().ok() ? 0 : 1;
}
