// What a fusion model chooses from, per pixel of each predicted frame: the constant-velocity and
// ray-tracing baselines' points (one motion estimate for both), the newest scan as it is, and what
// the selector needs to know about them (fusion_selector.h): which past scan won the ray-tracing
// pixel, how many past scans agree with it, the ego-motion.
#pragma once

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "lidarcast/geometry/ego_motion.h"
#include "lidarcast/geometry/pose.h"
#include "lidarcast/geometry/range_projector.h"
#include "lidarcast/predict/predictor.h"

namespace lidarcast {

struct StepCandidates {
  std::vector<float> constant_velocity;  // H * W ranges, -1 where empty
  std::vector<float> ray_tracing;
  std::vector<int8_t> ray_tracing_source;  // the past frame (0 oldest) that won, -1 where empty
  std::vector<uint8_t> agreeing;           // past frames within 5% (+10 cm) of ray tracing's range
  std::vector<uint8_t> covering;           // past frames with a point in the pixel
  // Maps the newest frame's points into this predicted frame's (the window's motion).
  Eigen::Isometry3f newest_in_frame = Eigen::Isometry3f::Identity();
  // The newest scan's points this frame may take (KeepNewestWithin), or empty: all of them.
  std::vector<float> newest_kept;
  const std::vector<float>& Newest(const std::vector<float>& newest) const {
    return newest_kept.empty() ? newest : newest_kept;
  }
};

struct WindowCandidates {
  int past_frames = 0;
  const std::vector<float>* newest = nullptr;  // the newest past range image, not moved
  Pose motion = Pose::Identity();              // the last frame-to-frame motion
  std::vector<StepCandidates> steps;           // one per predicted frame
};

// The motion comes from the poses when the window has one per frame, else from ICP between the
// last two scans; where ICP fails the sensor is taken to stand still (as EnginePredictor's prior).
absl::StatusOr<WindowCandidates> RenderFusionCandidates(const PredictorInput& input,
                                                        const RangeProjector& projector,
                                                        int future_frames,
                                                        const IcpOptions& icp = {});

// Leaves each predicted frame only the newest scan's points that the window's motion moves by at
// most within_m (a static point at its place in the newest scan against the same point seen from
// the predicted frame); 0 keeps every point. (FusionSelector::newest_within_m)
void KeepNewestWithin(float within_m, const RangeProjector& projector,
                      WindowCandidates* candidates);

// The features of one predicted frame (step, 0-based), pixel by pixel, in the order:
//   has cv, has rt, has newest; log range of cv, rt, newest (0 where empty); relative range
//   differences cv-rt, newest-rt, newest-cv (clamped to [-2, 2], 0 where one is empty); the
//   winning past frame of rt (1..P)/P, agreeing/P, covering/P; row/H; the height of the rt and
//   of the newest point above the sensor (m); the share of the 3 x 3 neighbourhood with a cv
//   point, with an rt point; (step + 1)/F; speed (m per frame); |yaw rate| x 10 (rad per frame).
// Pixels come in blocks of kFeatureBlock; the last block of an image may be partial.
// Holds references to candidates and projector, which must outlive it.
inline constexpr int kFeatureBlock = 8;

class StepFeatures {
 public:
  StepFeatures(const WindowCandidates& candidates, int step, const RangeProjector& projector);

  size_t pixels() const { return cv_share_.size(); }
  // Whether pixel i has any candidate: a pixel without stays empty whatever the selector says.
  bool HasCandidate(size_t i) const {
    return step_.constant_velocity[i] > 0 || step_.ray_tracing[i] > 0 || newest_[i] > 0;
  }
  // The kFusionFeatures features of pixels [first, first + kFeatureBlock), feature k of pixel
  // first + l at out[k * kFeatureBlock + l]; lanes past the image repeat its last pixel.
  void Block(size_t first, float* out) const;

 private:
  const StepCandidates& step_;
  const std::vector<float>& newest_;
  const std::vector<Eigen::Vector3f>& directions_;
  int height_, width_;
  std::vector<float> cv_share_, rt_share_;
  float inv_past_, step_feature_, speed_, yaw_;
};

// Every pixel's features (StepFeatures), row-major: H * W rows of kFusionFeatures.
void FusionFeatures(const WindowCandidates& candidates, int step, const RangeProjector& projector,
                    std::vector<float>* features);

}  // namespace lidarcast
