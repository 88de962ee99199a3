// lidarcast-preprocess: turns a KITTI sequences folder into the reference implementation's
// processed layout, <out>/<NN>/processed/{range,xyz,intensity}/NNNNNN.npy.
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "absl/flags/flag.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/cli/drive_flags.h"
#include "lidarcast/cli/json_output.h"
#include "lidarcast/cli/progress_bar.h"
#include "lidarcast/cli/sensor_flags.h"
#include "lidarcast/cli/tool_main.h"
#include "lidarcast/drive/recorded_drive.h"
#include "lidarcast/geometry/range_projector.h"
#include "lidarcast/io/kitti_sequence.h"
#include "lidarcast/io/npy.h"

ABSL_FLAG(std::string, dataset, "",
          "A dataset root holding sequences/NN/velodyne, or one recorded drive (a KITTI sequence "
          "folder, a folder of PCD or PLY files, a ROS bag) (required)");
ABSL_FLAG(std::string, sequences, "", "Sequences to process, e.g. 00-10 (default: all present)");
ABSL_FLAG(std::string, out, "",
          "Root of the processed layout (default: <dataset>/sequences for a root, "
          "<dataset>.processed for one drive)");
ABSL_FLAG(int, threads, 0, "Worker threads (0: all cores)");
ABSL_FLAG(std::string, json_out, "", "Summary JSON (default <out>/preprocess_summary.json)");

namespace lidarcast {
namespace {

namespace fs = std::filesystem;

struct Job {
  const RecordedDrive* sequence;
  int frame;
  fs::path processed;  // <out>/<NN>/processed
};

absl::Status ProcessFrame(const RangeProjector& projector, const Job& job, RangeImage* image) {
  LIDARCAST_ASSIGN_OR_RETURN(PointCloud cloud, job.sequence->Scan(job.frame));
  projector.ProjectInto(cloud, image);
  const std::string name = absl::StrFormat("%06d.npy", job.frame);
  const int64_t h = image->height;
  const int64_t w = image->width;
  LIDARCAST_RETURN_IF_ERROR(WriteNpy(job.processed / "range" / name, {h, w}, image->range));
  LIDARCAST_RETURN_IF_ERROR(WriteNpy(job.processed / "xyz" / name, {h, w, 3}, image->xyz));
  return WriteNpy(job.processed / "intensity" / name, {h, w}, image->intensity);
}

absl::Status RunJobs(const RangeProjector& projector, const std::vector<Job>& jobs) {
  tools::ProgressBar bar("preprocess", static_cast<int64_t>(jobs.size()));
  std::atomic<size_t> next{0};
  std::atomic<int64_t> done{0};
  std::atomic<bool> failed{false};
  std::mutex error_mutex;
  absl::Status first_error;
  auto worker = [&] {
    RangeImage image;
    for (size_t i = next++; i < jobs.size(); i = next++) {
      absl::Status s = ProcessFrame(projector, jobs[i], &image);
      if (!s.ok()) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (first_error.ok()) first_error = s;
        failed = true;
        next = jobs.size();
      }
      ++done;
    }
  };
  int threads = absl::GetFlag(FLAGS_threads);
  if (threads <= 0) threads = std::max(1u, std::thread::hardware_concurrency());
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) pool.emplace_back(worker);
  while (done < static_cast<int64_t>(jobs.size()) && !failed) {
    bar.Update(done);
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  for (std::thread& t : pool) t.join();
  bar.Finish();
  return first_error;
}

absl::Status Run() {
  const fs::path dataset = absl::GetFlag(FLAGS_dataset);
  if (dataset.empty()) return absl::InvalidArgumentError("--dataset is required (see --help)");
  LIDARCAST_ASSIGN_OR_RETURN(SensorConfig sensor, tools::SensorFromFlags());
  LIDARCAST_ASSIGN_OR_RETURN(RangeProjector projector, RangeProjector::Create(sensor));
  const bool root = fs::is_directory(dataset / "sequences");
  std::vector<std::string> ids;
  if (root && absl::GetFlag(FLAGS_sequences).empty()) {
    LIDARCAST_ASSIGN_OR_RETURN(ids, ListSequences(dataset));
  } else if (!absl::GetFlag(FLAGS_sequences).empty()) {
    LIDARCAST_ASSIGN_OR_RETURN(ids, ParseSequenceList(absl::GetFlag(FLAGS_sequences)));
  }
  fs::path out = absl::GetFlag(FLAGS_out);
  if (out.empty()) out = root ? dataset / "sequences" : fs::path(dataset.string() + ".processed");
  LIDARCAST_ASSIGN_OR_RETURN(std::vector<NamedDrive> sequences,
                             OpenDrives(dataset, ids, tools::DriveOptionsFromFlags()));
  std::vector<Job> jobs;
  nlohmann::json per_sequence = nlohmann::json::array();
  for (const NamedDrive& named : sequences) {
    const RecordedDrive& seq = named.drive;
    const fs::path processed = out / named.id / "processed";
    for (const char* sub : {"range", "xyz", "intensity"}) {
      std::error_code ec;
      fs::create_directories(processed / sub, ec);
      if (ec)
        return absl::PermissionDeniedError(
            absl::StrCat((processed / sub).string(), ": ", ec.message()));
    }
    for (int f = 0; f < seq.num_frames(); ++f) jobs.push_back({&seq, f, processed});
    per_sequence.push_back(
        {{"sequence", named.id}, {"frames", seq.num_frames()}, {"processed", processed.string()}});
  }
  const auto start = std::chrono::steady_clock::now();
  LIDARCAST_RETURN_IF_ERROR(RunJobs(projector, jobs));
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  std::printf("%-10s %8s  %s\n", "sequence", "frames", "processed folder");
  for (const nlohmann::json& s : per_sequence) {
    std::printf("%-10s %8d  %s\n", s["sequence"].get<std::string>().c_str(), s["frames"].get<int>(),
                s["processed"].get<std::string>().c_str());
  }
  std::printf("%zu frames in %.2f s\n", jobs.size(), seconds);
  const nlohmann::json summary = {{"sensor", nlohmann::json::parse(SensorConfigToJson(sensor))},
                                  {"sequences", per_sequence},
                                  {"frames", jobs.size()},
                                  {"seconds", seconds}};
  std::string json_out = absl::GetFlag(FLAGS_json_out);
  if (json_out.empty()) json_out = (out / "preprocess_summary.json").string();
  LIDARCAST_RETURN_IF_ERROR(tools::WriteJsonFile(json_out, summary));
  return absl::OkStatus();
}

}  // namespace
}  // namespace lidarcast

int main(int argc, char** argv) {
  lidarcast::tools::InitTool(
      argc, argv,
      "Project every scan of a KITTI-layout dataset, or of one recorded drive, into the reference\n"
      "implementation's processed layout: <out>/<NN>/processed/{range,xyz,intensity}/NNNNNN.npy,\n"
      "float32, shapes (H, W), (H, W, 3), (H, W), -1 where no point fell (NN: the sequence, or\n"
      "the drive's file or folder name).\n"
      "  lidarcast-preprocess --dataset DIR [--sequences 00-10] [--sensor hdl64e] [--out DIR]\n" +
          std::string(lidarcast::tools::DriveInputsHelp()));
  return lidarcast::tools::ExitWith(lidarcast::Run());
}
