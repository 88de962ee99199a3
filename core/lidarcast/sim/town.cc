#include "lidarcast/sim/town.h"

#include <algorithm>
#include <cmath>
#include <queue>

#include "lidarcast/base/random.h"
#include "lidarcast/sim/prototypes.h"

namespace lidarcast::sim {
namespace {

constexpr float kSampleStep = 2.0f;  // metres between centre-line samples
constexpr float kPi = static_cast<float>(M_PI);

Eigen::Vector2f RightOf(const Eigen::Vector2f& d) { return {d.y(), -d.x()}; }

Eigen::Isometry3f GroundPose(const Terrain& terrain, const Eigen::Vector2f& xy, float yaw,
                             float lift = 0.0f) {
  Eigen::Isometry3f pose = Eigen::Isometry3f::Identity();
  pose.translation() = Eigen::Vector3f(xy.x(), xy.y(), terrain.Height(xy.x(), xy.y()) + lift);
  pose.rotate(Eigen::AngleAxisf(yaw, Eigen::Vector3f::UnitZ()));
  return pose;
}

float Yaw(const Eigen::Vector2f& d) { return std::atan2(d.y(), d.x()); }

// Builds the graph: a jittered grid, then links dropped while everything stays connected.
void BuildRoadGraph(const TownConfig& c, Rng& rng, std::vector<RoadNode>* nodes,
                    std::vector<std::pair<int, int>>* links) {
  const int n = std::max(2, static_cast<int>(std::lround(c.extent_m / c.block_m)));
  const float origin = -0.5f * c.block_m * (n - 1);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      RoadNode node;
      node.position =
          Eigen::Vector2f(origin + i * c.block_m + rng.Uniform(-1, 1) * c.block_jitter_m,
                          origin + j * c.block_m + rng.Uniform(-1, 1) * c.block_jitter_m);
      nodes->push_back(node);
    }
  }
  std::vector<std::pair<int, int>> all;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      if (i + 1 < n) all.emplace_back(i * n + j, (i + 1) * n + j);
      if (j + 1 < n) all.emplace_back(i * n + j, i * n + j + 1);
    }
  }
  std::vector<int> degree(nodes->size(), 0);
  for (const auto& [a, b] : all) ++degree[a], ++degree[b];
  std::vector<bool> keep(all.size(), true);
  auto connected = [&] {
    std::vector<std::vector<int>> adj(nodes->size());
    for (size_t e = 0; e < all.size(); ++e) {
      if (!keep[e]) continue;
      adj[all[e].first].push_back(all[e].second);
      adj[all[e].second].push_back(all[e].first);
    }
    std::vector<bool> seen(nodes->size(), false);
    std::queue<int> q;
    q.push(0);
    seen[0] = true;
    size_t count = 1;
    while (!q.empty()) {
      const int u = q.front();
      q.pop();
      for (int v : adj[u]) {
        if (!seen[v]) seen[v] = true, ++count, q.push(v);
      }
    }
    return count == nodes->size();
  };
  const int drops = static_cast<int>(c.link_drop * all.size());
  for (int attempt = 0, dropped = 0; attempt < 4 * drops && dropped < drops; ++attempt) {
    const int e = rng.Int(static_cast<int>(all.size()));
    const auto [a, b] = all[e];
    // Every junction keeps two links, so a vehicle never meets a dead end.
    if (!keep[e] || degree[a] <= 2 || degree[b] <= 2) continue;
    keep[e] = false;
    if (!connected()) {
      keep[e] = true;
      continue;
    }
    --degree[a], --degree[b], ++dropped;
  }
  for (size_t e = 0; e < all.size(); ++e) {
    if (keep[e]) links->push_back(all[e]);
  }
}

Polyline Centerline(const Eigen::Vector2f& a, const Eigen::Vector2f& b, bool curved, Rng& rng) {
  const float len = (b - a).norm();
  const int n = std::max(2, static_cast<int>(std::ceil(len / kSampleStep)));
  const Eigen::Vector2f mid = 0.5f * (a + b);
  const Eigen::Vector2f bend =
      curved ? Eigen::Vector2f(
                   RightOf((b - a).normalized()) *
                   static_cast<float>(rng.Uniform(0.1, 0.22) * len * (rng.Bernoulli(0.5) ? 1 : -1)))
             : Eigen::Vector2f::Zero();
  const Eigen::Vector2f control = mid + 2.0f * bend;  // the curve passes `bend` off the chord
  std::vector<Eigen::Vector2f> pts;
  for (int i = 0; i <= n; ++i) {
    const float t = static_cast<float>(i) / n;
    pts.push_back((1 - t) * (1 - t) * a + 2 * (1 - t) * t * control + t * t * b);
  }
  return Polyline(std::move(pts));
}

