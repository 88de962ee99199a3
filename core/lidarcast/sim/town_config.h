// Parameters of a procedural town and of its traffic, with the presets of lidarcast-sim.
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace lidarcast::sim {

struct TownConfig {
  std::string preset = "town";
  // Road network: a jittered grid of junctions, some links removed, some bent into curves.
  float extent_m = 500.0f;
  float block_m = 90.0f;
  float block_jitter_m = 12.0f;
  float link_drop = 0.2f;
  float curve_fraction = 0.3f;
  int lanes_per_direction = 1;
  float lane_width_m = 3.5f;
  float parking_width_m = 2.2f;  // strip on each side for parked cars (0: none)
  float sidewalk_width_m = 3.0f;
  float curb_height_m = 0.15f;
  float max_slope = 0.03f;  // steepest gradient of the terrain
  // Roadside: density in [0, 1] of lots with buildings, items per 100 m of road side otherwise.
  float building_density = 0.85f;
  float building_height_min_m = 6.0f;
  float building_height_max_m = 24.0f;
  float building_setback_max_m = 4.0f;
  float trees_per_100m = 5.0f;
  float poles_per_100m = 3.0f;
  float parked_cars_per_100m = 6.0f;
  float fence_probability = 0.4f;  // a gap between buildings gets a fence or wall
  bool guard_rails = false;
  // Traffic.
  int cars = 24;
  int cyclists = 4;
  int pedestrians = 16;
  float car_speed_min_mps = 5.0f;
  float car_speed_max_mps = 13.0f;
  float ego_speed_max_mps = 15.0f;
  float ego_stop_probability = 0.3f;  // chance to stop at a junction
  float stop_min_s = 1.0f;            // how long a vehicle that stops at a junction waits
  float stop_max_s = 4.0f;
  // Chance that another car or van stops at a junction (a queue forms behind it).
  float car_stop_probability = 0.0f;
  // Chance that the ego vehicle turns at a junction where it can (else it picks any way on).
  float ego_turn_probability = -1.0f;  // < 0: every way alike
};

// "town" (default), "highway", "suburb", "static" (a town with no moving agents), "stop-and-go"
// (short blocks, dense slow traffic; the ego vehicle and others stop at most junctions and wait,
// queues form), "turns" (short, curved blocks; the ego vehicle turns wherever it can).
absl::StatusOr<TownConfig> TownPreset(absl::string_view name);
std::vector<std::string> TownPresetNames();

}  // namespace lidarcast::sim
