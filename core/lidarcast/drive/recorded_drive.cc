#include "lidarcast/drive/recorded_drive.h"

#include <algorithm>
#include <cmath>
#include <memory>

#include "absl/status/status.h"
#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/io/kitti_io.h"
#include "lidarcast/io/kitti_sequence.h"
#include "lidarcast/io/pcd.h"
#include "lidarcast/io/ply.h"
#ifdef LIDARCAST_WITH_ROSBAG
#include "lidarcast/drive/rosbag_drive.h"
#endif

namespace lidarcast {
namespace {

namespace fs = std::filesystem;

std::string Extension(const fs::path& path) {
  return absl::AsciiStrToLower(path.extension().string());
}

// "1317022451.123456" (seconds with a decimal point) as microseconds.
bool StampFromName(const std::string& stem, int64_t* us) {
  const size_t dot = stem.find('.');
  if (dot == std::string::npos || dot == 0 || dot + 1 == stem.size()) return false;
  for (size_t i = 0; i < stem.size(); ++i) {
    if (i != dot && !absl::ascii_isdigit(static_cast<unsigned char>(stem[i]))) return false;
  }
  int64_t seconds = 0;
  if (!absl::SimpleAtoi(stem.substr(0, dot), &seconds) || seconds > 10'000'000'000) return false;
  std::string fraction = stem.substr(dot + 1, 6);
  fraction.resize(6, '0');
  int64_t micros = 0;
  if (!absl::SimpleAtoi(fraction, &micros)) return false;
  *us = seconds * 1'000'000 + micros;
  return true;
}

RecordedDrive FromKitti(KittiSequence seq) {
  std::vector<int64_t> stamps;
  for (double t : seq.times()) stamps.push_back(std::llround(t * 1e6));
  if (static_cast<int>(stamps.size()) != seq.num_frames()) stamps.clear();
  std::vector<Pose> poses = seq.has_poses() ? seq.lidar_poses() : std::vector<Pose>{};
  if (static_cast<int>(poses.size()) < seq.num_frames()) poses.clear();
  poses.resize(std::min<size_t>(poses.size(), seq.num_frames()));
  auto shared = std::make_shared<KittiSequence>(std::move(seq));
  const int frames = shared->num_frames();
  std::string name = shared->dir().string();
  return RecordedDrive(
      std::move(name), frames, [shared](int f) { return shared->Scan(f); }, std::move(poses),
      std::move(stamps));
}

}  // namespace

absl::StatusOr<PointCloud> RecordedDrive::Scan(int frame) const {
  if (frame < 0 || frame >= frames_) {
    return absl::OutOfRangeError(
        absl::StrCat(name_, ": frame ", frame, " of ", frames_, " frames"));
  }
  return read_(frame);
}

absl::StatusOr<std::string> DriveKind(const fs::path& path) {
  std::error_code ec;
  if (fs::is_regular_file(path, ec)) {
    if (Extension(path) == ".bag") return std::string("rosbag");
    return absl::InvalidArgumentError(
        absl::StrCat(path.string(), ": a file that is not a ROS bag (.bag)"));
  }
  if (!fs::is_directory(path, ec)) {
    return absl::NotFoundError(absl::StrCat(path.string(), ": no such file or folder"));
  }
  if (fs::is_directory(path / "velodyne", ec)) return std::string("kitti");
  for (const auto& e : fs::directory_iterator(path, ec)) {
    const std::string ext = Extension(e.path());
    if (e.is_regular_file() && (ext == ".pcd" || ext == ".ply")) return std::string("files");
  }
  return absl::NotFoundError(absl::StrCat(
      path.string(), ": neither a KITTI sequence (velodyne/) nor a folder of .pcd or .ply files"));
}

absl::StatusOr<RecordedDrive> OpenPointCloudFolder(const fs::path& dir) {
  std::vector<fs::path> files;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string ext = Extension(e.path());
    if (e.is_regular_file() && (ext == ".pcd" || ext == ".ply")) files.push_back(e.path());
  }
  if (ec) return absl::NotFoundError(absl::StrCat(dir.string(), ": ", ec.message()));
  if (files.empty()) {
    return absl::NotFoundError(absl::StrCat(dir.string(), ": no .pcd or .ply files"));
  }
  std::sort(files.begin(), files.end());
  const std::string kind = Extension(files.front());
  for (const fs::path& f : files) {
    if (Extension(f) != kind) {
      return absl::InvalidArgumentError(
          absl::StrCat(dir.string(), ": both .pcd and .ply files; a drive is one kind (",
                       files.front().filename().string(), ", ", f.filename().string(), ")"));
    }
  }
  std::vector<int64_t> stamps;
  for (const fs::path& f : files) {
    int64_t us = 0;
    if (!StampFromName(f.stem().string(), &us)) {
      stamps.clear();
      break;
    }
    stamps.push_back(us);
  }
  std::vector<Pose> poses;
  if (fs::exists(dir / "poses.txt", ec)) {
    LIDARCAST_ASSIGN_OR_RETURN(poses, ReadPoses(dir / "poses.txt"));
    if (poses.size() != files.size()) {
      return absl::InvalidArgumentError(absl::StrCat(
          (dir / "poses.txt").string(), ": ", poses.size(), " poses for ", files.size(), " files"));
    }
  }
  const bool pcd = kind == ".pcd";
  const int frames = static_cast<int>(files.size());
  return RecordedDrive(
      dir.string(), frames,
      [files = std::move(files), pcd](int f) {
        return pcd ? ReadPcd(files[f]) : ReadPly(files[f]);
      },
      std::move(poses), std::move(stamps));
}

absl::StatusOr<RecordedDrive> OpenRecordedDrive(const fs::path& path, const DriveOptions& options) {
  LIDARCAST_ASSIGN_OR_RETURN(const std::string kind, DriveKind(path));
  if (kind == "kitti") {
    LIDARCAST_ASSIGN_OR_RETURN(KittiSequence seq, KittiSequence::Open(path));
    return FromKitti(std::move(seq));
  }
  if (kind == "files") return OpenPointCloudFolder(path);
#ifdef LIDARCAST_WITH_ROSBAG
  return OpenRosbagDrive(path, options);
#else
  (void)options;
  return absl::UnimplementedError(absl::StrCat(
      path.string(), ": this build reads no ROS bags (build with librosbag-storage-dev)"));
#endif
}

absl::StatusOr<std::vector<NamedDrive>> OpenDrives(const fs::path& path,
                                                   const std::vector<std::string>& sequence_ids,
                                                   const DriveOptions& options) {
  std::vector<NamedDrive> out;
  std::error_code ec;
  if (fs::is_directory(path / "sequences", ec)) {
    std::vector<std::string> ids = sequence_ids;
    if (ids.empty()) {
      LIDARCAST_ASSIGN_OR_RETURN(ids, ListSequences(path));
    }
    for (const std::string& id : ids) {
      LIDARCAST_ASSIGN_OR_RETURN(KittiSequence seq, KittiSequence::Open(path, id));
      out.push_back({id, FromKitti(std::move(seq))});
    }
    if (out.empty()) {
      return absl::NotFoundError(absl::StrCat(path.string(), ": no sequences under sequences/"));
    }
    return out;
  }
  if (!sequence_ids.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat(path.string(),
                     ": sequences were named, but it is one drive, not a folder with sequences/"));
  }
  LIDARCAST_ASSIGN_OR_RETURN(RecordedDrive drive, OpenRecordedDrive(path, options));
  std::string id = (path.filename().empty() ? path.parent_path() : path).filename().string();
  out.push_back({std::move(id), std::move(drive)});
  return out;
}

bool RosbagSupported() {
#ifdef LIDARCAST_WITH_ROSBAG
  return true;
#else
  return false;
#endif
}

}  // namespace lidarcast