// A strip along `path` between lateral offsets [inner, outer] (right of the path), at terrain
// height plus lift.
void AddStrip(const Town& town, const Polyline& path, float inner, float outer, float lift,
              Material m, TriangleMesh* mesh) {
  const std::vector<Eigen::Vector2f> pts = path.Resample(kSampleStep);
  const Polyline resampled(pts);
  const Polyline in = resampled.Offset(inner);
  const Polyline out = resampled.Offset(outer);
  const Terrain& t = town.terrain();
  auto lifted = [&](const Eigen::Vector2f& p) {
    return Eigen::Vector3f(p.x(), p.y(), t.Height(p.x(), p.y()) + lift);
  };
  for (size_t i = 0; i + 1 < pts.size(); ++i) {
    mesh->AddQuad(lifted(in.points()[i]), lifted(out.points()[i]), lifted(out.points()[i + 1]),
                  lifted(in.points()[i + 1]), m);
  }
}

// A vertical face along `path` at lateral offset `at`, from lift_low to lift_high.
void AddCurbFace(const Town& town, const Polyline& path, float at, float lift_low, float lift_high,
                 Material m, TriangleMesh* mesh) {
  const std::vector<Eigen::Vector2f> pts = Polyline(path.Resample(kSampleStep)).Offset(at).points();
  const Terrain& t = town.terrain();
  for (size_t i = 0; i + 1 < pts.size(); ++i) {
    const float h0 = t.Height(pts[i].x(), pts[i].y());
    const float h1 = t.Height(pts[i + 1].x(), pts[i + 1].y());
    mesh->AddQuad({pts[i].x(), pts[i].y(), h0 + lift_low},
                  {pts[i + 1].x(), pts[i + 1].y(), h1 + lift_low},
                  {pts[i + 1].x(), pts[i + 1].y(), h1 + lift_high},
                  {pts[i].x(), pts[i].y(), h0 + lift_high}, m);
  }
}

void AddGround(const Town& town, TriangleMesh* mesh) {
  const TownConfig& c = town.config();
  const float half = 0.5f * c.extent_m + 80.0f;
  const float cell = std::max(4.0f, c.extent_m / 150.0f);
  const int n = static_cast<int>(std::ceil(2 * half / cell));
  const Terrain& t = town.terrain();
  auto v = [&](int i, int j) {
    const float x = -half + i * cell;
    const float y = -half + j * cell;
    return Eigen::Vector3f(x, y, t.Height(x, y) - 0.05f);
  };
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j)
      mesh->AddQuad(v(i, j), v(i + 1, j), v(i + 1, j + 1), v(i, j + 1), Material::kGrass);
  }
}

void AddJunctions(const Town& town, TriangleMesh* mesh) {
  const Terrain& t = town.terrain();
  const float r = town.junction_radius();
  for (const RoadNode& node : town.nodes()) {
    const Eigen::Vector2f c = node.position;
    const Eigen::Vector3f centre(c.x(), c.y(), t.Height(c.x(), c.y()));
    constexpr int kSides = 16;
    for (int k = 0; k < kSides; ++k) {
      const float a0 = 2 * kPi * k / kSides;
      const float a1 = 2 * kPi * (k + 1) / kSides;
      const Eigen::Vector2f p0 = c + r * Eigen::Vector2f(std::cos(a0), std::sin(a0));
      const Eigen::Vector2f p1 = c + r * Eigen::Vector2f(std::cos(a1), std::sin(a1));
      mesh->AddTriangle(centre, {p0.x(), p0.y(), t.Height(p0.x(), p0.y())},
                        {p1.x(), p1.y(), t.Height(p1.x(), p1.y())}, Material::kAsphalt);
    }
  }
}

