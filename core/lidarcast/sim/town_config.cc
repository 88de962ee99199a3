#include "lidarcast/sim/town_config.h"

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace lidarcast::sim {

absl::StatusOr<TownConfig> TownPreset(absl::string_view name) {
  TownConfig c;
  c.preset = std::string(name);
  if (name == "town") return c;
  if (name == "static") {
    c.cars = c.cyclists = c.pedestrians = 0;
    return c;
  }
  if (name == "suburb") {
    c.block_m = 120.0f;
    c.curve_fraction = 0.5f;
    c.building_density = 0.5f;
    c.building_height_min_m = 4.0f;
    c.building_height_max_m = 9.0f;
    c.building_setback_max_m = 10.0f;
    c.trees_per_100m = 12.0f;
    c.fence_probability = 0.7f;
    c.parked_cars_per_100m = 3.0f;
    c.cars = 10;
    c.cyclists = 3;
    c.pedestrians = 8;
    c.car_speed_max_mps = 11.0f;
    return c;
  }
  if (name == "highway") {
    c.extent_m = 1400.0f;
    c.block_m = 450.0f;
    c.block_jitter_m = 40.0f;
    c.link_drop = 0.0f;
    c.curve_fraction = 0.6f;
    c.lanes_per_direction = 2;
    c.parking_width_m = 0.0f;
    c.sidewalk_width_m = 2.0f;
    c.building_density = 0.08f;
    c.trees_per_100m = 6.0f;
    c.poles_per_100m = 2.0f;
    c.parked_cars_per_100m = 0.0f;
    c.fence_probability = 0.2f;
    c.guard_rails = true;
    c.cars = 30;
    c.cyclists = 0;
    c.pedestrians = 0;
    c.car_speed_min_mps = 12.0f;
    c.car_speed_max_mps = 25.0f;
    c.ego_stop_probability = 0.0f;
    return c;
  }
  if (name == "stop-and-go") {
    c.block_m = 70.0f;
    c.cars = 48;
    c.pedestrians = 40;
    c.cyclists = 6;
    c.car_speed_min_mps = 4.0f;
    c.car_speed_max_mps = 9.0f;
    c.ego_speed_max_mps = 9.0f;
    c.ego_stop_probability = 0.9f;
    c.car_stop_probability = 0.5f;
    c.stop_min_s = 3.0f;
    c.stop_max_s = 8.0f;
    return c;
  }
  if (name == "turns") {
    c.block_m = 60.0f;
    c.curve_fraction = 0.6f;
    c.ego_speed_max_mps = 10.0f;
    c.ego_stop_probability = 0.1f;
    c.ego_turn_probability = 0.9f;
    return c;
  }
  return absl::NotFoundError(absl::StrCat("unknown town preset '", name,
                                          "'; known: ", absl::StrJoin(TownPresetNames(), ", ")));
}

std::vector<std::string> TownPresetNames() {
  return {"town", "highway", "suburb", "static", "stop-and-go", "turns"};
}

}  // namespace lidarcast::sim
