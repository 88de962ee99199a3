#include "lidarcast/sim/sequence_simulation.h"

#include <chrono>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "lidarcast/base/random.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/geometry/range_projector.h"
#include "lidarcast/io/kitti_io.h"
#include "lidarcast/sim/lidar_simulator.h"
#include "lidarcast/sim/town.h"
#include "lidarcast/sim/traffic.h"
#include "lidarcast/viz/render.h"

namespace lidarcast::sim {
namespace {

namespace fs = std::filesystem;

constexpr double kMaxSubstep = 0.05;  // seconds

absl::Status Validate(const SimulationConfig& c) {
  if (c.frames < 1) return absl::InvalidArgumentError("frames must be at least 1");
  if (!(c.rate_hz > 0.0 && c.rate_hz <= 100.0)) {
    return absl::InvalidArgumentError("rate_hz must be in (0, 100]");
  }
  if (!(c.warmup_s >= 0.0)) return absl::InvalidArgumentError("warmup_s must not be negative");
  return c.sensor.Validate();
}

nlohmann::json AgentsJson(const std::vector<AgentState>& agents, const Eigen::Isometry3d& sensor,
                          double time, float ego_speed) {
  const Eigen::Isometry3f to_sensor = sensor.inverse().cast<float>();
  nlohmann::json list = nlohmann::json::array();
  for (const AgentState& a : agents) {
    const Eigen::Vector3f size = AgentSize(a.kind);
    const Eigen::Vector3f centre = to_sensor * (a.pose * Eigen::Vector3f(0, 0, size.z() / 2));
    const Eigen::Vector3f heading = to_sensor.linear() * a.pose.linear().col(0);
    const Eigen::Vector3f velocity = to_sensor.linear() * a.velocity;
    list.push_back({{"id", a.id},
                    {"kind", AgentKindName(a.kind)},
                    {"center", {centre.x(), centre.y(), centre.z()}},
                    {"size", {size.x(), size.y(), size.z()}},
                    {"yaw", std::atan2(heading.y(), heading.x())},
                    {"velocity", {velocity.x(), velocity.y(), velocity.z()}}});
  }
  return {{"time", time}, {"ego_speed_mps", ego_speed}, {"frame", "sensor"}, {"agents", list}};
}

absl::Status WriteText(const fs::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  if (!out) return absl::PermissionDeniedError(absl::StrCat(path.string(), ": cannot write"));
  return absl::OkStatus();
}

absl::Status Render(const RangeProjector& projector, const PointCloud& cloud, const fs::path& dir,
                    const std::string& stem) {
  const RangeImage image = projector.Project(cloud, {false});
  RangeRenderOptions options;
  options.max_range = static_cast<float>(projector.config().max_range_m);
  LIDARCAST_RETURN_IF_ERROR(
      WritePng(dir / (stem + "_range.png"),
               RenderRangeImage(image.range, image.height, image.width, options)));
  BirdsEyeOptions bev;
  bev.title = stem;
  bev.truth_label = "simulated scan";
  return WritePng(dir / (stem + "_bev.png"), RenderBirdsEye(cloud, nullptr, bev));
}

}  // namespace

absl::StatusOr<SequenceSummary> SimulateSequence(const SimulationConfig& config,
                                                 const fs::path& sequence_dir,
                                                 const std::function<void(int)>& progress) {
  LIDARCAST_RETURN_IF_ERROR(Validate(config));
  const auto start_time = std::chrono::steady_clock::now();
  const Town town = GenerateTown(config.town, HashSeed(config.seed, 1));
  Traffic traffic(town, HashSeed(config.seed, 2));
  LIDARCAST_ASSIGN_OR_RETURN(std::unique_ptr<LidarSimulator> lidar,
                             LidarSimulator::Create(town.mesh(), config.lidar, config.threads));
  LIDARCAST_ASSIGN_OR_RETURN(RangeProjector projector, RangeProjector::Create(config.sensor));

  std::error_code ec;
  for (const char* sub : {"velodyne", "agents", "render"}) {
    if ((std::string(sub) == "agents" && !config.write_agents) ||
        (std::string(sub) == "render" && !config.render)) {
      continue;
    }
    fs::create_directories(sequence_dir / sub, ec);
    if (ec)
      return absl::PermissionDeniedError(
          absl::StrCat((sequence_dir / sub).string(), ": ", ec.message()));
  }

  const double half_period = 0.5 / config.rate_hz;
  const int substeps = static_cast<int>(std::ceil(half_period / kMaxSubstep));
  const float dt = static_cast<float>(half_period / substeps);
  auto advance = [&](double seconds) {
    for (int i = 0, n = static_cast<int>(std::lround(seconds / dt)); i < n; ++i) traffic.Step(dt);
  };
  Eigen::Isometry3d mount = Eigen::Isometry3d::Identity();
  mount.translation().z() = config.mount_height_m;
  auto sensor_pose = [&] { return traffic.EgoPose() * mount; };
  advance(config.warmup_s);

  SequenceSummary summary;
  summary.agents = static_cast<int>(traffic.Agents().size());
  summary.world_triangles = static_cast<int64_t>(town.mesh().triangle_count());
  summary.points_min = std::numeric_limits<int64_t>::max();
  std::vector<Pose> poses;
  std::vector<double> times;
  Eigen::Isometry3d first = Eigen::Isometry3d::Identity();
  int64_t total_points = 0;
  for (int f = 0; f < config.frames; ++f) {
    SweepPoses sweep;
    sweep.sweep_start = sensor_pose();
    advance(half_period);
    sweep.sensor = sensor_pose();
    const std::vector<AgentState> agents = traffic.Agents();
    const float speed = traffic.ego_speed();
    const double time = f / config.rate_hz;
    advance(half_period);
    sweep.sweep_end = sensor_pose();
    if (f == 0)
      first = sweep.sensor;
    else
      summary.distance_m +=
          (sweep.sensor.translation() - sweep.sweep_start.translation()).norm() * 2.0;

    const PointCloud cloud =
        lidar->Scan(sweep, agents, HashSeed(config.seed, 3, static_cast<uint64_t>(f)));
    const std::string stem = absl::StrFormat("%06d", f);
    LIDARCAST_RETURN_IF_ERROR(WriteKittiScan(sequence_dir / "velodyne" / (stem + ".bin"), cloud));
    if (config.write_agents) {
      LIDARCAST_RETURN_IF_ERROR(WriteText(sequence_dir / "agents" / (stem + ".json"),
                                          AgentsJson(agents, sweep.sensor, time, speed).dump(1)));
    }
    if (config.render)
      LIDARCAST_RETURN_IF_ERROR(Render(projector, cloud, sequence_dir / "render", stem));
    poses.push_back(first.inverse() * sweep.sensor);
    times.push_back(time);
    const int64_t n = static_cast<int64_t>(cloud.size());
    total_points += n;
    summary.points_min = std::min(summary.points_min, n);
    summary.points_max = std::max(summary.points_max, n);
    summary.speed_max_mps = std::max<double>(summary.speed_max_mps, speed);
    if (progress) progress(f + 1);
  }
  LIDARCAST_RETURN_IF_ERROR(WritePoses(sequence_dir / "poses.txt", poses));
  LIDARCAST_RETURN_IF_ERROR(WriteTimes(sequence_dir / "times.txt", times));
  KittiCalib calib;
  calib.matrices["Tr"] = Eigen::Matrix<double, 3, 4>::Identity();  // poses are the LiDAR's already
  LIDARCAST_RETURN_IF_ERROR(WriteCalib(sequence_dir / "calib.txt", calib));
  summary.frames = config.frames;
  summary.points_mean = static_cast<double>(total_points) / config.frames;
  summary.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count();
  return summary;
}

}  // namespace lidarcast::sim
