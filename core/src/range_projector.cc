#include "lidarcast/range_projector.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "fast_atan2.h"

namespace lidarcast {
namespace {

constexpr int kChunk = 1024;

// Distance, in pixels, from a pixel border below which the exact formula decides. The fast
// atan2 is off by at most kFastAtan2MaxError rad; a pixel spans at least 2 pi / width rad.
float BorderMargin(int pixels, double span_rad) {
  const double error_px = internal::kFastAtan2MaxError * pixels / span_rad;
  // Plus a few float32 ulps of the coordinate, by which the reference's own rounding may differ.
  const double rounding_px = 8.0 * pixels * std::numeric_limits<float>::epsilon();
  return static_cast<float>(8.0 * error_px + rounding_px + 1e-4);
}

bool NearBorder(float coord, float margin) {
  const float frac = coord - std::floor(coord);
  return frac < margin || frac > 1.0f - margin;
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
  const float yaw = -std::atan2(p.y(), p.x());
  float col = 0.5f * (yaw / pi_f_ + 1.0f);
  col *= static_cast<float>(config_.width);
  return ClampFloor(col, config_.width);
}

int RangeProjector::ExactRow(const Eigen::Vector3f& p, float depth) const {
  const float pitch = std::asin(p.z() / depth);
  float row = 1.0f - (pitch + abs_fov_down_f_) / fov_f_;
  row *= static_cast<float>(config_.height);
  return ClampFloor(row, config_.height);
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
  image->Reset(config_.height, config_.width, options.with_attributes);
  ProjectionStats local;
  local.input_points = static_cast<int64_t>(cloud.size());
  const int64_t n = local.input_points;
  for (int64_t begin = 0; begin < n; begin += kChunk) {
    ProjectChunk(cloud, begin, std::min<int64_t>(n, begin + kChunk), options.filter_range, image,
                 &local);
  }

  const bool intensity = cloud.has_intensity();
  const size_t pixels = image->range.size();
  for (size_t px = 0; px < pixels; ++px) {
    const int32_t idx = image->index[px];
    if (idx < 0) continue;
    ++local.pixels_filled;
    if (!options.with_attributes) continue;
    const Eigen::Vector3f& p = cloud.points[idx];
    image->xyz[3 * px] = p.x();
    image->xyz[3 * px + 1] = p.y();
    image->xyz[3 * px + 2] = p.z();
    image->intensity[px] = intensity ? cloud.intensity[idx] : 0.0f;
  }
  local.occluded = n - local.dropped_invalid - local.dropped_range - local.pixels_filled;
  if (stats != nullptr) *stats = local;
}

void RangeProjector::ProjectChunk(const PointCloud& cloud, int64_t begin, int64_t end,
                                  bool filter_range, RangeImage* image,
                                  ProjectionStats* stats) const {
  float col_f[kChunk];
  float row_f[kChunk];
  float depth[kChunk];
  const int count = static_cast<int>(end - begin);
  const Eigen::Vector3f* pts = cloud.points.data() + begin;
  const float w = static_cast<float>(config_.width);
  const float h = static_cast<float>(config_.height);
  const float inv_pi = 1.0f / pi_f_;
  const float inv_fov = 1.0f / fov_f_;
  // Vectorisable pass: approximate pixel coordinates of every point in the chunk.
  for (int j = 0; j < count; ++j) {
    const float x = pts[j].x();
    const float y = pts[j].y();
    const float z = pts[j].z();
    const float xy2 = x * x + y * y;
    depth[j] = std::sqrt(xy2 + z * z);
    const float yaw = -internal::FastAtan2(y, x);
    const float pitch = internal::FastAtan2(z, std::sqrt(xy2));
    col_f[j] = 0.5f * (yaw * inv_pi + 1.0f) * w;
    row_f[j] = (1.0f - (pitch + abs_fov_down_f_) * inv_fov) * h;
  }

  const float col_margin = BorderMargin(config_.width, 2.0 * M_PI);
  const float row_margin = BorderMargin(config_.height, config_.fov_rad());
  float* range = image->range.data();
  int32_t* index = image->index.data();
  for (int j = 0; j < count; ++j) {
    const float d = depth[j];
    if (!(d > 0.0f && d <= std::numeric_limits<float>::max())) {
      ++stats->dropped_invalid;
      continue;
    }
    if (filter_range && (d < min_range_f_ || d > max_range_f_)) {
      ++stats->dropped_range;
      continue;
    }
    const int col = NearBorder(col_f[j], col_margin) ? ExactCol(pts[j])
                                                     : ClampFloor(col_f[j], config_.width);
    const int row = NearBorder(row_f[j], row_margin) ? ExactRow(pts[j], d)
                                                     : ClampFloor(row_f[j], config_.height);
    const int px = row * config_.width + col;
    if (range[px] < 0.0f || d < range[px]) {
      range[px] = d;
      index[px] = static_cast<int32_t>(begin + j);
    }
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
