#include "lidarcast/geometry/nearest_point_tree.h"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstring>
#include <limits>

#include "lidarcast/base/parallel_for.h"
#include "lidarcast/base/target_clones.h"

#define LIDARCAST_SEARCH_CLONES LIDARCAST_TARGET_CLONES("arch=x86-64-v3", "default")

namespace lidarcast {
namespace {

constexpr int kLeaf = NearestPointTree::kLeafSize;
constexpr float kInf = std::numeric_limits<float>::infinity();
// Past this depth (or when a midpoint split leaves less than a sixteenth on one side) a node is
// split at its median instead, which bounds the depth whatever the cloud.
constexpr int kMidpointDepth = 40;

// A float distance is within 5 roundings (relative 2^-24 each) of the exact one, so every point
// at most `best` away by the double metric has a float distance at most best * (1 + 2e-6), and
// so has every box holding such a point. The absolute term covers underflow.
float CandidateThreshold(double best) {
  const double t = best * (1.0 + 2e-6) + 1e-30;
  return t >= static_cast<double>(FLT_MAX) ? kInf : static_cast<float>(t);
}

// The squared distance between two boxes (0 where they meet), in float.
template <typename Box>
float BoxDistance(const Box& a, const Box& b) {
  float sum = 0;
  for (int d = 0; d < 3; ++d) {
    const float gap = std::max(0.0f, std::max(a.low[d] - b.high[d], b.low[d] - a.high[d]));
    sum += gap * gap;
  }
  return sum;
}

double SquaredDistance(float qx, float qy, float qz, float px, float py, float pz) {
  return (Eigen::Vector3f(qx, qy, qz).cast<double>() - Eigen::Vector3f(px, py, pz).cast<double>())
      .squaredNorm();
}

// GCC's vector extension: 8 lanes, one AVX register or two SSE ones.
using Float8 = float __attribute__((vector_size(32)));
using Int8 = int32_t __attribute__((vector_size(32)));

// The float squared distances from (x, y, z) to kLeaf points, and the least of them.
inline float LeafDistances(float x, float y, float z, const float* rx, const float* ry,
                           const float* rz, float* dist) {
  static_assert(kLeaf % 8 == 0);
  const Float8 zero = {};
  const Float8 qx = zero + x, qy = zero + y, qz = zero + z;
  Float8 least = zero + kInf;
  for (int h = 0; h < kLeaf; h += 8) {
    Float8 px, py, pz;
    std::memcpy(&px, rx + h, sizeof(px));
    std::memcpy(&py, ry + h, sizeof(py));
    std::memcpy(&pz, rz + h, sizeof(pz));
    const Float8 dx = qx - px, dy = qy - py, dz = qz - pz;
    const Float8 d = dx * dx + dy * dy + dz * dz;
    std::memcpy(dist + h, &d, sizeof(d));
    least = d < least ? d : least;  // NaN lanes keep the least so far
  }
  float lanes[8];
  std::memcpy(lanes, &least, sizeof(lanes));
  float m = lanes[0];
  for (int i = 1; i < 8; ++i) m = std::min(m, lanes[i]);
  return m;
}

}  // namespace

struct NearestPointTree::BuildPoint {
  float p[3];
  int32_t index;
};

// Up to kLeaf query points with their box, and the best found so far for each.
struct NearestPointTree::Queries {
  int count = 0;
  float x[kLeaf], y[kLeaf], z[kLeaf];
  Box box;
  double best[kLeaf];
  float threshold[kLeaf];  // CandidateThreshold(best)
};

namespace {

template <typename Box, typename Point>
Box BoundingBox(const Point* begin, const Point* end) {
  Box box;
  for (int d = 0; d < 3; ++d) box.low[d] = box.high[d] = begin->p[d];
  for (const Point* p = begin + 1; p < end; ++p) {
    for (int d = 0; d < 3; ++d) {
      box.low[d] = std::min(box.low[d], p->p[d]);
      box.high[d] = std::max(box.high[d], p->p[d]);
    }
  }
  return box;
}

}  // namespace

NearestPointTree::NearestPointTree(const std::vector<Eigen::Vector3f>& points) {
  const uint32_t n = static_cast<uint32_t>(points.size());
  if (n == 0) return;
  // A coordinate that is not finite becomes the largest float: such a point is never nearer
  // than a finite one, and the splits keep a strict order.
  auto finite = [](float v) { return std::isfinite(v) ? v : FLT_MAX; };
  // Reused by the thread's next build: a fresh buffer of this size costs page faults each time.
  thread_local std::vector<BuildPoint> build;
  build.resize(n);
  for (uint32_t i = 0; i < n; ++i) {
    build[i] = {{finite(points[i].x()), finite(points[i].y()), finite(points[i].z())},
                static_cast<int32_t>(i)};
  }
  nodes_.reserve(2 * n / kLeaf + 1);
  leaves_.reserve(2 * n / kLeaf + 1);
  root_ = Build(build, 0, n, BoundingBox<Box>(build.data(), build.data() + n), 0);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  x_.assign(n + kLeaf, nan);
  y_.assign(n + kLeaf, nan);
  z_.assign(n + kLeaf, nan);
  index_.resize(n);
  for (uint32_t i = 0; i < n; ++i) {
    x_[i] = build[i].p[0];
    y_[i] = build[i].p[1];
    z_[i] = build[i].p[2];
    index_[i] = build[i].index;
  }
}

uint32_t NearestPointTree::Build(std::vector<BuildPoint>& points, uint32_t begin, uint32_t end,
                                 const Box& box, int depth) {
  const uint32_t n = end - begin;
  if (n <= static_cast<uint32_t>(kLeaf)) {
    leaves_.push_back({begin, n, box});
    return kLeafFlag | static_cast<uint32_t>(leaves_.size() - 1);
  }
  int dim = 0;
  for (int d = 1; d < 3; ++d) {
    if (box.high[d] - box.low[d] > box.high[dim] - box.low[dim]) dim = d;
  }
  const auto below = [dim](float cut) {
    return [dim, cut](const BuildPoint& p) { return p.p[dim] < cut; };
  };
  const float cut = box.low[dim] + 0.5f * (box.high[dim] - box.low[dim]);
  BuildPoint* first = points.data() + begin;
  uint32_t mid = begin;
  if (depth < kMidpointDepth) {
    mid = static_cast<uint32_t>(std::partition(first, first + n, below(cut)) - points.data());
  }
  if (mid - begin < n / 16 || end - mid < n / 16 || mid == begin || mid == end) {
    mid = begin + n / 2;
    std::nth_element(
        first, points.data() + mid, first + n,
        [dim](const BuildPoint& a, const BuildPoint& b) { return a.p[dim] < b.p[dim]; });
  }
  const uint32_t id = static_cast<uint32_t>(nodes_.size());
  nodes_.emplace_back();
  const Box left_box = BoundingBox<Box>(first, points.data() + mid);
  const Box right_box = BoundingBox<Box>(points.data() + mid, points.data() + end);
  const uint32_t left = Build(points, begin, mid, left_box, depth + 1);
  const uint32_t right = Build(points, mid, end, right_box, depth + 1);
  nodes_[id] = {{left_box, right_box}, {left, right}};
  return id;
}

LIDARCAST_SEARCH_CLONES
void NearestPointTree::Search(Queries& q, int32_t* slots) const {
  float bound = kInf;  // the largest threshold: a box further than it holds no better point
  struct Entry {
    uint32_t child;
    float distance;
  };
  Entry stack[256];
  int top = 0;
  stack[top++] = {root_, 0.0f};
  while (top > 0) {
    const Entry e = stack[--top];
    if (e.distance > bound) continue;
    if ((e.child & kLeafFlag) != 0) {
      const Leaf& leaf = leaves_[e.child & ~kLeafFlag];
      const uint32_t begin = leaf.begin;
      const float* rx = x_.data() + begin;
      const float* ry = y_.data() + begin;
      const float* rz = z_.data() + begin;
      for (int i = 0; i < q.count; ++i) {
        float dist[kLeaf];
        const float least = LeafDistances(q.x[i], q.y[i], q.z[i], rx, ry, rz, dist);
        if (!(least <= q.threshold[i])) continue;
        // The exactly nearest point of the leaf is at most least * (1 + 3e-7) away, so only
        // float distances up to about least * (1 + 6e-7) can be it: nearly always one lane.
        const float cut = std::min(q.threshold[i], CandidateThreshold(least));
        int candidates = 0, last = 0;
        for (int r = 0; r < kLeaf; ++r) {
          const bool candidate = dist[r] <= cut;
          candidates += candidate;
          last = candidate ? r : last;
        }
        for (int r = candidates == 1 ? last : 0; r < kLeaf; ++r) {
          if (!(dist[r] <= cut)) continue;
          // The same expression as the Chamfer distance's, in double.
          const double exact = SquaredDistance(q.x[i], q.y[i], q.z[i], rx[r], ry[r], rz[r]);
          if (exact < q.best[i]) {
            q.best[i] = exact;
            q.threshold[i] = CandidateThreshold(exact);
            slots[i] = static_cast<int32_t>(begin) + r;
          }
          if (candidates == 1) break;
        }
      }
      bound = 0;
      for (int i = 0; i < q.count; ++i) bound = std::max(bound, q.threshold[i]);
      continue;
    }
    const Node& node = nodes_[e.child];
    const float d0 = BoxDistance(q.box, node.box[0]);
    const float d1 = BoxDistance(q.box, node.box[1]);
    // The nearer child goes on top, to be searched first.
    const int near = d1 < d0 ? 1 : 0;
    const float near_distance = near ? d1 : d0, far_distance = near ? d0 : d1;
    if (far_distance <= bound) stack[top++] = {node.child[1 - near], far_distance};
    if (near_distance <= bound) stack[top++] = {node.child[near], near_distance};
  }
}

Neighbor NearestPointTree::Nearest(const Eigen::Vector3f& query) const {
  Neighbor result;
  if (index_.empty()) return result;
  Queries q;
  q.count = 1;
  q.x[0] = query.x();
  q.y[0] = query.y();
  q.z[0] = query.z();
  q.box = {{q.x[0], q.y[0], q.z[0]}, {q.x[0], q.y[0], q.z[0]}};
  q.best[0] = std::numeric_limits<double>::infinity();
  q.threshold[0] = kInf;
  int32_t slot = 0;
  Search(q, &slot);
  result.index = index_[slot];
  result.squared_distance = q.best[0];  // SquaredDistance, as Chamfer distances measure
  return result;
}

std::vector<int32_t> NearestPointTree::NearestAll(const NearestPointTree& queries,
                                                  int threads) const {
  std::vector<int32_t> out;
  if (index_.empty()) return out;
  out.assign(queries.size(), 0);
  const int64_t leaves = static_cast<int64_t>(queries.leaves_.size());
  internal::ParallelFor(leaves, internal::ResolveThreads(threads), 64,
                        [&](int64_t begin, int64_t end, int) {
                          for (int64_t l = begin; l < end; ++l) {
                            const Leaf& leaf = queries.leaves_[l];
                            Queries q;
                            q.count = static_cast<int>(leaf.count);
                            q.box = leaf.box;
                            for (int i = 0; i < q.count; ++i) {
                              q.x[i] = queries.x_[leaf.begin + i];
                              q.y[i] = queries.y_[leaf.begin + i];
                              q.z[i] = queries.z_[leaf.begin + i];
                              q.best[i] = std::numeric_limits<double>::infinity();
                              q.threshold[i] = kInf;
                            }
                            int32_t slots[kLeaf] = {};
                            Search(q, slots);
                            for (int i = 0; i < q.count; ++i)
                              out[queries.index_[leaf.begin + i]] = index_[slots[i]];
                          }
                        });
  return out;
}

}  // namespace lidarcast
