// The windows lidarcast-train-fusion trains its selector on and measures it over: this many past
// scans in, this many frames predicted.
#pragma once

namespace lidarcast {

inline constexpr int kFusionPastFrames = 5;
inline constexpr int kFusionFutureFrames = 5;

}  // namespace lidarcast
