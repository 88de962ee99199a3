#include "lidarcast/drive/transform_buffer.h"

#include <Eigen/Geometry>
#include <algorithm>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace lidarcast {
namespace {

// Far deeper than any robot's TF tree; a longer chain is a loop.
constexpr int kMaxChain = 64;

Pose Interpolate(const Pose& a, const Pose& b, double t) {
  const Eigen::Quaterniond qa(a.rotation()), qb(b.rotation());
  Pose out = Pose::Identity();
  out.linear() = qa.slerp(t, qb).toRotationMatrix();
  out.translation() = (1 - t) * a.translation() + t * b.translation();
  return out;
}

}  // namespace

absl::Status TransformBuffer::Add(const std::string& parent, const std::string& child,
                                  int64_t stamp_us, const Pose& child_in_parent, bool is_static) {
  if (parent.empty() || child.empty() || parent == child) {
    return absl::InvalidArgumentError(
        absl::StrCat("a transform from '", parent, "' to '", child, "'"));
  }
  auto [it, added] = links_.try_emplace(child);
  Link& link = it->second;
  if (added) {
    link.parent = parent;
    link.is_static = is_static;
  } else if (link.parent != parent) {
    return absl::InvalidArgumentError(absl::StrCat("frame '", child, "' has two parents, '",
                                                   link.parent, "' and '", parent, "'"));
  }
  if (is_static) {
    link.is_static = true;
    link.samples.assign(1, {stamp_us, child_in_parent});
    return absl::OkStatus();
  }
  const auto later =
      std::upper_bound(link.samples.begin(), link.samples.end(), stamp_us,
                       [](int64_t t, const std::pair<int64_t, Pose>& s) { return t < s.first; });
  link.samples.insert(later, {stamp_us, child_in_parent});
  return absl::OkStatus();
}

absl::StatusOr<Pose> TransformBuffer::At(const std::string& child, const Link& link,
                                         int64_t stamp_us) const {
  if (link.is_static) return link.samples.front().second;
  const auto& samples = link.samples;
  const auto after = std::lower_bound(samples.begin(), samples.end(), stamp_us,
                                      [](const auto& s, int64_t t) { return s.first < t; });
  if (after != samples.end() && after->first == stamp_us) return after->second;
  if (after == samples.begin() || after == samples.end()) {
    const auto& nearest = after == samples.end() ? samples.back() : samples.front();
    if (std::abs(nearest.first - stamp_us) <= tolerance_us_) return nearest.second;
    return absl::NotFoundError(absl::StrCat("no transform from '", link.parent, "' to '", child,
                                            "' at ", stamp_us * 1e-6, " s: it is known from ",
                                            samples.front().first * 1e-6, " to ",
                                            samples.back().first * 1e-6, " s"));
  }
  const auto before = after - 1;
  const double t = static_cast<double>(stamp_us - before->first) /
                   static_cast<double>(after->first - before->first);
  return Interpolate(before->second, after->second, t);
}

absl::StatusOr<Pose> TransformBuffer::ToRoot(const std::string& frame, int64_t stamp_us,
                                             std::string* root) const {
  Pose pose = Pose::Identity();
  std::string at = frame;
  for (int depth = 0; depth < kMaxChain; ++depth) {
    const auto it = links_.find(at);
    if (it == links_.end()) {
      *root = at;
      return pose;
    }
    absl::StatusOr<Pose> link = At(at, it->second, stamp_us);
    if (!link.ok()) return link.status();
    pose = *link * pose;
    at = it->second.parent;
  }
  return absl::InvalidArgumentError(
      absl::StrCat("the chain above frame '", frame, "' is a loop or over ", kMaxChain, " long"));
}

absl::StatusOr<Pose> TransformBuffer::Lookup(const std::string& fixed, const std::string& frame,
                                             int64_t stamp_us) const {
  std::string frame_root, fixed_root;
  absl::StatusOr<Pose> frame_in_root = ToRoot(frame, stamp_us, &frame_root);
  if (!frame_in_root.ok()) return frame_in_root.status();
  absl::StatusOr<Pose> fixed_in_root = ToRoot(fixed, stamp_us, &fixed_root);
  if (!fixed_in_root.ok()) return fixed_in_root.status();
  if (frame_root != fixed_root) {
    return absl::NotFoundError(absl::StrCat("frames '", fixed, "' and '", frame,
                                            "' are not connected (their chains end in '",
                                            fixed_root, "' and '", frame_root, "')"));
  }
  return fixed_in_root->inverse(Eigen::Isometry) * *frame_in_root;
}

std::string TransformBuffer::Root(const std::string& frame) const {
  std::string at = frame;
  for (int depth = 0; depth < kMaxChain; ++depth) {
    const auto it = links_.find(at);
    if (it == links_.end()) break;
    at = it->second.parent;
  }
  return at;
}

}  // namespace lidarcast
