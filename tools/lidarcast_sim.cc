// lidarcast-sim: writes simulated LiDAR drives in the KITTI Odometry layout.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "absl/flags/flag.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "lidarcast/base/random.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/cli/json_output.h"
#include "lidarcast/cli/progress_bar.h"
#include "lidarcast/cli/sensor_flags.h"
#include "lidarcast/cli/tool_main.h"
#include "lidarcast/io/kitti_sequence.h"
#include "lidarcast/sim/sequence_simulation.h"

ABSL_FLAG(std::string, out, "", "Dataset root to write: <out>/sequences/NN/... (required)");
ABSL_FLAG(std::string, sequences, "00", "Sequence ids, e.g. 00-09 or 00,03");
ABSL_FLAG(int, frames, 100, "Scans per sequence");
ABSL_FLAG(std::string, preset, "town",
          "Town preset: town, highway, suburb, static, stop-and-go, turns");
ABSL_FLAG(uint64_t, seed, 0, "Seed; each sequence draws its own town and traffic from it");
ABSL_FLAG(double, density, 1.0, "Scale of buildings, trees, poles and parked cars");
ABSL_FLAG(int, cars, -1, "Moving cars and vans (-1: the preset's)");
ABSL_FLAG(int, cyclists, -1, "Cyclists (-1: the preset's)");
ABSL_FLAG(int, pedestrians, -1, "Pedestrians (-1: the preset's)");
ABSL_FLAG(double, ego_max_speed, -1, "Top speed of the ego vehicle in m/s (-1: the preset's, 15)");
ABSL_FLAG(double, agent_max_speed, -1, "Top speed of other vehicles in m/s (-1: the preset's)");
ABSL_FLAG(double, rate, 10.0, "Scans per second");
ABSL_FLAG(double, noise, 0.02, "Range noise, standard deviation in metres");
ABSL_FLAG(double, dropout, 0.02, "Share of returns dropped at random");
ABSL_FLAG(double, sim_max_range, 120.0, "No return beyond this range, metres");
ABSL_FLAG(bool, rolling_shutter, false, "Move the sensor during the sweep");
ABSL_FLAG(bool, agents, false, "Write agents/NNNNNN.json: ground-truth boxes in the sensor frame");
ABSL_FLAG(bool, render, false, "Write render/NNNNNN_range.png and _bev.png per frame");
ABSL_FLAG(int, threads, 0, "Ray-casting threads (0: all cores)");