void AddLaneMarkings(const Town& town, const Polyline& centre, TriangleMesh* mesh) {
  const TownConfig& c = town.config();
  const float cut = town.junction_radius();
  for (int k = 0; k < c.lanes_per_direction; ++k) {
    // The centre line (k = 0) and, between lanes of one direction, dashed separators on both sides.
    for (float side : {1.0f, -1.0f}) {
      if (k == 0 && side < 0) continue;
      const float offset = side * k * c.lane_width_m;
      for (float s = cut; s + 3.0f < centre.length() - cut; s += 9.0f) {
        AddStrip(town, centre.Slice(s, s + 3.0f), offset - 0.08f, offset + 0.08f, 0.01f,
                 Material::kLaneMarking, mesh);
      }
    }
  }
}

struct Footprint {
  Eigen::Vector2f centre;
  float radius;
};

// Whether a rectangle (centre, unit direction of its width, width, depth) keeps clear of other
// footprints, of every road and sidewalk (road_clearance from the centre lines) and junction.
bool Clear(const Town& town, const std::vector<Footprint>& taken, const Eigen::Vector2f& centre,
           const Eigen::Vector2f& dir, float width, float depth, float road_clearance) {
  const float radius = 0.5f * std::hypot(width, depth);
  for (const Footprint& f : taken) {
    if ((f.centre - centre).norm() < f.radius + radius + 0.5f) return false;
  }
  const Eigen::Vector2f side = RightOf(dir);
  std::vector<Eigen::Vector2f> probes = {centre};
  for (float u : {-0.5f, 0.0f, 0.5f}) {
    for (float v : {-0.5f, 0.0f, 0.5f})
      probes.push_back(centre + u * width * dir + v * depth * side);
  }
  for (const RoadEdge& e : town.edges()) {
    if (e.centerline.Distance(centre) > road_clearance + radius + 1.0f) continue;
    for (const Eigen::Vector2f& p : probes) {
      if (e.centerline.Distance(p) < road_clearance) return false;
    }
  }
  for (const RoadNode& n : town.nodes()) {
    if ((n.position - centre).norm() < town.junction_radius() + 3.0f + radius) return false;
  }
  return true;
}

// Buildings, fences and walls along one side of an edge.
void AddLots(const Town& town, const Polyline& side_path, Rng& rng, std::vector<Footprint>* taken,
             TriangleMesh* mesh) {
  const TownConfig& c = town.config();
  const float front = town.road_half_width() + c.sidewalk_width_m;
  const float start = town.junction_radius() + c.sidewalk_width_m + 2.0f;
  for (float s = start; s < side_path.length() - start;) {
    const float width = static_cast<float>(rng.Uniform(8, 24));
    const float depth = static_cast<float>(rng.Uniform(8, 20));
    const float setback = static_cast<float>(rng.Uniform(0.5, c.building_setback_max_m));
    const float gap = static_cast<float>(rng.Uniform(0.0, 8.0));
    const Eigen::Vector2f dir = side_path.Direction(s + width / 2);
    const Eigen::Vector2f centre =
        side_path.At(s + width / 2) + RightOf(dir) * (front + setback + depth / 2);
    const float radius = 0.5f * std::hypot(width, depth);
    if (rng.Bernoulli(c.building_density) &&
        Clear(town, *taken, centre, dir, width, depth, front)) {
      const float height =
          static_cast<float>(rng.Uniform(c.building_height_min_m, c.building_height_max_m));
      const Material facade = rng.Bernoulli(0.2) ? Material::kGlass : Material::kFacade;
      mesh->Append(Box({width, depth, height + 1.0f},
                       GroundPose(town.terrain(), centre, Yaw(dir), -1.0f), facade));
      if (height > 10.0f && rng.Bernoulli(0.4)) {  // a set-back top storey
        mesh->Append(Box({0.6f * width, 0.6f * depth, 3.5f},
                         GroundPose(town.terrain(), centre, Yaw(dir), height - 0.5f),
                         Material::kConcrete));
      }
      taken->push_back({centre, radius});
    }
    if (gap > 2.0f && rng.Bernoulli(c.fence_probability)) {
      const bool wall = rng.Bernoulli(0.4);
      const Eigen::Vector2f at = side_path.At(s + width + gap / 2) +
                                 RightOf(side_path.Direction(s + width + gap / 2)) * (front + 0.4f);
      const Eigen::Vector3f size(
          gap, wall ? 0.3f : 0.06f,
          static_cast<float>(wall ? rng.Uniform(1.5, 2.5) : rng.Uniform(1.0, 1.8)));
      if (Clear(town, {}, at, side_path.Direction(s + width), gap, 0.3f, front)) {
        mesh->Append(Box(size,
                         GroundPose(town.terrain(), at, Yaw(side_path.Direction(s + width)), -0.1f),
                         wall ? Material::kConcrete : Material::kWood));
      }
    }
    s += width + gap;
  }
}

