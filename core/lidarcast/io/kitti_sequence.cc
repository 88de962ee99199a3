#include "lidarcast/io/kitti_sequence.h"

#include <algorithm>
#include <system_error>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "lidarcast/base/status_macros.h"

namespace lidarcast {
namespace fs = std::filesystem;
namespace {

absl::Status CountMismatch(const fs::path& file, size_t lines, size_t frames) {
  return absl::FailedPreconditionError(
      absl::StrCat(file.string(), ": ", lines, " entries, but velodyne/ holds ", frames, " scans"));
}

// The sequence's own poses.txt, else the official layout's poses/NN.txt beside sequences/.
fs::path FindPoses(const fs::path& dir, const std::string& id) {
  std::error_code ec;
  fs::path own = dir / "poses.txt";
  if (fs::is_regular_file(own, ec)) return own;
  fs::path official = dir.parent_path().parent_path() / "poses" / (id + ".txt");
  if (fs::is_regular_file(official, ec)) return official;
  return {};
}

}  // namespace

absl::StatusOr<KittiSequence> KittiSequence::Open(const fs::path& sequence_dir) {
  std::error_code ec;
  if (!fs::is_directory(sequence_dir, ec)) {
    return absl::NotFoundError(absl::StrCat(sequence_dir.string(), ": no such sequence folder"));
  }
  const fs::path velodyne = sequence_dir / "velodyne";
  if (!fs::is_directory(velodyne, ec)) {
    return absl::NotFoundError(absl::StrCat(velodyne.string(), ": missing velodyne/ folder"));
  }
  KittiSequence seq;
  seq.dir_ = sequence_dir;
  seq.id_ = fs::path(sequence_dir).lexically_normal().filename().string();
  if (seq.id_.empty())
    seq.id_ = fs::path(sequence_dir).lexically_normal().parent_path().filename().string();
  for (const fs::directory_entry& entry : fs::directory_iterator(velodyne, ec)) {
    if (entry.is_regular_file() && entry.path().extension() == ".bin") {
      seq.scan_paths_.push_back(entry.path());
    }
  }
  if (ec) return absl::InternalError(absl::StrCat(velodyne.string(), ": ", ec.message()));
  std::sort(seq.scan_paths_.begin(), seq.scan_paths_.end());
  const size_t frames = seq.scan_paths_.size();

  if (const fs::path poses = FindPoses(sequence_dir, seq.id_); !poses.empty()) {
    LIDARCAST_ASSIGN_OR_RETURN(std::vector<Pose> read, ReadPoses(poses));
    if (read.size() != frames) return CountMismatch(poses, read.size(), frames);
    seq.poses_ = std::move(read);
  }
  if (const fs::path times = sequence_dir / "times.txt"; fs::is_regular_file(times, ec)) {
    LIDARCAST_ASSIGN_OR_RETURN(std::vector<double> read, ReadTimes(times));
    if (read.size() != frames) return CountMismatch(times, read.size(), frames);
    seq.times_ = std::move(read);
  }
  if (const fs::path calib = sequence_dir / "calib.txt"; fs::is_regular_file(calib, ec)) {
    LIDARCAST_ASSIGN_OR_RETURN(KittiCalib read, ReadCalib(calib));
    seq.calib_ = std::move(read);
    seq.has_calib_ = true;
  }
  return seq;
}

absl::StatusOr<KittiSequence> KittiSequence::Open(const fs::path& dataset_root,
                                                  absl::string_view sequence_id) {
  return Open(dataset_root / "sequences" / std::string(sequence_id));
}

std::vector<Pose> KittiSequence::lidar_poses() const {
  return has_calib_ ? CameraPosesToLidar(poses_, calib_) : poses_;
}

absl::StatusOr<PointCloud> KittiSequence::Scan(int frame) const {
  if (frame < 0 || frame >= num_frames()) {
    return absl::OutOfRangeError(
        absl::StrCat("sequence ", id_, ": frame ", frame, " outside [0, ", num_frames(), ")"));
  }
  return ReadKittiScan(scan_paths_[frame]);
}

absl::StatusOr<std::vector<std::string>> ParseSequenceList(absl::string_view spec) {
  std::vector<std::string> ids;
  for (absl::string_view part : absl::StrSplit(spec, ',', absl::SkipWhitespace())) {
    part = absl::StripAsciiWhitespace(part);
    std::vector<absl::string_view> bounds = absl::StrSplit(part, '-');
    int first = 0;
    int last = 0;
    const bool ok = bounds.size() <= 2 && absl::SimpleAtoi(bounds.front(), &first) &&
                    absl::SimpleAtoi(bounds.back(), &last) && first >= 0 && last >= first &&
                    last < 10000;
    if (!ok) {
      return absl::InvalidArgumentError(absl::StrCat("sequence list '", spec, "': '", part,
                                                     "' is not N or N-M with 0 <= N <= M"));
    }
    for (int id = first; id <= last; ++id) ids.push_back(absl::StrFormat("%02d", id));
  }
  if (ids.empty()) {
    return absl::InvalidArgumentError(absl::StrCat("sequence list '", spec, "' is empty"));
  }
  return ids;
}

absl::StatusOr<std::vector<std::string>> ListSequences(const fs::path& dataset_root) {
  const fs::path sequences = dataset_root / "sequences";
  std::error_code ec;
  if (!fs::is_directory(sequences, ec)) {
    return absl::NotFoundError(absl::StrCat(sequences.string(), ": missing sequences/ folder"));
  }
  std::vector<std::string> ids;
  for (const fs::directory_entry& entry : fs::directory_iterator(sequences, ec)) {
    if (entry.is_directory() && fs::is_directory(entry.path() / "velodyne", ec)) {
      ids.push_back(entry.path().filename().string());
    }
  }
  std::sort(ids.begin(), ids.end());
  return ids;
}

}  // namespace lidarcast
