#include "lidarcast/window_dataset.h"

#include <cstring>

#include "absl/strings/str_cat.h"
#include "lidarcast/kitti_sequence.h"
#include "lidarcast/range_projector.h"

namespace lidarcast {

absl::StatusOr<WindowDataset> WindowDataset::Load(const std::filesystem::path& root,
                                                  const std::vector<std::string>& sequences,
                                                  const SensorConfig& sensor, int past, int future,
                                                  const std::function<void(int, int)>& progress) {
  absl::StatusOr<RangeProjector> projector = RangeProjector::Create(sensor);
  if (!projector.ok()) return projector.status();
  if (past < 1 || future < 1) return absl::InvalidArgumentError("past and future must be >= 1");
  std::vector<KittiSequence> seqs;
  int total = 0;
  for (const std::string& id : sequences) {
    absl::StatusOr<KittiSequence> s = KittiSequence::Open(root, id);
    if (!s.ok()) return s.status();
    total += s->num_frames();
    seqs.push_back(std::move(*s));
  }
  WindowDataset data;
  data.past_ = past;
  data.future_ = future;
  int done = 0;
  RangeImage image;
  ProjectionOptions options;
  options.with_attributes = false;
  for (size_t q = 0; q < seqs.size(); ++q) {
    const int n = seqs[q].num_frames();
    torch::Tensor frames = torch::empty({n, sensor.height, sensor.width}, torch::kHalf);
    for (int f = 0; f < n; ++f) {
      absl::StatusOr<PointCloud> cloud = seqs[q].Scan(f);
      if (!cloud.ok()) return cloud.status();
      projector->ProjectInto(*cloud, &image, options);
      frames[f].copy_(
          torch::from_blob(image.range.data(), {sensor.height, sensor.width}, torch::kFloat));
      if (progress) progress(++done, total);
    }
    for (int64_t t = 0; t + past + future <= n; ++t)
      data.index_.emplace_back(static_cast<int>(q), t);
    data.frames_.push_back(frames);
  }
  if (data.index_.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("no sequence has the ", past + future, " frames one window needs"));
  }
  return data;
}

WindowSample WindowDataset::Get(int64_t i) const {
  const auto [q, t] = index_[i];
  const torch::Tensor w = frames_[q].narrow(0, t, past_ + future_).to(torch::kFloat);
  return {w.narrow(0, 0, past_), w.narrow(0, past_, future_)};
}

std::pair<torch::Tensor, torch::Tensor> WindowDataset::Batch(
    const std::vector<int64_t>& indices) const {
  std::vector<torch::Tensor> past, future;
  for (int64_t i : indices) {
    WindowSample s = Get(i);
    past.push_back(s.past);
    future.push_back(s.future);
  }
  return {torch::stack(past), torch::stack(future)};
}

}  // namespace lidarcast
