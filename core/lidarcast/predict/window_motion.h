// What the baselines and a fusion model's candidates share about a window of P past scans: its
// checks, its clouds, and its ego-motion (the last frame-to-frame motion and where each past frame
// lies in the newest one's coordinates), from the poses when every scan has one, else from the
// scans' own odometry.
#pragma once

#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "lidarcast/geometry/ego_motion.h"
#include "lidarcast/geometry/point_cloud.h"
#include "lidarcast/geometry/pose.h"
#include "lidarcast/geometry/range_projector.h"
#include "lidarcast/predict/predictor.h"

namespace lidarcast {

// At least 2 and at most 100 past images of the projector's size, and one pose per image or none.
absl::Status CheckWindow(const PredictorInput& input, const RangeProjector& projector);

struct WindowMotion {
  Pose last_motion = Pose::Identity();  // newest frame in the previous one's coordinates
  std::vector<Pose> past_in_last;       // past frame j in the newest frame's coordinates
  // Where the sensor will be at step k (1-based) in the newest frame's coordinates, inverted:
  // maps the newest frame's points into that future frame.
  Pose LastInFuture(int k) const;
};

// clouds: the window's re-projected scans, oldest first. Without poses the scans are registered
// in order by a fresh ScanOdometry (an empty scan, as a server fills a lost one with when it has
// no prediction for it, takes the constant-motion guess), or, with icp.newest_pair_only, by ICP
// between the newest scan and the newest earlier one with points, that motion shared evenly over
// the frames between and chained backwards (fails only where that ICP fails).
absl::StatusOr<WindowMotion> EstimateWindowMotion(const PredictorInput& input,
                                                  const std::vector<PointCloud>& clouds,
                                                  const IcpOptions& icp);

// A sensor standing still: every motion the identity.
WindowMotion StillWindow(size_t past_frames);

Pose PosePower(const Pose& motion, int k);

}  // namespace lidarcast
