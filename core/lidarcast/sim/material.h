// Surface materials of the simulated world: each has a LiDAR reflectivity in [0, 1].
#pragma once

#include <cstdint>

namespace lidarcast::sim {

enum class Material : uint8_t {
  kAsphalt,
  kLaneMarking,
  kConcrete,  // sidewalks, curbs, walls
  kGrass,
  kFacade,
  kGlass,
  kWood,  // fences, tree trunks
  kFoliage,
  kMetal,  // poles, guard rails
  kCarPaint,
  kTire,
  kClothing,
  kCount
};

// Diffuse reflectivity at 905 nm, roughly as published for these surfaces.
float Reflectivity(Material material);

}  // namespace lidarcast::sim
