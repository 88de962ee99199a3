#include "lidarcast/evaluation/eval_drives.h"

#include <algorithm>
#include <chrono>

#include "absl/strings/str_cat.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/evaluation/side_by_side.h"
#include "lidarcast/geometry/ego_motion.h"
#include "lidarcast/geometry/scan_odometry.h"

namespace lidarcast {
namespace {

// The drive's scans registered in order (ScanOdometry), as a server session registers a sensor's.
std::vector<Pose> SessionOdometry(const EvalDrive& drive, const RangeProjector& projector) {
  ScanOdometry odometry;
  std::vector<Pose> poses;
  for (const std::vector<float>& ranges : drive.truth_ranges)
    poses.push_back(odometry.Register(projector.Reproject(ranges)).pose);
  return poses;
}

// Every scan of the drive projected at the truth's size (and the model's, with a model).
absl::Status ProjectScans(const EvalSetup& setup, EvalDrive* drive) {
  const int frames = drive->seq.num_frames();
  drive->truth_ranges.resize(frames);
  if (setup.engine) drive->ranges.resize(frames);
  std::vector<absl::Status> read(frames);
  RunSideBySide(frames, [&](size_t f) {
    absl::StatusOr<PointCloud> c = drive->seq.Scan(static_cast<int>(f));
    if (!c.ok()) {
      read[f] = c.status();
      return;
    }
    if (setup.engine) drive->ranges[f] = setup.projector->Project(*c, {false}).range;
    drive->truth_ranges[f] = setup.truth_projector->Project(*c, {false}).range;
  });
  for (const absl::Status& st : read) LIDARCAST_RETURN_IF_ERROR(st);
  return absl::OkStatus();
}

// The drive's poses and frame motions: from its poses, or its scans' session odometry.
void PlaceScans(const EvalOptions& options, const EvalSetup& setup, EvalDrive* drive,
                EvalDrives* drives) {
  drive->period_s = DrivePeriod(drive->seq);
  const bool from_scans = !drive->seq.has_poses() || options.icp;
  std::vector<Pose> odometry;
  if (!drive->seq.has_poses() || (from_scans && options.odometry == "session")) {
    const auto odometry_start = std::chrono::steady_clock::now();
    odometry = SessionOdometry(*drive, *setup.truth_projector);
    drives->odometry_seconds +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - odometry_start).count();
    drives->odometry_scans += drive->seq.num_frames();
  }
  drive->frame_motions = ConsecutiveMotions(drive->seq.has_poses() ? drive->seq.poses() : odometry);
  if (!from_scans) {
    drive->poses = drive->seq.poses();
  } else if (options.odometry == "session") {
    drive->poses = odometry;
  }
}

}  // namespace

double DrivePeriod(const RecordedDrive& drive) {
  const std::vector<int64_t>& t = drive.timestamps_us();
  std::vector<int64_t> gaps;
  for (size_t i = 1; i < t.size(); ++i) {
    if (t[i] > t[i - 1]) gaps.push_back(t[i] - t[i - 1]);
  }
  if (gaps.empty()) return 0.1;
  std::nth_element(gaps.begin(), gaps.begin() + gaps.size() / 2, gaps.end());
  return static_cast<double>(gaps[gaps.size() / 2]) * 1e-6;
}

std::vector<Pose> ConsecutiveMotions(const std::vector<Pose>& poses) {
  std::vector<Pose> motions;
  for (size_t f = 0; f + 1 < poses.size(); ++f)
    motions.push_back(RelativeMotion(poses[f], poses[f + 1]));
  return motions;
}

DrivingRegime WindowRegime(const EvalDrive& drive, int first, int frames) {
  const std::vector<Pose> motions(drive.frame_motions.begin() + first,
                                  drive.frame_motions.begin() + first + frames - 1);
  return ClassifyDrivingRegime(motions, drive.period_s);
}

absl::Status AddEvalDrive(const EvalOptions& options, const EvalSetup& setup, ListedDrive listed,
                          EvalDrives* drives) {
  EvalDrive drive{listed.name, listed.root, listed.id, std::move(listed.drive), {}, {}, {}, {}};
  LIDARCAST_RETURN_IF_ERROR(ProjectScans(setup, &drive));
  PlaceScans(options, setup, &drive, drives);
  for (int t = 0; t + setup.past + setup.future <= drive.seq.num_frames(); ++t)
    drives->windows.emplace_back(drives->data.size(), t);
  absl::StrAppend(&drives->split_name, drives->split_name.empty() ? "" : ", ", drive.name);
  drives->data.push_back(std::move(drive));
  return absl::OkStatus();
}

absl::StatusOr<EvalDrives> LoadEvalDrives(const EvalOptions& options, const EvalSetup& setup) {
  LIDARCAST_ASSIGN_OR_RETURN(std::vector<ListedDrive> listed,
                             OpenDatasetList(options.dataset, options.sequences, options.drive));
  EvalDrives drives;
  for (ListedDrive& l : listed) {
    LIDARCAST_RETURN_IF_ERROR(AddEvalDrive(options, setup, std::move(l), &drives));
  }
  if (drives.windows.empty()) return absl::InvalidArgumentError("the split has no complete window");
  return drives;
}

}  // namespace lidarcast
