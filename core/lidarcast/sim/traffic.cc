#include "lidarcast/sim/traffic.h"

#include <algorithm>
#include <cmath>

#include "lidarcast/base/random.h"

namespace lidarcast::sim {
namespace {

constexpr float kComfortBrake = 2.5f;
constexpr float kLookahead = 80.0f;  // metres of route kept ahead of every vehicle

bool IsVehicle(AgentKind k) { return k != AgentKind::kPedestrian; }

float TurnAngle(const Eigen::Vector2f& a, const Eigen::Vector2f& b) {
  return std::acos(std::clamp(a.dot(b), -1.0f, 1.0f));
}

}  // namespace

Traffic::Traffic(const Town& town, uint64_t seed) : town_(&town), rng_(HashSeed(seed, 0x7472aull)) {
  const TownConfig& c = town.config();
  Spawn(AgentKind::kCar, /*ego=*/true, rng_);
  for (int i = 0; i < c.cars; ++i)
    Spawn(rng_.Bernoulli(0.2) ? AgentKind::kVan : AgentKind::kCar, false, rng_);
  for (int i = 0; i < c.cyclists; ++i) Spawn(AgentKind::kCyclist, false, rng_);
  for (int i = 0; i < c.pedestrians; ++i) Spawn(AgentKind::kPedestrian, false, rng_);
}

void Traffic::Spawn(AgentKind kind, bool ego, Rng& rng) {
  const TownConfig& c = town_->config();
  for (int attempt = 0; attempt < 60; ++attempt) {
    Mover m;
    m.kind = kind;
    m.ego = ego;
    const int edge = rng.Int(static_cast<int>(town_->edges().size()));
    const RoadEdge& e = town_->edges()[edge];
    const int from = rng.Bernoulli(0.5) ? e.a : e.b;
    const int lane = rng.Int(c.lanes_per_direction);
    if (kind == AgentKind::kPedestrian) {
      m.route = town_->SidewalkPath(edge, from);
      m.desired = static_cast<float>(rng.Uniform(0.8, 1.6));
      m.walk_direction = rng.Bernoulli(0.5) ? 1 : -1;
    } else {
      m.lateral = kind == AgentKind::kCyclist ? c.lanes_per_direction * c.lane_width_m - 0.8f
                                              : (lane + 0.5f) * c.lane_width_m;
      m.route = town_->LanePath(edge, from, m.lateral);
      m.desired = kind == AgentKind::kCyclist
                      ? static_cast<float>(rng.Uniform(3.0, 6.0))
                      : static_cast<float>(rng.Uniform(
                            c.car_speed_min_mps, ego ? c.ego_speed_max_mps : c.car_speed_max_mps));
      m.last_edge = edge;
      m.end_node = town_->OtherEnd(edge, from);
    }
    if (m.route.length() < 5.0f) continue;
    m.s = static_cast<float>(rng.Uniform(0.1, 0.9)) * m.route.length();
    m.speed = kind == AgentKind::kPedestrian ? m.desired : 0.5f * m.desired;
    const Eigen::Vector2f p = m.route.At(m.s);
    bool clear = true;
    for (const Mover& o : movers_) {
      if ((o.route.At(o.s) - p).norm() < (IsVehicle(kind) ? 15.0f : 2.0f)) clear = false;
    }
    if (!clear) continue;
    if (IsVehicle(kind)) ExtendRoute(m);
    movers_.push_back(std::move(m));
    return;
  }
}

void Traffic::ExtendRoute(Mover& m) {
  while (m.route.length() - m.s < kLookahead) {
    const RoadNode& node = town_->nodes()[m.end_node];
    std::vector<int> choices;
    for (int e : node.edges) {
      if (e != m.last_edge) choices.push_back(e);
    }
    if (choices.empty()) choices.push_back(m.last_edge);
    const float end = m.route.length();
    const Eigen::Vector2f d0 = m.route.Direction(end);
    const auto turn_of = [&](int edge) {
      return TurnAngle(d0, town_->LanePath(edge, m.end_node, m.lateral).Direction(0.0f));
    };
    const float turn_probability = town_->config().ego_turn_probability;
    if (m.ego && turn_probability >= 0.0f && choices.size() > 1) {
      std::vector<int> turns;
      for (int e : choices) {
        if (turn_of(e) > 0.5f) turns.push_back(e);
      }
      if (!turns.empty() && turns.size() < choices.size()) {
        if (rng_.Bernoulli(turn_probability)) {
          choices = turns;
        } else {
          std::vector<int> straight;
          for (int e : choices) {
            if (turn_of(e) <= 0.5f) straight.push_back(e);
          }
          choices = straight;
        }
      }
    }
    const int next = choices[rng_.Int(static_cast<int>(choices.size()))];
    const Polyline lane = town_->LanePath(next, m.end_node, m.lateral);
    const Eigen::Vector2f d1 = lane.Direction(0.0f);
    m.route.Extend(Connector(m.route.At(end), d0, lane.At(0.0f), d1, 1.0f));
    const float angle = TurnAngle(d0, d1);
    const float turn_speed =
        angle > 0.5f ? 4.5f + 2.0f * (1.0f - angle / static_cast<float>(M_PI)) : 1e9f;
    // The ego vehicle draws at every junction (the draws of presets without car stops stay as
    // they were); other cars and vans only where they may stop.
    const TownConfig& c = town_->config();
    const bool may_stop = m.ego || (c.car_stop_probability > 0.0f && m.kind != AgentKind::kCyclist);
    const bool stop =
        may_stop && rng_.Bernoulli(m.ego ? c.ego_stop_probability : c.car_stop_probability);
    m.junctions.push_back({end, turn_speed, stop});
    m.route.Extend(lane);
    m.last_edge = next;
    m.end_node = town_->OtherEnd(next, m.end_node);
    if (m.ego) {
      m.desired = static_cast<float>(rng_.Uniform(std::min(6.0f, town_->config().ego_speed_max_mps),
                                                  town_->config().ego_speed_max_mps));
    }
  }
}

float Traffic::TargetSpeed(const Mover& m) const {
  float target = m.desired;
  for (const Mover::Junction& j : m.junctions) {
    // Braking curve towards the turn speed, or towards a stop at the junction entry.
    const float d = std::max(0.0f, j.s - m.s - 2.0f);
    const float at_junction = j.stop ? 0.0f : j.turn_speed;
    target = std::min(target, std::sqrt(at_junction * at_junction + 2.0f * kComfortBrake * d));
  }
  return target;
}

float Traffic::Acceleration(size_t i, float target) const {
  const Mover& me = movers_[i];
  const float a_max = me.ego ? 2.0f : 1.5f;
  const Eigen::Vector2f p = me.route.At(me.s);
  const Eigen::Vector2f dir = me.route.Direction(me.s);
  const Eigen::Vector2f left(-dir.y(), dir.x());
  float gap = 1e9f;
  float leader_speed = 0.0f;
  for (size_t j = 0; j < movers_.size(); ++j) {
    const Mover& o = movers_[j];
    if (j == i || !IsVehicle(o.kind)) continue;
    const Eigen::Vector2f rel = o.route.At(o.s) - p;
    const float x = rel.dot(dir);
    if (x <= 0.0f || x > 60.0f || std::abs(rel.dot(left)) > 1.6f) continue;
    if (o.route.Direction(o.s).dot(dir) < 0.3f) continue;
    const float g = x - 0.5f * (AgentSize(me.kind).x() + AgentSize(o.kind).x());
    if (g < gap) gap = g, leader_speed = o.speed;
  }
  const float v = me.speed;
  float a = a_max * (1.0f - std::pow(v / std::max(0.1f, target), 4.0f));
  if (target < 0.1f) a = -kComfortBrake;
  if (gap < 1e8f) {
    const float desired_gap =
        2.0f + v * 1.2f + v * (v - leader_speed) / (2.0f * std::sqrt(a_max * kComfortBrake));
    const float ratio = std::max(0.0f, desired_gap) / std::max(0.1f, gap);
    a -= a_max * ratio * ratio;
  }
  return std::clamp(a, -8.0f, a_max);
}

void Traffic::Step(float dt) {
  std::vector<float> accel(movers_.size(), 0.0f);
  for (size_t i = 0; i < movers_.size(); ++i) {
    const Mover& m = movers_[i];
    if (IsVehicle(m.kind) && m.stop_timer <= 0.0f) accel[i] = Acceleration(i, TargetSpeed(m));
  }
  for (size_t i = 0; i < movers_.size(); ++i) {
    Mover& m = movers_[i];
    if (m.kind == AgentKind::kPedestrian) {
      m.s += m.walk_direction * m.desired * dt;
      if (m.s < 0.0f || m.s > m.route.length()) {
        m.walk_direction = -m.walk_direction;
        m.s = std::clamp(m.s, 0.0f, m.route.length());
      }
      continue;
    }
    if (m.stop_timer > 0.0f) {
      m.stop_timer -= dt;
      if (m.stop_timer <= 0.0f && !m.junctions.empty()) m.junctions.front().stop = false;
      continue;
    }
    m.speed = std::max(0.0f, m.speed + accel[i] * dt);
    m.s += m.speed * dt;
    if (!m.junctions.empty()) {
      Mover::Junction& next = m.junctions.front();
      if (next.stop && next.s - m.s < 3.0f && m.speed < 0.3f) {
        m.speed = 0.0f;
        m.stop_timer = static_cast<float>(
            rng_.Uniform(town_->config().stop_min_s, town_->config().stop_max_s));
      }
      if (m.s > next.s + 5.0f) m.junctions.pop_front();
    }
    ExtendRoute(m);
  }
  time_ += dt;
}

Eigen::Isometry3f Traffic::PoseOf(const Mover& m) const {
  const Eigen::Vector2f p = m.route.At(m.s);
  Eigen::Vector2f d = m.route.At(m.s + 1.5f) - m.route.At(m.s - 1.5f);
  if (d.norm() < 1e-4f) d = m.route.Direction(m.s);
  d.normalize();
  if (m.kind == AgentKind::kPedestrian && m.walk_direction < 0) d = -d;
  const Terrain& t = town_->terrain();
  const Eigen::Vector2f g = t.Gradient(p.x(), p.y());
  const Eigen::Vector3f up = Eigen::Vector3f(-g.x(), -g.y(), 1.0f).normalized();
  const Eigen::Vector3f forward =
      Eigen::Vector3f(d.x(), d.y(), g.dot(d)).normalized();  // along the slope
  const Eigen::Vector3f left = up.cross(forward).normalized();
  Eigen::Isometry3f pose = Eigen::Isometry3f::Identity();
  pose.linear().col(0) = forward;
  pose.linear().col(1) = left;
  pose.linear().col(2) = forward.cross(left);
  float lift = 0.0f;
  if (m.kind == AgentKind::kPedestrian) lift = town_->config().curb_height_m;
  pose.translation() = Eigen::Vector3f(p.x(), p.y(), t.Height(p.x(), p.y()) + lift);
  return pose;
}

AgentState Traffic::StateOf(size_t i) const {
  const Mover& m = movers_[i];
  AgentState state;
  state.id = static_cast<int>(i);
  state.kind = m.kind;
  state.pose = PoseOf(m);
  const float speed = m.kind == AgentKind::kPedestrian ? m.desired : m.speed;
  state.velocity = state.pose.linear().col(0) * speed;
  return state;
}

Eigen::Isometry3d Traffic::EgoPose() const {
  Eigen::Isometry3d pose = PoseOf(movers_[0]).cast<double>();
  // Re-orthonormalised in double, so that poses compose and invert without drift.
  pose.linear() = Eigen::Quaterniond(pose.linear()).normalized().toRotationMatrix();
  return pose;
}

float Traffic::ego_speed() const { return movers_[0].speed; }

std::vector<AgentState> Traffic::Agents() const {
  std::vector<AgentState> agents;
  for (size_t i = 1; i < movers_.size(); ++i) agents.push_back(StateOf(i));
  return agents;
}

}  // namespace lidarcast::sim
