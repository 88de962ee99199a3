#include "lidarcast/geometry/range_projector.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "lidarcast/base/target_clones.h"
#include "lidarcast/geometry/fast_atan2.h"

namespace lidarcast {
namespace {

constexpr int kChunk = 1024;
constexpr uint64_t kEmptyKey = ~uint64_t{0};
constexpr uint32_t kEmptyRangeKey = ~uint32_t{0};

uint32_t FloatToBits(float f) {
  uint32_t bits;
  std::memcpy(&bits, &f, sizeof(bits));
  return bits;
}

float BitsToFloat(uint32_t bits) {
  float f;
  std::memcpy(&f, &bits, sizeof(f));
  return f;
}

const uint32_t kInvalidRangeBits = FloatToBits(kInvalidRange);

// Rows of the key buffer are padded by one cache line: with a power-of-two width, points of one
// firing (all beams at one azimuth) would otherwise fall into the same L1 cache set.
int KeyStride(int width) { return width + 8; }

// Distance, in pixels, from a pixel border below which the exact formula decides. The fast
// atan2 is off by at most kFastAtan2MaxError rad; a pixel spans at least 2 pi / width rad.
float BorderMargin(int pixels, double span_rad) {
  const double error_px = internal::kFastAtan2MaxError * pixels / span_rad;
  // Plus a few float32 ulps of the coordinate, by which the reference's own rounding may differ.
  const double rounding_px = 8.0 * pixels * std::numeric_limits<float>::epsilon();
  return static_cast<float>(8.0 * error_px + rounding_px + 1e-4);
}

int ClampFloor(float coord, int size) {
  const float f = std::floor(coord);
  if (!(f >= 0.0f)) return 0;
  if (f > static_cast<float>(size - 1)) return size - 1;
  return static_cast<int>(f);
}

Eigen::Vector3f RayOf(double yaw, double pitch) {
  return Eigen::Vector3d(std::cos(pitch) * std::cos(yaw), std::cos(pitch) * std::sin(yaw),
                         std::sin(pitch))
      .cast<float>();
}

#define LIDARCAST_CLONES_AVX2 LIDARCAST_TARGET_CLONES("arch=x86-64-v4", "avx2", "default")

// Constants of the vectorised pass.
struct ApproxParams {
  int stride;  // keys per row
  float w, h, inv_pi, inv_fov, abs_fov_down, col_margin, row_margin, lo, hi;
};

// Approximate pixel of every point, and whether the exact formula must decide (near a pixel
// border, clamped, invalid or out of range). Cloned for AVX2, chosen at run time, so one binary
// runs everywhere and uses 8 lanes where it can; fp-contract is off for the file, so the depth
// stays the reference's float32 value in every clone.
LIDARCAST_CLONES_AVX2 void ApproxPixels(const ApproxParams& p, const float* __restrict xs,
                                        const float* __restrict ys, const float* __restrict zs,
                                        int count, float* __restrict depth,
                                        int32_t* __restrict pixel, int32_t* __restrict slow) {
  const float last_col = p.w - 1.0f;
  const float last_row = p.h - 1.0f;
  for (int j = 0; j < count; ++j) {
    const float xy2 = xs[j] * xs[j] + ys[j] * ys[j];
    const float d = std::sqrt(xy2 + zs[j] * zs[j]);
    const float yaw = -internal::FastAtan2(ys[j], xs[j]);
    const float pitch = internal::FastAtan2(zs[j], std::sqrt(xy2));
    const float cf = std::min(std::max(0.0f, 0.5f * (yaw * p.inv_pi + 1.0f) * p.w), last_col);
    const float rf =
        std::min(std::max(0.0f, (1.0f - (pitch + p.abs_fov_down) * p.inv_fov) * p.h), last_row);
    const int32_t col = static_cast<int32_t>(cf);
    const int32_t row = static_cast<int32_t>(rf);
    const float col_frac = cf - static_cast<float>(col);
    const float row_frac = rf - static_cast<float>(row);
    // Bitwise, not short-circuit, operators keep the loop free of branches.
    const int32_t near = static_cast<int32_t>(col_frac < p.col_margin) |
                         static_cast<int32_t>(col_frac > 1.0f - p.col_margin) |
                         static_cast<int32_t>(row_frac < p.row_margin) |
                         static_cast<int32_t>(row_frac > 1.0f - p.row_margin);
    const int32_t usable = static_cast<int32_t>(d > 0.0f) & static_cast<int32_t>(d >= p.lo) &
                           static_cast<int32_t>(d <= p.hi);
    depth[j] = d;
    pixel[j] = row * p.stride + col;
    slow[j] = near | (usable ^ 1);
  }
}

// Unpacks the per-pixel keys into ranges and point indices; returns the number of filled pixels.
LIDARCAST_CLONES_AVX2 int64_t DecodeKeys(const uint64_t* __restrict keys, size_t n,
                                         float* __restrict range, int32_t* __restrict index) {
  int64_t filled = 0;
  for (size_t px = 0; px < n; ++px) {
    const uint64_t key = keys[px];
    const bool empty = key == kEmptyKey;
    const uint32_t bits = empty ? kInvalidRangeBits : static_cast<uint32_t>(key >> 32);
    range[px] = BitsToFloat(bits);
    index[px] = empty ? -1 : static_cast<int32_t>(key & 0xffffffffu);
    filled += empty ? 0 : 1;
  }
  return filled;
}

// q = t * p for count points (AoS, 3 floats each), as Eigen computes an Isometry3f times a
// Vector3f: ((r_i0 x + r_i1 y) + r_i2 z) + t_i, in float without contraction (the file's
// -ffp-contract=off), written out so that the AVX2 clone moves 8 points at a time. m holds the
// rotation row-major, then the translation.
LIDARCAST_CLONES_AVX2 void MovePoints(const float* __restrict m, const float* __restrict points,
                                      int count, float* __restrict xs, float* __restrict ys,
                                      float* __restrict zs) {
  for (int j = 0; j < count; ++j) {
    const float x = points[3 * j];
    const float y = points[3 * j + 1];
    const float z = points[3 * j + 2];
    xs[j] = ((m[0] * x + m[1] * y) + m[2] * z) + m[9];
    ys[j] = ((m[3] * x + m[4] * y) + m[5] * z) + m[10];
    zs[j] = ((m[6] * x + m[7] * y) + m[8] * z) + m[11];
  }
}

// The ranges of ProjectMovedRanges' keys, which are left empty again for the next call (one
// pass instead of a fill before each projection).
LIDARCAST_CLONES_AVX2 void DecodeRangeKeys(uint32_t* __restrict keys, size_t n,
                                           float* __restrict range) {
  for (size_t px = 0; px < n; ++px) {
    range[px] = BitsToFloat(keys[px] == kEmptyRangeKey ? kInvalidRangeBits : keys[px]);
    keys[px] = kEmptyRangeKey;
  }
}

}  // namespace

absl::StatusOr<RangeProjector> RangeProjector::Create(const SensorConfig& config) {
  absl::Status valid = config.Validate();
  if (!valid.ok()) return valid;
  return RangeProjector(config);
}

RangeProjector::RangeProjector(const SensorConfig& config) : config_(config) {
  // The reference computes these in float64 and uses them against float32 arrays.
  pi_f_ = static_cast<float>(M_PI);
  fov_f_ = static_cast<float>(config.fov_rad());
  abs_fov_down_f_ = static_cast<float>(-config.fov_down_rad());
  min_range_f_ = static_cast<float>(config.min_range_m);
  max_range_f_ = static_cast<float>(config.max_range_m);
  col_margin_ = BorderMargin(config.width, 2.0 * M_PI);
  row_margin_ = BorderMargin(config.height, config.fov_rad());

  const int h = config.height;
  const int w = config.width;
  const double fov = config.fov_rad();
  const double down = -config.fov_down_rad();
  center_directions_.resize(static_cast<size_t>(h) * w);
  corner_directions_.resize(static_cast<size_t>(h) * w);
  for (int row = 0; row < h; ++row) {
    const double pitch_center = (1.0 - (row + 0.5) / h) * fov - down;
    const double pitch_corner = (1.0 - static_cast<double>(row) / h) * fov - down;
    for (int col = 0; col < w; ++col) {
      const double yaw_center = M_PI * (1.0 - 2.0 * (col + 0.5) / w);
      const double yaw_corner = M_PI * (1.0 - 2.0 * col / w);
      center_directions_[row * w + col] = RayOf(yaw_center, pitch_center);
      corner_directions_[row * w + col] = RayOf(yaw_corner, pitch_corner);
    }
  }
}

int RangeProjector::ExactCol(const Eigen::Vector3f& p) const {
  // atan2 and asin correctly rounded to float32 (computed in double), so the pixel does not
  // depend on the libm: glibc's and NumPy's float32 versions differ in the last bit.
  const float yaw = -static_cast<float>(std::atan2(double{p.y()}, double{p.x()}));
  float col = 0.5f * (yaw / pi_f_ + 1.0f);
  col *= static_cast<float>(config_.width);
  return ClampFloor(col, config_.width);
}

float RangeProjector::ExactRowCoordinate(const Eigen::Vector3f& p, float depth) const {
  const float pitch = static_cast<float>(std::asin(double{p.z() / depth}));
  float row = 1.0f - (pitch + abs_fov_down_f_) / fov_f_;
  row *= static_cast<float>(config_.height);
  return row;
}

int RangeProjector::ExactRow(const Eigen::Vector3f& p, float depth) const {
  return ClampFloor(ExactRowCoordinate(p, depth), config_.height);
}

PixelCoord RangeProjector::PixelOf(const Eigen::Vector3f& p) const {
  const float depth = std::sqrt(p.x() * p.x() + p.y() * p.y() + p.z() * p.z());
  return {ExactRow(p, depth), ExactCol(p)};
}

RangeImage RangeProjector::Project(const PointCloud& cloud, const ProjectionOptions& options,
                                   ProjectionStats* stats) const {
  RangeImage image;
  ProjectInto(cloud, &image, options, stats);
  return image;
}

void RangeProjector::ProjectInto(const PointCloud& cloud, RangeImage* image,
                                 const ProjectionOptions& options, ProjectionStats* stats) const {
  // Each pixel keeps min((range bits << 32) | point index): positive floats order as their bits,
  // so one compare picks the closest point and, on equal ranges, the lower index.
  thread_local std::vector<uint64_t> keys;
  const int stride = KeyStride(config_.width);
  keys.assign(static_cast<size_t>(config_.height) * stride, kEmptyKey);
  ProjectionStats local;
  local.input_points = static_cast<int64_t>(cloud.size());
  const int64_t n = local.input_points;
  for (int64_t begin = 0; begin < n; begin += kChunk) {
    ProjectChunk(cloud, begin, std::min<int64_t>(n, begin + kChunk), options, keys.data(), &local);
  }
  image->height = config_.height;
  image->width = config_.width;
  const size_t pixels = static_cast<size_t>(config_.height) * config_.width;
  image->range.resize(pixels);
  image->index.resize(pixels);
  image->xyz.resize(options.with_attributes ? pixels * 3 : 0);
  image->intensity.resize(options.with_attributes ? pixels : 0);
  for (int row = 0; row < config_.height; ++row) {
    const size_t out = static_cast<size_t>(row) * config_.width;
    local.pixels_filled +=
        DecodeKeys(keys.data() + static_cast<size_t>(row) * stride, config_.width,
                   image->range.data() + out, image->index.data() + out);
  }
  if (options.with_attributes) FillAttributes(cloud, image);
  local.occluded =
      n - local.dropped_invalid - local.dropped_range - local.dropped_fov - local.pixels_filled;
  if (stats != nullptr) *stats = local;
}

void RangeProjector::ChunkPixels(const float* xs, const float* ys, const float* zs, int count,
                                 const ProjectionOptions& options, float* depth, int32_t* pixel,
                                 ProjectionStats* stats) const {
  const bool filter_range = options.filter_range;
  int32_t slow[kChunk];
  const int width = config_.width;
  const int stride = KeyStride(width);
  ApproxParams params;
  params.stride = stride;
  params.w = static_cast<float>(width);
  params.h = static_cast<float>(config_.height);
  params.inv_pi = 1.0f / pi_f_;
  params.inv_fov = 1.0f / fov_f_;
  params.abs_fov_down = abs_fov_down_f_;
  params.col_margin = col_margin_;
  params.row_margin = row_margin_;
  params.lo = filter_range ? min_range_f_ : 0.0f;
  params.hi = filter_range ? max_range_f_ : std::numeric_limits<float>::max();
  ApproxPixels(params, xs, ys, zs, count, depth, pixel, slow);
  for (int j = 0; j < count; ++j) {
    if (!slow[j]) continue;
    const float d = depth[j];
    pixel[j] = -1;
    if (!(d > 0.0f && d <= std::numeric_limits<float>::max())) {
      ++stats->dropped_invalid;
      continue;
    }
    if (filter_range && (d < min_range_f_ || d > max_range_f_)) {
      ++stats->dropped_range;
      continue;
    }
    const Eigen::Vector3f p(xs[j], ys[j], zs[j]);
    const float row = ExactRowCoordinate(p, d);
    if (options.drop_outside_fov && !(row >= 0.0f && row < static_cast<float>(config_.height))) {
      ++stats->dropped_fov;
      continue;
    }
    pixel[j] = ClampFloor(row, config_.height) * stride + ExactCol(p);
  }
}

void RangeProjector::ProjectChunk(const PointCloud& cloud, int64_t begin, int64_t end,
                                  const ProjectionOptions& options, uint64_t* keys,
                                  ProjectionStats* stats) const {
  float xs[kChunk];
  float ys[kChunk];
  float zs[kChunk];
  float depth[kChunk];
  int32_t pixel[kChunk];
  const int count = static_cast<int>(std::min<int64_t>(end - begin, kChunk));
  if (count <= 0) return;
  const Eigen::Vector3f* pts = cloud.points.data() + begin;
  for (int j = 0; j < count; ++j) {
    xs[j] = pts[j].x();
    ys[j] = pts[j].y();
    zs[j] = pts[j].z();
  }
  ChunkPixels(xs, ys, zs, count, options, depth, pixel, stats);
  for (int j = 0; j < count; ++j) {
    const int32_t px = pixel[j];
    if (px < 0) continue;
    const uint64_t key =
        (static_cast<uint64_t>(FloatToBits(depth[j])) << 32) | static_cast<uint64_t>(begin + j);
    keys[px] = std::min(keys[px], key);
  }
}

std::vector<float> RangeProjector::ProjectMovedRanges(
    absl::Span<const PointCloud* const> clouds, absl::Span<const Eigen::Isometry3f> transforms,
    const ProjectionOptions& options) const {
  // Positive floats order as their bits, so each pixel keeps the smallest range's bits; no point
  // index is needed, since equal ranges give the same answer whichever point wins.
  // Every key is empty between calls (DecodeRangeKeys empties what it reads; the padding at the
  // end of each row is never written).
  thread_local std::vector<uint32_t> keys;
  const int stride = KeyStride(config_.width);
  const size_t key_count = static_cast<size_t>(config_.height) * stride;
  if (keys.size() < key_count) keys.assign(key_count, kEmptyRangeKey);
  ProjectionStats unused;
  float xs[kChunk];
  float ys[kChunk];
  float zs[kChunk];
  float depth[kChunk];
  int32_t pixel[kChunk];
  for (size_t c = 0; c < clouds.size(); ++c) {
    const std::vector<Eigen::Vector3f>& points = clouds[c]->points;
    const Eigen::Isometry3f& t = transforms[c];
    float m[12];
    for (int i = 0; i < 3; ++i) {
      for (int k = 0; k < 3; ++k) m[3 * i + k] = t.linear()(i, k);
      m[9 + i] = t.translation()(i);
    }
    static_assert(sizeof(Eigen::Vector3f) == 3 * sizeof(float), "points are packed floats");
    const auto n = static_cast<int64_t>(points.size());
    for (int64_t begin = 0; begin < n; begin += kChunk) {
      const int count = static_cast<int>(std::min<int64_t>(n - begin, kChunk));
      MovePoints(m, points[begin].data(), count, xs, ys, zs);
      ChunkPixels(xs, ys, zs, count, options, depth, pixel, &unused);
      for (int j = 0; j < count; ++j) {
        const int32_t px = pixel[j];
        if (px >= 0) keys[px] = std::min(keys[px], FloatToBits(depth[j]));
      }
    }
  }
  const size_t pixels = static_cast<size_t>(config_.height) * config_.width;
  std::vector<float> range(pixels);
  for (int row = 0; row < config_.height; ++row) {
    DecodeRangeKeys(keys.data() + static_cast<size_t>(row) * stride, config_.width,
                    range.data() + static_cast<size_t>(row) * config_.width);
  }
  return range;
}

void RangeProjector::FillAttributes(const PointCloud& cloud, RangeImage* image) {
  // Writes every pixel, so the buffers need no fill beforehand.
  const bool intensity = cloud.has_intensity();
  float* xyz = image->xyz.data();
  for (size_t px = 0; px < image->index.size(); ++px) {
    const int32_t idx = image->index[px];
    if (idx < 0) {
      xyz[3 * px] = xyz[3 * px + 1] = xyz[3 * px + 2] = -1.0f;
      image->intensity[px] = -1.0f;
      continue;
    }
    const Eigen::Vector3f& p = cloud.points[idx];
    xyz[3 * px] = p.x();
    xyz[3 * px + 1] = p.y();
    xyz[3 * px + 2] = p.z();
    image->intensity[px] = intensity ? cloud.intensity[idx] : 0.0f;
  }
}

Eigen::Vector3f RangeProjector::PixelDirection(int row, int col, PixelAnchor anchor) const {
  return PixelDirections(anchor)[static_cast<size_t>(row) * config_.width + col];
}

const std::vector<Eigen::Vector3f>& RangeProjector::PixelDirections(PixelAnchor anchor) const {
  return anchor == PixelAnchor::kCenter ? center_directions_ : corner_directions_;
}

PointCloud RangeProjector::Reproject(absl::Span<const float> range, absl::Span<const float> mask,
                                     const ReprojectionOptions& options,
                                     std::vector<int32_t>* pixel_of_point) const {
  const std::vector<Eigen::Vector3f>& dirs = PixelDirections(options.anchor);
  const size_t pixels = std::min(range.size(), dirs.size());
  const bool masked = !mask.empty();
  PointCloud cloud;
  cloud.points.reserve(pixels);
  if (pixel_of_point != nullptr) pixel_of_point->clear();
  for (size_t px = 0; px < pixels; ++px) {
    const float r = range[px];
    if (!(r > 0.0f)) continue;
    if (masked && !(px < mask.size() && mask[px] >= options.mask_threshold)) continue;
    cloud.points.push_back(dirs[px] * r);
    if (pixel_of_point != nullptr) pixel_of_point->push_back(static_cast<int32_t>(px));
  }
  return cloud;
}

PointCloud RangeProjector::Reproject(const RangeImage& image,
                                     const ReprojectionOptions& options) const {
  std::vector<int32_t> pixels;
  PointCloud cloud = Reproject(image.range, {}, options, &pixels);
  if (image.intensity.size() == image.range.size()) {
    cloud.intensity.reserve(pixels.size());
    for (int32_t px : pixels) cloud.intensity.push_back(image.intensity[px]);
  }
  return cloud;
}

}  // namespace lidarcast
