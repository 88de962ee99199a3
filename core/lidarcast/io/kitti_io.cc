#include "lidarcast/io/kitti_io.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "lidarcast/base/file_util.h"
#include "lidarcast/base/status_macros.h"

namespace lidarcast {
namespace {

constexpr size_t kBytesPerPoint = 16;
static_assert(sizeof(float) == 4, "KITTI scans are float32");

absl::Status LineError(const std::filesystem::path& path, size_t line, absl::string_view why) {
  return absl::InvalidArgumentError(absl::StrCat(path.string(), ":", line, ": ", why));
}

// Splits text into lines, keeping the 1-based line number and skipping blank lines.
std::vector<std::pair<size_t, absl::string_view>> NumberedLines(absl::string_view text) {
  std::vector<std::pair<size_t, absl::string_view>> lines;
  size_t number = 0;
  for (absl::string_view line : absl::StrSplit(text, '\n')) {
    ++number;
    line = absl::StripAsciiWhitespace(line);
    if (!line.empty()) lines.emplace_back(number, line);
  }
  return lines;
}

absl::StatusOr<std::vector<double>> ParseNumbers(const std::filesystem::path& path, size_t line,
                                                 absl::string_view text, size_t expected) {
  std::vector<double> values;
  for (absl::string_view token : absl::StrSplit(text, absl::ByAnyChar(" \t"), absl::SkipEmpty())) {
    double v = 0.0;
    if (!absl::SimpleAtod(token, &v) || !std::isfinite(v)) {
      return LineError(path, line, absl::StrCat("'", token, "' is not a finite number"));
    }
    values.push_back(v);
  }
  if (expected > 0 && values.size() != expected) {
    return LineError(path, line,
                     absl::StrCat("expected ", expected, " numbers, got ", values.size()));
  }
  return values;
}

Eigen::Matrix<double, 3, 4> RowMajor3x4(const std::vector<double>& v) {
  Eigen::Matrix<double, 3, 4> m;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) m(r, c) = v[r * 4 + c];
  }
  return m;
}

std::string FormatRowMajor3x4(const Eigen::Matrix<double, 3, 4>& m) {
  std::string line;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) {
      absl::StrAppendFormat(&line, "%s%.12e", line.empty() ? "" : " ", m(r, c));
    }
  }
  return line;
}

}  // namespace

absl::StatusOr<PointCloud> ReadKittiScan(const std::filesystem::path& path) {
  absl::StatusOr<std::string> bytes = ReadFileBytes(path);
  if (!bytes.ok()) return bytes.status();
  if (bytes->size() % kBytesPerPoint != 0) {
    return absl::DataLossError(absl::StrCat(path.string(), ": size ", bytes->size(),
                                            " bytes is not a multiple of 16 (x, y, z, "
                                            "reflectance as float32): truncated or not a scan"));
  }
  const size_t n = bytes->size() / kBytesPerPoint;
  PointCloud cloud;
  cloud.points.resize(n);
  cloud.intensity.resize(n);
  const char* data = bytes->data();
  for (size_t i = 0; i < n; ++i) {
    float record[4];
    std::memcpy(record, data + i * kBytesPerPoint, kBytesPerPoint);
    cloud.points[i] = Eigen::Vector3f(record[0], record[1], record[2]);
    cloud.intensity[i] = record[3];
  }
  return cloud;
}

absl::Status WriteKittiScan(const std::filesystem::path& path, const PointCloud& cloud) {
  std::string bytes(cloud.size() * kBytesPerPoint, '\0');
  const bool intensity = cloud.has_intensity();
  for (size_t i = 0; i < cloud.size(); ++i) {
    const float record[4] = {cloud.points[i].x(), cloud.points[i].y(), cloud.points[i].z(),
                             intensity ? cloud.intensity[i] : 0.0f};
    std::memcpy(bytes.data() + i * kBytesPerPoint, record, kBytesPerPoint);
  }
  return WriteFileBytes(path, bytes);
}

absl::StatusOr<std::vector<Pose>> ReadPoses(const std::filesystem::path& path) {
  LIDARCAST_ASSIGN_OR_RETURN(std::string text, ReadFileBytes(path));
  std::vector<Pose> poses;
  for (const auto& [number, line] : NumberedLines(text)) {
    LIDARCAST_ASSIGN_OR_RETURN(std::vector<double> values, ParseNumbers(path, number, line, 12));
    Pose pose = Pose::Identity();
    pose.matrix().topRows<3>() = RowMajor3x4(values);
    poses.push_back(pose);
  }
  return poses;
}

absl::Status WritePoses(const std::filesystem::path& path, const std::vector<Pose>& poses) {
  std::string text;
  for (const Pose& pose : poses) {
    absl::StrAppend(&text, FormatRowMajor3x4(pose.matrix().topRows<3>()), "\n");
  }
  return WriteFileBytes(path, text);
}

absl::StatusOr<std::vector<double>> ReadTimes(const std::filesystem::path& path) {
  LIDARCAST_ASSIGN_OR_RETURN(std::string text, ReadFileBytes(path));
  std::vector<double> times;
  for (const auto& [number, line] : NumberedLines(text)) {
    LIDARCAST_ASSIGN_OR_RETURN(std::vector<double> values, ParseNumbers(path, number, line, 1));
    times.push_back(values[0]);
  }
  return times;
}

absl::Status WriteTimes(const std::filesystem::path& path, const std::vector<double>& times) {
  std::string text;
  for (double t : times) absl::StrAppendFormat(&text, "%.6e\n", t);
  return WriteFileBytes(path, text);
}

Pose KittiCalib::velo_to_cam() const {
  Pose pose = Pose::Identity();
  auto it = matrices.find("Tr");
  if (it != matrices.end()) pose.matrix().topRows<3>() = it->second;
  return pose;
}

absl::StatusOr<KittiCalib> ReadCalib(const std::filesystem::path& path) {
  LIDARCAST_ASSIGN_OR_RETURN(std::string text, ReadFileBytes(path));
  KittiCalib calib;
  for (const auto& [number, line] : NumberedLines(text)) {
    const size_t colon = line.find(':');
    if (colon == absl::string_view::npos || colon == 0) {
      return LineError(path, number, "expected 'KEY: 12 numbers'");
    }
    LIDARCAST_ASSIGN_OR_RETURN(std::vector<double> values,
                               ParseNumbers(path, number, line.substr(colon + 1), 12));
    calib.matrices[std::string(absl::StripAsciiWhitespace(line.substr(0, colon)))] =
        RowMajor3x4(values);
  }
  return calib;
}

absl::Status WriteCalib(const std::filesystem::path& path, const KittiCalib& calib) {
  std::string text;
  for (const auto& [key, matrix] : calib.matrices) {
    absl::StrAppend(&text, key, ": ", FormatRowMajor3x4(matrix), "\n");
  }
  return WriteFileBytes(path, text);
}

std::vector<Pose> CameraPosesToLidar(const std::vector<Pose>& camera_poses,
                                     const KittiCalib& calib) {
  const Pose tr = calib.velo_to_cam();
  const Pose tr_inv = tr.inverse();
  std::vector<Pose> lidar;
  lidar.reserve(camera_poses.size());
  for (const Pose& pose : camera_poses) lidar.push_back(tr_inv * pose * tr);
  return lidar;
}

}  // namespace lidarcast
