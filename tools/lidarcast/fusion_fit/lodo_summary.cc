#include "lidarcast/fusion_fit/lodo_summary.h"

#include <cmath>

namespace lidarcast {

double FiniteMean(const std::vector<double>& values) {
  double s = 0;
  int n = 0;
  for (double x : values) {
    if (std::isfinite(x)) s += x, ++n;
  }
  return n == 0 ? 0 : s / n;
}

DriveSummary Summarize(const std::string& drive, bool posed,
                       const std::vector<FusionWindowResult>& windows) {
  DriveSummary s;
  s.drive = drive;
  s.with_poses = posed;
  s.windows = static_cast<int>(windows.size());
  for (int m = 0; m < kFusionMethods; ++m) {
    std::vector<double> all;
    for (int k = 0; k < kFusionFutureFrames; ++k) {
      std::vector<double> v;
      for (const FusionWindowResult& w : windows) v.push_back(w.chamfer[m][k]);
      s.step_mean[m][k] = FiniteMean(v);
      all.insert(all.end(), v.begin(), v.end());
    }
    s.mean[m] = FiniteMean(all);
  }
  return s;
}

}  // namespace lidarcast
