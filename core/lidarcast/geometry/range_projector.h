// Spherical projection of scans into range images and re-projection back to points, with the
// formulas of the reference implementation (see docs/MODEL.md, "Range images").
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "lidarcast/geometry/point_cloud.h"
#include "lidarcast/geometry/range_image.h"
#include "lidarcast/geometry/sensor_config.h"

namespace lidarcast {

// Where a pixel's ray leaves the sensor on re-projection. kCenter is the more accurate default;
// kCorner is what the reference implementation does.
enum class PixelAnchor { kCenter, kCorner };

struct PixelCoord {
  int row = 0;
  int col = 0;
};

struct ProjectionOptions {
  bool with_attributes = true;  // fill xyz and intensity per pixel (range and index always)
  bool filter_range =
      false;  // drop points outside [min_range, max_range]; the reference keeps them
  // Drop points above or below the vertical field of view instead of clamping them into the
  // first or last row as the reference does (for rendering moved clouds, e.g. the baselines).
  bool drop_outside_fov = false;
};

struct ProjectionStats {
  int64_t input_points = 0;
  int64_t dropped_invalid = 0;  // non-finite or at the origin
  int64_t dropped_range = 0;    // outside the sensor's range interval (filter_range only)
  int64_t dropped_fov = 0;      // outside the vertical field of view (drop_outside_fov only)
  int64_t occluded = 0;         // lost a pixel to a closer point
  int64_t pixels_filled = 0;
};

struct ReprojectionOptions {
  PixelAnchor anchor = PixelAnchor::kCenter;
  float mask_threshold = 0.5f;  // with a mask: keep pixels whose probability is >= this
};

class RangeProjector {
 public:
  static absl::StatusOr<RangeProjector> Create(const SensorConfig& config);

  const SensorConfig& config() const { return config_; }
  int height() const { return config_.height; }
  int width() const { return config_.width; }

  // The pixel the reference formulas give for one point (clamped into the image). The point must
  // be finite and not at the origin.
  PixelCoord PixelOf(const Eigen::Vector3f& point) const;

  // Projects a scan; the closest point wins each pixel (the lower index on equal ranges).
  // Clouds must hold fewer than 2^31 points.
  RangeImage Project(const PointCloud& cloud, const ProjectionOptions& options = {},
                     ProjectionStats* stats = nullptr) const;
  // As Project, reusing the buffers of *image.
  void ProjectInto(const PointCloud& cloud, RangeImage* image,
                   const ProjectionOptions& options = {}, ProjectionStats* stats = nullptr) const;

  // The ranges alone of the clouds, each moved by its transform (q = t * p in float),
  // projected together: equal to Project(the moved clouds merged).range,
  // without the moved copies or the point indices. Clouds and transforms pair up one to one.
  std::vector<float> ProjectMovedRanges(absl::Span<const PointCloud* const> clouds,
                                        absl::Span<const Eigen::Isometry3f> transforms,
                                        const ProjectionOptions& options) const;

  // Unit ray of a pixel.
  Eigen::Vector3f PixelDirection(int row, int col, PixelAnchor anchor) const;
  // Unit rays of all pixels, row-major, (height * width) entries.
  const std::vector<Eigen::Vector3f>& PixelDirections(PixelAnchor anchor) const;

  // Points of the valid pixels (range > 0), row-major. With a mask (height * width probabilities),
  // only pixels whose mask value is >= mask_threshold. pixel_of_point, when given, receives the
  // pixel index of each point.
  PointCloud Reproject(absl::Span<const float> range, absl::Span<const float> mask = {},
                       const ReprojectionOptions& options = {},
                       std::vector<int32_t>* pixel_of_point = nullptr) const;
  PointCloud Reproject(const RangeImage& image, const ReprojectionOptions& options = {}) const;

 private:
  explicit RangeProjector(const SensorConfig& config);
  // The key buffer's pixel of each of count points (-1: dropped, counted in *stats) and its range.
  void ChunkPixels(const float* xs, const float* ys, const float* zs, int count,
                   const ProjectionOptions& options, float* depth, int32_t* pixel,
                   ProjectionStats* stats) const;
  void ProjectChunk(const PointCloud& cloud, int64_t begin, int64_t end,
                    const ProjectionOptions& options, uint64_t* keys, ProjectionStats* stats) const;
  float ExactRowCoordinate(const Eigen::Vector3f& p, float depth) const;
  static void FillAttributes(const PointCloud& cloud, RangeImage* image);
  int ExactCol(const Eigen::Vector3f& p) const;
  int ExactRow(const Eigen::Vector3f& p, float depth) const;

  SensorConfig config_;
  // The reference's constants in the precision it uses them (float32 arithmetic in numpy).
  float pi_f_;
  float fov_f_;
  float abs_fov_down_f_;
  float min_range_f_;
  float max_range_f_;
  float col_margin_;  // distance to a pixel border, in pixels, below which ExactCol decides
  float row_margin_;
  std::vector<Eigen::Vector3f> center_directions_;
  std::vector<Eigen::Vector3f> corner_directions_;
};

}  // namespace lidarcast
