#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "lidarcast/geometry/chamfer.h"
#include "lidarcast/geometry/driving_regime.h"
#include "lidarcast/geometry/range_projector.h"
#include "lidarcast/geometry/scan_statistics.h"
#include "lidarcast/io/kitti_sequence.h"
#include "lidarcast/sim/lidar_simulator.h"
#include "lidarcast/sim/sequence_simulation.h"
#include "lidarcast/sim/town.h"
#include "lidarcast/sim/traffic.h"
#include "test_paths.h"

namespace lidarcast::sim {
namespace {

namespace fs = std::filesystem;

// A small sensor keeps the tests fast; the full HDL-64E is used where the test is about it.
SimulationConfig SmallConfig(const std::string& preset, uint64_t seed, int frames) {
  SimulationConfig c;
  c.town = *TownPreset(preset);
  c.sensor = *SensorPreset("hdl64e");
  c.sensor.name = "small";
  c.sensor.height = 16;
  c.sensor.width = 256;
  c.lidar = DefaultLidarModel(c.sensor);
  c.frames = frames;
  c.seed = seed;
  c.warmup_s = 1.0;
  return c;
}

std::string ReadAll(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::map<std::string, std::string> FilesUnder(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (e.is_regular_file()) files[fs::relative(e.path(), dir).string()] = ReadAll(e.path());
  }
  return files;
}

std::vector<Eigen::Vector3f> Within(const std::vector<Eigen::Vector3f>& pts, float range) {
  std::vector<Eigen::Vector3f> out;
  for (const auto& p : pts) {
    if (p.norm() < range) out.push_back(p);
  }
  return out;
}

class SimulatorTest : public testing::TempDirTest {};

TEST_F(SimulatorTest, SameSeedGivesIdenticalBytesAndOtherSeedsDiffer) {
  SimulationConfig c = SmallConfig("town", 7, 3);
  c.write_agents = true;
  ASSERT_TRUE(SimulateSequence(c, dir() / "a").ok());
  ASSERT_TRUE(SimulateSequence(c, dir() / "b").ok());
  c.seed = 8;
  ASSERT_TRUE(SimulateSequence(c, dir() / "c").ok());
  const auto a = FilesUnder(dir() / "a");
  EXPECT_EQ(a.size(), 3u + 3u + 3u);  // scans, agent lists, poses/times/calib
  EXPECT_EQ(a, FilesUnder(dir() / "b"));
  const auto other = FilesUnder(dir() / "c");
  EXPECT_NE(a.at("velodyne/000000.bin"), other.at("velodyne/000000.bin"));
  EXPECT_NE(a.at("poses.txt"), other.at("poses.txt"));
}

TEST_F(SimulatorTest, WritesAKittiSequenceThatReadsBack) {
  SimulationConfig c = SmallConfig("town", 1, 4);
  c.render = true;
  absl::StatusOr<SequenceSummary> s = SimulateSequence(c, dir() / "sequences" / "03");
  ASSERT_TRUE(s.ok()) << s.status();
  absl::StatusOr<KittiSequence> seq = KittiSequence::Open(dir(), "03");
  ASSERT_TRUE(seq.ok()) << seq.status();
  EXPECT_EQ(seq->num_frames(), 4);
  ASSERT_TRUE(seq->has_poses());
  EXPECT_TRUE(seq->poses()[0].isApprox(Pose::Identity()));
  EXPECT_NEAR(seq->times()[3], 0.3, 1e-9);
  EXPECT_TRUE(seq->has_calib());
  EXPECT_TRUE(fs::exists(dir() / "sequences" / "03" / "render" / "000003_bev.png"));
  EXPECT_EQ(seq->Scan(2)->size(), static_cast<size_t>(fs::file_size(seq->scan_path(2)) / 16));
}

TEST_F(SimulatorTest, RejectsBadConfigs) {
  SimulationConfig c = SmallConfig("town", 1, 0);
  EXPECT_EQ(SimulateSequence(c, dir()).status().code(), absl::StatusCode::kInvalidArgument);
  c.frames = 1;
  c.rate_hz = 0;
  EXPECT_FALSE(SimulateSequence(c, dir()).ok());
  EXPECT_FALSE(TownPreset("mars").ok());
}

// The full HDL-64E in a town: scan size, ranges, beams and field of view like KITTI's.
TEST_F(SimulatorTest, Hdl64ScansLookLikeKitti) {
  SimulationConfig c = SmallConfig("town", 3, 1);
  c.sensor = *SensorPreset("hdl64e");
  c.lidar = DefaultLidarModel(c.sensor);
  ASSERT_EQ(c.lidar.beam_elevation_deg.size(), 64u);
  EXPECT_NEAR(c.lidar.beam_elevation_deg.front(), 2.70f, 1e-4);
  EXPECT_NEAR(c.lidar.beam_elevation_deg.back(), -23.56f, 1e-4);
  for (uint64_t seed : {3u, 4u}) {
    c.seed = seed;
    ASSERT_TRUE(SimulateSequence(c, dir() / std::to_string(seed)).ok());
    const PointCloud cloud =
        *ReadKittiScan(dir() / std::to_string(seed) / "velodyne" / "000000.bin");
    EXPECT_GE(cloud.size(), 100000u) << "seed " << seed;
    EXPECT_LE(cloud.size(), 130000u) << "seed " << seed;
    std::set<int> beams;
    for (size_t i = 0; i < cloud.size(); ++i) {
      const Eigen::Vector3f& p = cloud.points[i];
      const float r = p.norm();
      ASSERT_GE(r, c.lidar.min_range_m - 0.1f);
      ASSERT_LE(r, c.lidar.max_range_m + 0.1f);
      ASSERT_GE(cloud.intensity[i], 0.0f);
      ASSERT_LE(cloud.intensity[i], 1.0f);
      const float pitch = std::asin(p.z() / r) * 180.0f / static_cast<float>(M_PI);
      // Range noise is along the ray; the firing's elevation jitters around its beam's.
      int best = 0;
      for (int b = 1; b < 64; ++b) {
        if (std::abs(c.lidar.beam_elevation_deg[b] - pitch) <
            std::abs(c.lidar.beam_elevation_deg[best] - pitch)) {
          best = b;
        }
      }
      ASSERT_NEAR(c.lidar.beam_elevation_deg[best], pitch, 6 * c.lidar.elevation_jitter_deg);
      beams.insert(best);
    }
    EXPECT_EQ(beams.size(), 64u);
  }
}

// Statistics of simulated HDL-64E scans against those of the real KITTI scans (the development
// frames of sequence 00, stored as numbers in tests/data): returns per scan, pixel occupancy and
// most of the range histogram within tolerance, and the rows far closer to real than the evenly
// spaced beams without the car's roof of the first sensor model.
TEST_F(SimulatorTest, Hdl64StatisticsAreCloseToRealKittiScans) {
  absl::StatusOr<ScanStatistics> real =
      ReadScanStatistics(std::string(LIDARCAST_SOURCE_DIR) + "/tests/data/kitti00_scan_stats.json");
  ASSERT_TRUE(real.ok()) << real.status();
  const SensorConfig sensor = *SensorPreset("hdl64e");
  const RangeProjector projector = *RangeProjector::Create(sensor);
  auto simulate = [&](const LidarModel& lidar, const std::string& name) {
    SimulationConfig c = SmallConfig("town", 11, 4);
    c.sensor = sensor;
    c.lidar = lidar;
    // As `lidarcast-sim --density 1.4`, a street as built-up as KITTI's sequence 00.
    c.town.building_density = std::min(1.0f, c.town.building_density * 1.4f);
    c.town.trees_per_100m *= 1.4f;
    c.town.poles_per_100m *= 1.4f;
    c.town.parked_cars_per_100m *= 1.4f;
    EXPECT_TRUE(SimulateSequence(c, dir() / name).ok());
    std::vector<PointCloud> scans;
    for (int f = 0; f < 4; ++f) {
      char file[32];
      std::snprintf(file, sizeof(file), "%06d.bin", f);
      scans.push_back(*ReadKittiScan(dir() / name / "velodyne" / file));
    }
    return ComputeScanStatistics(scans, projector);
  };
  const std::vector<ScanCheck> checks =
      CompareScanStatistics(*real, simulate(DefaultLidarModel(sensor), "new"));
  std::map<std::string, ScanCheck> by_name;
  for (const ScanCheck& c : checks) by_name[c.name] = c;
  for (const char* name :
       {"pixel occupancy, |real - sim|", "returns per scan, |sim / real - 1|",
        "share of ranges in [10, 20) m, |real - sim|",
        "share of ranges in [20, 40) m, |real - sim|",
        "share of ranges in [40, 80) m, |real - sim|", "intensity histogram, total variation"}) {
    ASSERT_TRUE(by_name.count(name)) << name;
    EXPECT_TRUE(by_name[name].pass)
        << name << ": " << by_name[name].value << " > " << by_name[name].limit;
  }
  const double rows = by_name["row occupancy, mean |real - sim|"].value;
  EXPECT_LT(rows, 0.15);
  LidarModel even;
  for (int i = 0; i < 32; ++i) even.beam_elevation_deg.push_back(2.0f - i * (10.33f / 31));
  for (int i = 0; i < 32; ++i) even.beam_elevation_deg.push_back(-8.83f - i * (15.97f / 31));
  even.azimuth_steps = 2083;
  const std::vector<ScanCheck> old_checks = CompareScanStatistics(*real, simulate(even, "old"));
  EXPECT_GT(old_checks.front().value, rows + 0.03) << "the first sensor model's rows";
}

// Points of frame t moved by the true poses into frame t+1 land on the surfaces frame t+1 sees.
// The surfaces are those of a second run of the same drive with 8x the beams and 2x the azimuth
// steps (the traffic does not depend on the LiDAR, so the poses are the same); the distance is
// the prediction-to-ground-truth half of the Chamfer distance, between 4.5 m (inside that the
// lowest beam cannot see the ground) and 15 m, where the dense scan samples every surface finely.
TEST_F(SimulatorTest, StaticSceneRealignsWithTruePoses) {
  SimulationConfig c = SmallConfig("static", 5, 2);
  c.sensor = *SensorPreset("hdl64e");
  c.lidar = DefaultLidarModel(c.sensor);
  c.lidar.range_noise_m = 0.0f;
  c.lidar.dropout = 0.0f;
  c.warmup_s = 4.0;
  ASSERT_TRUE(SimulateSequence(c, dir() / "sequences" / "00").ok());
  SimulationConfig dense = c;
  dense.lidar.beam_elevation_deg.clear();
  const std::vector<float>& beams = c.lidar.beam_elevation_deg;
  for (size_t b = 0; b + 1 < beams.size(); ++b) {
    for (int k = 0; k < 8; ++k)
      dense.lidar.beam_elevation_deg.push_back(beams[b] + (beams[b + 1] - beams[b]) * k / 8.0f);
  }
  dense.lidar.azimuth_steps = 2 * c.lidar.azimuth_steps;
  ASSERT_TRUE(SimulateSequence(dense, dir() / "sequences" / "01").ok());

  const KittiSequence seq = *KittiSequence::Open(dir(), "00");
  const KittiSequence dense_seq = *KittiSequence::Open(dir(), "01");
  ASSERT_TRUE(dense_seq.poses()[1].isApprox(seq.poses()[1], 1e-9));
  const Pose motion = seq.poses()[1].inverse() * seq.poses()[0];
  ASSERT_GT(motion.translation().norm(), 0.3) << "the ego vehicle should be moving";
  const std::vector<Eigen::Vector3f> surfaces = Within(dense_seq.Scan(1)->points, 17.0f);
  std::vector<Eigen::Vector3f> moved;
  std::vector<Eigen::Vector3f> unmoved;
  const PointCloud first = *seq.Scan(0);
  for (const auto& p : first.points) {
    const Eigen::Vector3f q = motion.cast<float>() * p;
    if (q.norm() > 4.5f && q.norm() < 15.0f) moved.push_back(q), unmoved.push_back(p);
  }
  const double aligned = ChamferDistance(moved, surfaces)->pred_to_gt;
  const double misaligned = ChamferDistance(unmoved, surfaces)->pred_to_gt;
  std::printf("moved into frame t+1: %.2f cm^2 from its surfaces; not moved: %.2f cm^2\n",
              aligned * 1e4, misaligned * 1e4);
  EXPECT_LT(aligned, 5e-4);  // 5 cm^2
  EXPECT_GT(misaligned, 20.0 * aligned);
}

TEST_F(SimulatorTest, MovingAgentsMove) {
  SimulationConfig c = SmallConfig("town", 2, 11);
  c.write_agents = true;
  ASSERT_TRUE(SimulateSequence(c, dir() / "sequences" / "00").ok());
  const KittiSequence seq = *KittiSequence::Open(dir(), "00");
  auto world_positions = [&](int frame) {
    std::map<int, Eigen::Vector3d> out;
    const nlohmann::json j = nlohmann::json::parse(ReadAll(
        dir() / "sequences" / "00" / "agents" /
        (std::string(6 - std::to_string(frame).size(), '0') + std::to_string(frame) + ".json")));
    for (const auto& a : j["agents"]) {
      const Eigen::Vector3d local(a["center"][0], a["center"][1], a["center"][2]);
      out[a["id"].get<int>()] = seq.poses()[frame] * local;
    }
    return out;
  };
  const auto first = world_positions(0);
  const auto last = world_positions(10);
  ASSERT_FALSE(first.empty());
  int moved = 0;
  for (const auto& [id, p] : first) {
    if ((last.at(id) - p).norm() > 1.0) ++moved;
  }
  EXPECT_GT(moved, static_cast<int>(first.size()) / 3);
}

TEST_F(SimulatorTest, RollingShutterBendsTheSweepOfAMovingSensor) {
  SimulationConfig c = SmallConfig("static", 9, 1);
  c.lidar.range_noise_m = 0.0f;
  c.lidar.dropout = 0.0f;
  c.warmup_s = 4.0;
  ASSERT_TRUE(SimulateSequence(c, dir() / "still").ok());
  c.lidar.rolling_shutter = true;
  ASSERT_TRUE(SimulateSequence(c, dir() / "rolling").ok());
  const PointCloud still = *ReadKittiScan(dir() / "still" / "velodyne" / "000000.bin");
  const PointCloud rolling = *ReadKittiScan(dir() / "rolling" / "velodyne" / "000000.bin");
  ASSERT_NEAR(static_cast<double>(rolling.size()), static_cast<double>(still.size()),
              0.02 * still.size());
  // The sweep starts and ends half a period away from the scan's pose, so firings away from
  // the middle of the sweep see the world from elsewhere.
  const double moved = ChamferDistance(rolling.points, still.points)->distance;
  EXPECT_GT(moved, 1e-4);
}

TEST(Town, RoadGraphIsConnectedWithoutDeadEnds) {
  for (const std::string& preset : TownPresetNames()) {
    const Town town = GenerateTown(*TownPreset(preset), 11);
    ASSERT_GE(town.nodes().size(), 4u) << preset;
    for (const RoadNode& n : town.nodes()) EXPECT_GE(n.edges.size(), 2u) << preset;
    EXPECT_GT(town.mesh().triangle_count(), 10000u) << preset;
    EXPECT_EQ(town.mesh().materials.size(), town.mesh().triangle_count());
  }
}

TEST(Town, TerrainSlopeStaysGentle) {
  const Town town = GenerateTown(*TownPreset("town"), 4);
  for (float x = -300; x <= 300; x += 17) {
    for (float y = -300; y <= 300; y += 13) {
      EXPECT_LE(town.terrain().Gradient(x, y).norm(), town.config().max_slope + 1e-5f);
    }
  }
}

TEST(Traffic, EgoDrivesOnRoadsWithinItsSpeedRange) {
  const Town town = GenerateTown(*TownPreset("town"), 6);
  Traffic traffic(town, 6);
  double distance = 0;
  Eigen::Vector3d last = traffic.EgoPose().translation();
  float top = 0;
  for (int i = 0; i < 1200; ++i) {  // one minute
    traffic.Step(0.05f);
    const Eigen::Vector3d now = traffic.EgoPose().translation();
    distance += (now - last).norm();
    last = now;
    top = std::max(top, traffic.ego_speed());
    ASSERT_LE(traffic.ego_speed(), town.config().ego_speed_max_mps + 1e-3f);
    float nearest = 1e9f;
    for (const RoadEdge& e : town.edges())
      nearest = std::min(nearest, e.centerline.Distance(now.head<2>().cast<float>()));
    for (const RoadNode& n : town.nodes())
      nearest = std::min(nearest, (n.position - now.head<2>().cast<float>()).norm());
    ASSERT_LT(nearest, town.road_half_width() + 1.0f) << "off the road at step " << i;
  }
  EXPECT_GT(distance, 150.0);
  EXPECT_GT(top, 5.0f);
}

// The share of 1-second windows (10 frames at 10 Hz) over two minutes of a preset's ego drive
// that carry `label` (lidarcast/geometry/driving_regime.h).
double RegimeShare(const std::string& preset, uint64_t seed, const std::string& label) {
  const Town town = GenerateTown(*TownPreset(preset), seed);
  Traffic traffic(town, seed);
  std::vector<Pose> poses;
  for (int i = 0; i < 1200; ++i) {
    traffic.Step(0.1f);
    poses.push_back(traffic.EgoPose());
  }
  int with = 0, windows = 0;
  for (size_t first = 0; first + 10 <= poses.size(); first += 5, ++windows) {
    std::vector<Pose> motions;
    for (size_t j = first; j + 1 < first + 10; ++j)
      motions.push_back(poses[j].inverse() * poses[j + 1]);
    const std::vector<std::string> labels = ClassifyDrivingRegime(motions, 0.1).Labels();
    with += std::find(labels.begin(), labels.end(), label) != labels.end();
  }
  return static_cast<double>(with) / windows;
}

TEST(Traffic, StopAndGoAndTurnsPresetsGiveTheirRegimes) {
  for (uint64_t seed : {1, 2}) {
    const double town_standing = RegimeShare("town", seed, "standing");
    const double standing = RegimeShare("stop-and-go", seed, "standing");
    EXPECT_GT(standing, 0.2) << seed;
    EXPECT_GT(standing, town_standing) << seed;
    EXPECT_GT(RegimeShare("stop-and-go", seed, "braking"), 0.05) << seed;
    const double town_turning = RegimeShare("town", seed, "turning");
    const double turning = RegimeShare("turns", seed, "turning");
    EXPECT_GT(turning, 0.3) << seed;
    EXPECT_GT(turning, town_turning) << seed;
  }
}

TEST(Polyline, ArcLengthOffsetAndSlice) {
  const Polyline line({{0, 0}, {10, 0}, {10, 10}});
  EXPECT_FLOAT_EQ(line.length(), 20.0f);
  EXPECT_TRUE(line.At(15).isApprox(Eigen::Vector2f(10, 5)));
  EXPECT_TRUE(line.Direction(12).isApprox(Eigen::Vector2f(0, 1)));
  EXPECT_NEAR(line.Offset(2.0f).At(0).y(), -2.0f, 1e-5);  // right of +x is -y
  EXPECT_NEAR(line.Slice(5, 15).length(), 10.0f, 1e-4);
  EXPECT_NEAR(line.Distance({5, 3}), 3.0f, 1e-5);
  EXPECT_TRUE(line.Reversed().At(0).isApprox(Eigen::Vector2f(10, 10)));
}

}  // namespace
}  // namespace lidarcast::sim