namespace lidarcast {
namespace {

absl::StatusOr<sim::SimulationConfig> ConfigFromFlags() {
  sim::SimulationConfig c;
  LIDARCAST_ASSIGN_OR_RETURN(c.town, sim::TownPreset(absl::GetFlag(FLAGS_preset)));
  LIDARCAST_ASSIGN_OR_RETURN(c.sensor, tools::SensorFromFlags());
  c.lidar = sim::DefaultLidarModel(c.sensor);
  const double density = absl::GetFlag(FLAGS_density);
  if (!(density >= 0.0 && density <= 4.0))
    return absl::InvalidArgumentError("--density must be in [0, 4]");
  c.town.building_density = std::min(1.0f, static_cast<float>(c.town.building_density * density));
  c.town.trees_per_100m *= static_cast<float>(density);
  c.town.poles_per_100m *= static_cast<float>(density);
  c.town.parked_cars_per_100m *= static_cast<float>(density);
  for (auto [flag, field] : {std::pair{absl::GetFlag(FLAGS_cars), &c.town.cars},
                             std::pair{absl::GetFlag(FLAGS_cyclists), &c.town.cyclists},
                             std::pair{absl::GetFlag(FLAGS_pedestrians), &c.town.pedestrians}}) {
    if (flag > 500) return absl::InvalidArgumentError("at most 500 agents of a kind");
    if (flag >= 0) *field = flag;
  }
  if (absl::GetFlag(FLAGS_ego_max_speed) >= 0)
    c.town.ego_speed_max_mps = absl::GetFlag(FLAGS_ego_max_speed);
  if (absl::GetFlag(FLAGS_agent_max_speed) >= 0) {
    c.town.car_speed_max_mps = absl::GetFlag(FLAGS_agent_max_speed);
    c.town.car_speed_min_mps = std::min(c.town.car_speed_min_mps, c.town.car_speed_max_mps);
  }
  c.frames = absl::GetFlag(FLAGS_frames);
  c.rate_hz = absl::GetFlag(FLAGS_rate);
  c.lidar.range_noise_m = static_cast<float>(absl::GetFlag(FLAGS_noise));
  c.lidar.dropout = static_cast<float>(absl::GetFlag(FLAGS_dropout));
  c.lidar.max_range_m = static_cast<float>(absl::GetFlag(FLAGS_sim_max_range));
  c.lidar.rolling_shutter = absl::GetFlag(FLAGS_rolling_shutter);
  c.write_agents = absl::GetFlag(FLAGS_agents);
  c.render = absl::GetFlag(FLAGS_render);
  c.threads = absl::GetFlag(FLAGS_threads);
  if (!(c.lidar.range_noise_m >= 0 && c.lidar.range_noise_m < 1))
    return absl::InvalidArgumentError("--noise must be in [0, 1)");
  if (!(c.lidar.dropout >= 0 && c.lidar.dropout < 1))
    return absl::InvalidArgumentError("--dropout must be in [0, 1)");
  return c;
}

absl::Status Run() {
  const std::filesystem::path out = absl::GetFlag(FLAGS_out);
  if (out.empty()) return absl::InvalidArgumentError("--out is required (see --help)");
  LIDARCAST_ASSIGN_OR_RETURN(sim::SimulationConfig base, ConfigFromFlags());
  LIDARCAST_ASSIGN_OR_RETURN(std::vector<std::string> ids,
                             ParseSequenceList(absl::GetFlag(FLAGS_sequences)));
  tools::ProgressBar bar("simulate", static_cast<int64_t>(ids.size()) * base.frames);
  nlohmann::json rows = nlohmann::json::array();
  int64_t done = 0;
  for (const std::string& id : ids) {
    sim::SimulationConfig config = base;
    int number = 0;
    if (!absl::SimpleAtoi(id, &number)) number = 0;
    config.seed = sim::HashSeed(absl::GetFlag(FLAGS_seed), static_cast<uint64_t>(number));
    const std::filesystem::path dir = out / "sequences" / id;
    LIDARCAST_ASSIGN_OR_RETURN(sim::SequenceSummary s,
                               sim::SimulateSequence(config, dir, [&](int frames) {
                                 bar.Update(done + frames, "sequence " + id);
                               }));
    done += base.frames;
    rows.push_back({{"sequence", id},
                    {"dir", dir.string()},
                    {"frames", s.frames},
                    {"points_min", s.points_min},
                    {"points_mean", s.points_mean},
                    {"points_max", s.points_max},
                    {"distance_m", s.distance_m},
                    {"ego_speed_max_mps", s.speed_max_mps},
                    {"agents", s.agents},
                    {"world_triangles", s.world_triangles},
                    {"seconds", s.seconds},
                    {"scans_per_second", s.frames / s.seconds}});
  }
  bar.Finish();
  std::printf("%-4s %7s %9s %9s %9s %9s %8s %7s %8s\n", "seq", "frames", "pts_min", "pts_mean",
              "pts_max", "dist_m", "vmax", "agents", "scans/s");
  for (const nlohmann::json& r : rows) {
    std::printf("%-4s %7d %9lld %9.0f %9lld %9.1f %8.1f %7d %8.1f\n",
                r["sequence"].get<std::string>().c_str(), r["frames"].get<int>(),
                r["points_min"].get<long long>(), r["points_mean"].get<double>(),
                r["points_max"].get<long long>(), r["distance_m"].get<double>(),
                r["ego_speed_max_mps"].get<double>(), r["agents"].get<int>(),
                r["scans_per_second"].get<double>());
  }
  const nlohmann::json summary = {
      {"preset", absl::GetFlag(FLAGS_preset)},
      {"seed", absl::GetFlag(FLAGS_seed)},
      {"sensor", nlohmann::json::parse(SensorConfigToJson(base.sensor))},
      {"sequences", rows}};
  LIDARCAST_RETURN_IF_ERROR(tools::WriteJsonFile(out / "sim_summary.json", summary));
  std::printf("wrote %s (KITTI layout) and %s\n", (out / "sequences").c_str(),
              (out / "sim_summary.json").c_str());
  return absl::OkStatus();
}

}  // namespace
}  // namespace lidarcast

int main(int argc, char** argv) {
  lidarcast::tools::InitTool(
      argc, argv,
      "Simulate LiDAR drives through procedural towns and write them in the KITTI Odometry\n"
      "layout (velodyne/*.bin, poses.txt with the sensor's poses, times.txt, calib.txt).\n"
      "  lidarcast-sim --out DIR [--sequences 00-09] [--frames N] [--preset town] [--seed S]\n"
      "                [--sensor hdl64e] [--render] [--agents]");
  return lidarcast::tools::ExitWith(lidarcast::Run());
}