bool NearJunction(const Town& town, const Eigen::Vector2f& p, float margin) {
  for (const RoadNode& n : town.nodes()) {
    if ((n.position - p).norm() < town.junction_radius() + margin) return true;
  }
  return false;
}

// Trees and poles on the sidewalk, parked cars on the parking strip, guard rails.
void AddRoadside(const Town& town, const Polyline& side_path, Rng& rng, TriangleMesh* mesh) {
  const TownConfig& c = town.config();
  const float half = town.road_half_width();
  const float start = town.junction_radius() + c.sidewalk_width_m + 1.0f;
  const float end = side_path.length() - start;
  auto place = [&](float per_100m, float min_gap, auto add) {
    if (per_100m <= 0.0f) return;
    const double mean_gap = 100.0 / per_100m;
    for (float s = start + static_cast<float>(rng.Uniform(0, mean_gap)); s < end;
         s +=
         static_cast<float>(std::max<double>(min_gap, -mean_gap * std::log(1.0 - rng.Uniform())))) {
      add(s);
    }
  };
  place(c.trees_per_100m, 4.0f, [&](float s) {
    const Eigen::Vector2f p = side_path.At(s) + RightOf(side_path.Direction(s)) *
                                                    (half + 0.3f * c.sidewalk_width_m + 0.8f);
    const float trunk = static_cast<float>(rng.Uniform(1.8, 3.2));
    const float crown = static_cast<float>(rng.Uniform(1.4, 3.0));
    mesh->Append(Cylinder(static_cast<float>(rng.Uniform(0.12, 0.25)), trunk + 0.5f, 6,
                          GroundPose(town.terrain(), p, 0.0f, -0.2f), Material::kWood));
    const float ground = town.terrain().Height(p.x(), p.y());
    mesh->Append(Blob({p.x(), p.y(), ground + trunk + 0.7f * crown}, crown,
                      static_cast<float>(rng.Uniform(0.8, 1.3)), Material::kFoliage));
  });
  place(c.poles_per_100m, 10.0f, [&](float s) {
    const Eigen::Vector2f dir = side_path.Direction(s);
    const Eigen::Vector2f p = side_path.At(s) + RightOf(dir) * (half + 0.4f);
    const float height = static_cast<float>(rng.Uniform(6.0, 9.0));
    mesh->Append(
        Cylinder(0.1f, height, 6, GroundPose(town.terrain(), p, 0.0f, -0.2f), Material::kMetal));
    mesh->Append(Box({0.2f, 1.8f, 0.15f},
                     GroundPose(town.terrain(), p - RightOf(dir) * 0.9f, Yaw(dir), height - 0.3f),
                     Material::kMetal));
  });
  if (c.parking_width_m > 0.0f) {
    place(c.parked_cars_per_100m, 6.0f, [&](float s) {
      const Eigen::Vector2f dir = side_path.Direction(s);
      const Eigen::Vector2f p = side_path.At(s) + RightOf(dir) * (half - 0.5f * c.parking_width_m);
      TriangleMesh car = AgentMesh(rng.Bernoulli(0.2) ? AgentKind::kVan : AgentKind::kCar);
      car.Transform(GroundPose(town.terrain(), p, Yaw(dir)));
      mesh->Append(car);
    });
  }
  if (c.guard_rails) {
    const Polyline rail = Polyline(side_path.Resample(4.0f)).Offset(half + 0.6f);
    for (size_t i = 0; i + 1 < rail.points().size(); ++i) {
      const Eigen::Vector2f a = rail.points()[i];
      const Eigen::Vector2f b = rail.points()[i + 1];
      const Eigen::Vector2f mid = 0.5f * (a + b);
      if (NearJunction(town, mid, 4.0f)) continue;
      mesh->Append(Box({(b - a).norm(), 0.1f, 0.35f},
                       GroundPose(town.terrain(), mid, Yaw(b - a), 0.45f), Material::kMetal));
    }
  }
}

}  // namespace

