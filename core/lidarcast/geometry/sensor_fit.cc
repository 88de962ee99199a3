#include "lidarcast/geometry/sensor_fit.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "absl/strings/str_cat.h"

namespace lidarcast {
namespace {

constexpr double kDegree = M_PI / 180.0;
constexpr double kBinDeg = 0.01;         // elevation histogram
constexpr double kMinBeamGapDeg = 0.12;  // beams closer than this are one
constexpr double kMinRangeM = 2.5;       // nearer points: the vehicle itself, and beams' parallax

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

double ElevationDeg(const Eigen::Vector3f& p) {
  return std::atan2(p.z(), std::hypot(p.x(), p.y())) / kDegree;
}

double AzimuthDeg(const Eigen::Vector3f& p) { return std::atan2(p.y(), p.x()) / kDegree; }

// The elevation histogram's peaks, top first: local maxima of the smoothed counts, at least
// kMinBeamGapDeg apart, holding at least a hundredth of the median peak's points.
std::vector<double> BeamElevations(const std::vector<double>& elevations_deg) {
  const double lo = -90.0;
  const int bins = static_cast<int>(180.0 / kBinDeg) + 1;
  std::vector<double> counts(bins, 0.0);
  for (double e : elevations_deg) ++counts[static_cast<int>((e - lo) / kBinDeg)];
  std::vector<double> smooth(bins, 0.0);
  constexpr int kHalf = 2;  // a 5-bin box
  for (int i = kHalf; i + kHalf < bins; ++i) {
    for (int k = -kHalf; k <= kHalf; ++k) smooth[i] += counts[i + k];
  }
  const int gap = static_cast<int>(kMinBeamGapDeg / kBinDeg);
  std::vector<std::pair<double, int>> peaks;  // (count, bin)
  for (int i = gap; i + gap < bins; ++i) {
    if (smooth[i] <= 0) continue;
    bool top = true;
    for (int k = -gap; k <= gap && top; ++k) {
      top = k == 0 || smooth[i + k] < smooth[i] || (smooth[i + k] == smooth[i] && k > 0);
    }
    if (top) peaks.push_back({smooth[i], i});
  }
  if (peaks.empty()) return {};
  // Neighbouring maxima whose valley between them stays above half the lower one are one beam
  // (its points' spread), kept at the higher.
  std::vector<std::pair<double, int>> beams = {peaks.front()};
  for (size_t p = 1; p < peaks.size(); ++p) {
    std::pair<double, int>& last = beams.back();
    double valley = last.first;
    for (int b = last.second; b <= peaks[p].second; ++b) valley = std::min(valley, smooth[b]);
    if (valley > 0.5 * std::min(last.first, peaks[p].first)) {
      if (peaks[p].first > last.first) last = peaks[p];
    } else {
      beams.push_back(peaks[p]);
    }
  }
  peaks = std::move(beams);
  std::vector<double> heights;
  heights.reserve(peaks.size());
  for (const auto& p : peaks) heights.push_back(p.first);
  const double min_count = 0.01 * Median(heights);
  std::vector<double> out;
  for (auto it = peaks.rbegin(); it != peaks.rend(); ++it) {  // highest elevation first
    if (it->first < min_count) continue;
    // The peak's centre of mass over its own bins, for sub-bin precision.
    double sum = 0, weight = 0;
    for (int k = -gap / 2; k <= gap / 2; ++k) {
      const int b = it->second + k;
      sum += counts[b] * (lo + (b + 0.5) * kBinDeg);
      weight += counts[b];
    }
    out.push_back(sum / weight);
  }
  return out;
}

// The usual azimuth step counts (Velodyne at 10 Hz, Ouster, Hesai, powers of two): a measured
// count within 3% of one is taken as it.
int UsualWidth(double measured) {
  int best = static_cast<int>(std::lround(measured));
  double best_off = 0.03;
  for (int w : {256, 512, 900, 1024, 1200, 1800, 2048, 2083, 2250, 3600, 4096}) {
    const double off = std::abs(measured - w) / w;
    if (off < best_off) best = w, best_off = off;
  }
  return best == 2083 ? 2048 : best;  // the HDL-64E's 2083 steps fill KITTI's 2048 columns
}

// A scan stored ring after ring (KITTI's .bin files: each beam all around, then the next) split
// into its rings where the azimuth wraps round; empty where the scan is in another order (firing
// order wraps once).
std::vector<std::vector<const Eigen::Vector3f*>> Rings(const PointCloud& scan) {
  std::vector<std::vector<const Eigen::Vector3f*>> rings(1);
  double last = NAN;
  for (const Eigen::Vector3f& p : scan.points) {
    if (!p.allFinite() || p.norm() < kMinRangeM) continue;
    const double azimuth = AzimuthDeg(p);
    if (std::isfinite(last) && std::abs(azimuth - last) > 180.0) rings.emplace_back();
    rings.back().push_back(&p);
    last = azimuth;
  }
  // A wrap's odd few points are no ring; a ring that started off the wrap comes in two parts of
  // one elevation, joined again.
  std::vector<std::vector<const Eigen::Vector3f*>> full;
  std::vector<double> elevations;
  for (auto& r : rings) {
    if (r.size() < 50) continue;
    std::vector<double> e;
    e.reserve(r.size());
    for (const Eigen::Vector3f* p : r) e.push_back(ElevationDeg(*p));
    const double median = Median(std::move(e));
    if (!full.empty() && std::abs(median - elevations.back()) < 0.5 * kMinBeamGapDeg) {
      full.back().insert(full.back().end(), r.begin(), r.end());
      continue;
    }
    full.push_back(std::move(r));
    elevations.push_back(median);
  }
  if (full.size() < 4) full.clear();
  return full;
}

// Each beam's median step of azimuth between its neighbouring points (a lost return makes one
// step of two, which the median ignores).
void AppendAzimuthSteps(std::vector<double> azimuths, std::vector<double>* steps) {
  std::sort(azimuths.begin(), azimuths.end());
  for (size_t i = 1; i < azimuths.size(); ++i) {
    const double d = azimuths[i] - azimuths[i - 1];
    if (d > 1e-4 && d < 15.0) steps->push_back(d);
  }
}

}  // namespace

absl::StatusOr<FittedSensor> FitSensor(const std::vector<PointCloud>& scans,
                                       const std::string& name) {
  FittedSensor fit;
  std::vector<double> elevations, ranges;
  for (const PointCloud& scan : scans) {
    for (const Eigen::Vector3f& p : scan.points) {
      if (!p.allFinite()) continue;
      const double range = p.norm();
      if (!(range > 0.05)) continue;
      ranges.push_back(range);
      ++fit.points;
      if (range >= kMinRangeM) {
        elevations.push_back(ElevationDeg(p));
      }
    }
  }
  if (fit.points < 1000 || elevations.size() < 1000) {
    return absl::InvalidArgumentError(absl::StrCat(
        "the scans hold ", fit.points, " points (", elevations.size(),
        " farther than 2.5 m): too few to fit a sensor to; give more or fuller scans"));
  }
  // Scans stored ring after ring give their beams directly: the number of rings most scans have,
  // each ring's median elevation over those scans.
  std::vector<std::vector<std::vector<const Eigen::Vector3f*>>> rings;
  std::vector<int> ring_counts;
  for (const PointCloud& scan : scans) {
    rings.push_back(Rings(scan));
    if (!rings.back().empty()) ring_counts.push_back(static_cast<int>(rings.back().size()));
  }
  std::vector<double> steps;
  if (ring_counts.size() * 2 >= scans.size()) {
    std::sort(ring_counts.begin(), ring_counts.end());
    int count = ring_counts.front(), best = 0;
    for (size_t i = 0; i < ring_counts.size();) {
      size_t j = i;
      while (j < ring_counts.size() && ring_counts[j] == ring_counts[i]) ++j;
      if (static_cast<int>(j - i) > best) best = static_cast<int>(j - i), count = ring_counts[i];
      i = j;
    }
    std::vector<std::vector<double>> by_ring(count);
    for (const auto& scan_rings : rings) {
      if (static_cast<int>(scan_rings.size()) != count) continue;
      for (int r = 0; r < count; ++r) {
        std::vector<double> e, a;
        for (const Eigen::Vector3f* p : scan_rings[r]) {
          e.push_back(ElevationDeg(*p));
          a.push_back(AzimuthDeg(*p));
        }
        by_ring[r].push_back(Median(e));
        AppendAzimuthSteps(std::move(a), &steps);
      }
    }
    for (const std::vector<double>& e : by_ring) fit.beam_elevations_deg.push_back(Median(e));
    std::sort(fit.beam_elevations_deg.rbegin(), fit.beam_elevations_deg.rend());
  } else {
    fit.beam_elevations_deg = BeamElevations(elevations);
  }
  const size_t steps_from_rings = steps.size();
  const std::vector<double>& beams = fit.beam_elevations_deg;
  if (beams.empty()) return absl::InvalidArgumentError("the points' elevations show no beams");
  const int n = static_cast<int>(beams.size());
  // Rows of equal height from half a row above the top beam to half a row below the bottom one.
  const double row = n > 1 ? (beams.front() - beams.back()) / (n - 1) : 1.0;
  SensorConfig& c = fit.config;
  c.name = name;
  c.height = n;
  c.fov_up_deg = std::round((beams.front() + 0.5 * row) * 100.0) / 100.0;
  c.fov_down_deg = std::round((beams.back() - 0.5 * row) * 100.0) / 100.0;
  for (int i = 0; i < n; ++i) {
    const double centre = c.fov_up_deg - (c.fov_up_deg - c.fov_down_deg) * (i + 0.5) / n;
    const double off = std::abs(beams[i] - centre) / ((c.fov_up_deg - c.fov_down_deg) / n);
    fit.mean_row_offset += off / n;
    fit.max_row_offset = std::max(fit.max_row_offset, off);
  }
  // Azimuth steps, where the rings did not give them: each point taken to its nearest beam.
  for (size_t si = 0; steps_from_rings == 0 && si < scans.size(); ++si) {
    std::vector<std::vector<double>> by_beam(n);
    for (const Eigen::Vector3f& p : scans[si].points) {
      if (!p.allFinite() || p.norm() < kMinRangeM) continue;
      const double e = ElevationDeg(p);
      const auto it = std::min_element(beams.begin(), beams.end(), [e](double a, double b) {
        return std::abs(a - e) < std::abs(b - e);
      });
      if (std::abs(*it - e) > 0.25 * std::max(row, kMinBeamGapDeg)) continue;
      by_beam[it - beams.begin()].push_back(AzimuthDeg(p));
    }
    for (std::vector<double>& azimuths : by_beam) AppendAzimuthSteps(std::move(azimuths), &steps);
  }
  if (steps.empty()) return absl::InvalidArgumentError("no beam shows its azimuth steps");
  fit.azimuth_step_deg = Median(steps);
  c.width = UsualWidth(360.0 / fit.azimuth_step_deg);
  // Ranges: the nearest thousandth and the farthest point, to a decimetre and a metre.
  std::sort(ranges.begin(), ranges.end());
  c.min_range_m = std::floor(ranges[ranges.size() / 1000] * 10.0) / 10.0;
  c.max_range_m = std::ceil(ranges.back());
  // Mount height: the most common height of the points 3-20 m away and below -3 degrees.
  std::vector<int> ground(160, 0);  // 5 cm bins, 0-8 m below the sensor
  int64_t seen = 0;
  for (const PointCloud& scan : scans) {
    for (const Eigen::Vector3f& p : scan.points) {
      const double horizontal = std::hypot(p.x(), p.y());
      if (!p.allFinite() || horizontal < 3.0 || horizontal > 20.0) continue;
      if (std::atan2(p.z(), horizontal) > -3.0 * kDegree) continue;
      const int bin = static_cast<int>(-p.z() / 0.05);
      if (bin >= 0 && bin < 160) ++ground[bin], ++seen;
    }
  }
  const auto mode = std::max_element(ground.begin(), ground.end());
  if (seen >= 1000 && *mode >= seen / 50) {
    fit.mount_height_m = (static_cast<double>(mode - ground.begin()) + 0.5) * 0.05;
  }
  if (absl::Status s = c.Validate(); !s.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("the fitted geometry is not valid: ", s.message()));
  }
  return fit;
}

}  // namespace lidarcast
