// A procedural town: terrain, a road network with lanes and sidewalks, and the static triangle
// mesh of everything that does not move (roads, curbs, buildings, walls, fences, poles, trees,
// parked cars). Deterministic in its seed.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "lidarcast/sim/mesh.h"
#include "lidarcast/sim/polyline.h"
#include "lidarcast/sim/town_config.h"

namespace lidarcast::sim {

// Gentle hills: a sum of long sinusoids whose gradient never exceeds the configured slope.
class Terrain {
 public:
  Terrain() = default;
  Terrain(float max_slope, uint64_t seed);
  float Height(float x, float y) const;
  Eigen::Vector2f Gradient(float x, float y) const;

 private:
  struct Wave {
    float amplitude, kx, ky, phase;
  };
  std::vector<Wave> waves_;
};

struct RoadNode {
  Eigen::Vector2f position;
  std::vector<int> edges;
};

struct RoadEdge {
  int a = 0;
  int b = 0;
  Polyline centerline;  // from node a to node b
};

class Town {
 public:
  const TownConfig& config() const { return config_; }
  const Terrain& terrain() const { return terrain_; }
  const std::vector<RoadNode>& nodes() const { return nodes_; }
  const std::vector<RoadEdge>& edges() const { return edges_; }
  const TriangleMesh& mesh() const { return mesh_; }

  // Half the width of the carriageway: lanes of one direction plus the parking strip.
  float road_half_width() const;
  // Radius of the paved area of a junction around its node.
  float junction_radius() const;
  int OtherEnd(int edge, int node) const;
  // The path along `edge` leaving `from_node`, `right` metres right of the centre line, with its
  // ends cut back from the junctions.
  Polyline LanePath(int edge, int from_node, float right) const;
  // Right-hand lane k (0: next to the centre line) of `edge` leaving `from_node`.
  Polyline DrivingLane(int edge, int from_node, int lane) const;
  Polyline SidewalkPath(int edge, int from_node) const;

 private:
  friend Town GenerateTown(const TownConfig& config, uint64_t seed);
  TownConfig config_;
  Terrain terrain_;
  std::vector<RoadNode> nodes_;
  std::vector<RoadEdge> edges_;
  TriangleMesh mesh_;
};

Town GenerateTown(const TownConfig& config, uint64_t seed);

}  // namespace lidarcast::sim