Terrain::Terrain(float max_slope, uint64_t seed) {
  Rng rng(seed);
  const float wavelengths[3] = {380.0f, 520.0f, 700.0f};
  for (float wl : wavelengths) {
    const float angle = static_cast<float>(rng.Uniform(0, 2 * M_PI));
    const float k = 2 * kPi / wl;
    // Each of the three waves may contribute a third of the steepest gradient.
    waves_.push_back({max_slope / (3 * k), k * std::cos(angle), k * std::sin(angle),
                      static_cast<float>(rng.Uniform(0, 2 * M_PI))});
  }
}

float Terrain::Height(float x, float y) const {
  float h = 0.0f;
  for (const Wave& w : waves_) h += w.amplitude * std::sin(w.kx * x + w.ky * y + w.phase);
  return h;
}

Eigen::Vector2f Terrain::Gradient(float x, float y) const {
  Eigen::Vector2f g = Eigen::Vector2f::Zero();
  for (const Wave& w : waves_) {
    g += w.amplitude * std::cos(w.kx * x + w.ky * y + w.phase) * Eigen::Vector2f(w.kx, w.ky);
  }
  return g;
}

float Town::road_half_width() const {
  return config_.lanes_per_direction * config_.lane_width_m + config_.parking_width_m;
}

float Town::junction_radius() const { return road_half_width() + 1.0f; }

int Town::OtherEnd(int edge, int node) const {
  return edges_[edge].a == node ? edges_[edge].b : edges_[edge].a;
}

Polyline Town::LanePath(int edge, int from_node, float right) const {
  const RoadEdge& e = edges_[edge];
  const Polyline oriented = e.a == from_node ? e.centerline : e.centerline.Reversed();
  const float cut = junction_radius() + 1.0f;
  return oriented.Offset(right).Slice(cut, oriented.length() - cut);
}

Polyline Town::DrivingLane(int edge, int from_node, int lane) const {
  return LanePath(edge, from_node, (lane + 0.5f) * config_.lane_width_m);
}

Polyline Town::SidewalkPath(int edge, int from_node) const {
  return LanePath(edge, from_node, road_half_width() + 0.5f * config_.sidewalk_width_m);
}

Town GenerateTown(const TownConfig& config, uint64_t seed) {
  Town town;
  town.config_ = config;
  Rng rng(HashSeed(seed, 0x70776eull));
  town.terrain_ = Terrain(config.max_slope, rng.Next());
  std::vector<std::pair<int, int>> links;
  BuildRoadGraph(config, rng, &town.nodes_, &links);
  for (const auto& [a, b] : links) {
    RoadEdge edge;
    edge.a = a;
    edge.b = b;
    edge.centerline = Centerline(town.nodes_[a].position, town.nodes_[b].position,
                                 rng.Bernoulli(config.curve_fraction), rng);
    town.nodes_[a].edges.push_back(static_cast<int>(town.edges_.size()));
    town.nodes_[b].edges.push_back(static_cast<int>(town.edges_.size()));
    town.edges_.push_back(std::move(edge));
  }

  TriangleMesh& mesh = town.mesh_;
  AddGround(town, &mesh);
  AddJunctions(town, &mesh);
  const float half = town.road_half_width();
  std::vector<Footprint> taken;
  for (const RoadEdge& e : town.edges_) {
    AddStrip(town, e.centerline, -half, half, 0.0f, Material::kAsphalt, &mesh);
    AddLaneMarkings(town, e.centerline, &mesh);
    for (const Polyline& side : {e.centerline, e.centerline.Reversed()}) {
      const float cut = town.junction_radius() + config.sidewalk_width_m;
      const Polyline walk = side.Slice(cut, side.length() - cut);
      AddStrip(town, walk, half, half + config.sidewalk_width_m, config.curb_height_m,
               Material::kConcrete, &mesh);
      AddCurbFace(town, walk, half, -0.02f, config.curb_height_m, Material::kConcrete, &mesh);
      AddLots(town, side, rng, &taken, &mesh);
      AddRoadside(town, side, rng, &mesh);
    }
  }
  return town;
}

}  // namespace lidarcast::sim
