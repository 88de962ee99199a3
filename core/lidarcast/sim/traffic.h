// Everything that moves in a town: the ego vehicle, cars and vans on lanes, cyclists and
// pedestrians. Vehicles follow lanes through junctions (turning or going straight), keep their
// distance to the one ahead (Intelligent Driver Model), slow down for turns, and the ego vehicle
// sometimes stops at a junction. Deterministic in its seed.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <deque>
#include <vector>

#include "lidarcast/base/random.h"
#include "lidarcast/sim/polyline.h"
#include "lidarcast/sim/prototypes.h"
#include "lidarcast/sim/town.h"

namespace lidarcast::sim {

struct AgentState {
  int id = 0;
  AgentKind kind = AgentKind::kCar;
  Eigen::Isometry3f pose = Eigen::Isometry3f::Identity();  // world; origin on the ground
  Eigen::Vector3f velocity = Eigen::Vector3f::Zero();      // world, m/s
};

class Traffic {
 public:
  Traffic(const Town& town, uint64_t seed);

  void Step(float dt);
  double time() const { return time_; }
  // The ego vehicle's frame (x forward, y left, z up) on the ground.
  Eigen::Isometry3d EgoPose() const;
  float ego_speed() const;
  // Every agent but the ego vehicle.
  std::vector<AgentState> Agents() const;

 private:
  struct Mover {
    AgentKind kind = AgentKind::kCar;
    bool ego = false;
    Polyline route;
    float s = 0.0f;
    float speed = 0.0f;
    float desired = 10.0f;
    float lateral = 0.0f;  // right of the centre line while driving
    int last_edge = 0;
    int end_node = 0;
    // Pedestrians walk back and forth along one sidewalk.
    int walk_direction = 1;
    // Junctions ahead on the route: where each begins, how fast to take it, whether to stop.
    struct Junction {
      float s;
      float turn_speed;
      bool stop;
    };
    std::deque<Junction> junctions;
    float stop_timer = 0.0f;
  };

  void Spawn(AgentKind kind, bool ego, Rng& rng);
  void ExtendRoute(Mover& m);
  float TargetSpeed(const Mover& m) const;
  float Acceleration(size_t index, float target) const;
  AgentState StateOf(size_t index) const;
  Eigen::Isometry3f PoseOf(const Mover& m) const;

  const Town* town_;
  Rng rng_;
  std::vector<Mover> movers_;  // movers_[0] is the ego vehicle
  double time_ = 0.0;
};

}  // namespace lidarcast::sim
