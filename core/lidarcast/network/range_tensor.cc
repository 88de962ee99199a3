#include "lidarcast/network/range_tensor.h"

#include <ATen/ATen.h>

#include <cstring>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "lidarcast/base/parallel_for.h"
#include "lidarcast/base/status_macros.h"

namespace lidarcast {
namespace {

std::string ShapeOf(const at::Tensor& t) {
  return absl::StrCat("(", absl::StrJoin(t.sizes(), ", "), ")");
}

absl::Status CheckImageShape(const at::Tensor& t, const RangeProjector& projector,
                             absl::string_view what) {
  if (!t.defined() || t.dim() < 2 || t.size(-2) != projector.height() ||
      t.size(-1) != projector.width()) {
    return absl::InvalidArgumentError(
        absl::StrCat(what, " must end in (", projector.height(), ", ", projector.width(), "), got ",
                     t.defined() ? ShapeOf(t) : "an undefined tensor"));
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<at::Tensor> ProjectBatch(const RangeProjector& projector,
                                        absl::Span<const PointCloud* const> clouds, int64_t batch,
                                        int64_t time, int threads) {
  if (batch < 0 || time < 0 || static_cast<int64_t>(clouds.size()) != batch * time) {
    return absl::InvalidArgumentError(absl::StrCat("ProjectBatch: ", clouds.size(),
                                                   " clouds for a batch of ", batch, " x ", time));
  }
  for (size_t i = 0; i < clouds.size(); ++i) {
    if (clouds[i] == nullptr)
      return absl::InvalidArgumentError(absl::StrCat("cloud ", i, " is null"));
  }
  const int64_t h = projector.height();
  const int64_t w = projector.width();
  at::Tensor out = at::empty({batch, time, h, w}, at::kFloat);
  float* data = out.data_ptr<float>();
  ProjectionOptions options;
  options.with_attributes = false;
  internal::ParallelFor(batch * time, threads, 1, [&](int64_t begin, int64_t end, int) {
    RangeImage image;
    for (int64_t i = begin; i < end; ++i) {
      projector.ProjectInto(*clouds[i], &image, options);
      std::memcpy(data + i * h * w, image.range.data(), sizeof(float) * h * w);
    }
  });
  return out;
}

at::Tensor PixelDirectionTensor(const RangeProjector& projector, PixelAnchor anchor) {
  const std::vector<Eigen::Vector3f>& dirs = projector.PixelDirections(anchor);
  at::Tensor out = at::empty({projector.height(), projector.width(), 3}, at::kFloat);
  std::memcpy(out.data_ptr<float>(), static_cast<const void*>(dirs.data()),
              dirs.size() * 3 * sizeof(float));
  return out;
}

absl::StatusOr<at::Tensor> ReprojectTensor(const at::Tensor& range, const at::Tensor& directions) {
  if (!directions.defined() || directions.dim() != 3 || directions.size(2) != 3) {
    return absl::InvalidArgumentError("directions must be (H, W, 3)");
  }
  if (!range.defined() || range.dim() < 2 || range.size(-2) != directions.size(0) ||
      range.size(-1) != directions.size(1)) {
    return absl::InvalidArgumentError(
        absl::StrCat("range ", range.defined() ? ShapeOf(range) : "undefined",
                     " does not end in the directions' (H, W) ", ShapeOf(directions)));
  }
  return range.unsqueeze(-1) * directions.to(range.device(), range.scalar_type());
}

absl::StatusOr<std::vector<PointCloud>> TensorToClouds(const RangeProjector& projector,
                                                       const at::Tensor& range,
                                                       const at::Tensor& mask,
                                                       const ReprojectionOptions& options) {
  LIDARCAST_RETURN_IF_ERROR(CheckImageShape(range, projector, "range"));
  if (mask.defined() && !mask.sizes().equals(range.sizes())) {
    return absl::InvalidArgumentError(
        absl::StrCat("mask ", ShapeOf(mask), " differs from range ", ShapeOf(range)));
  }
  const int64_t pixels = projector.height() * projector.width();
  const at::Tensor r = range.detach().to(at::kCPU, at::kFloat).contiguous();
  const at::Tensor m =
      mask.defined() ? mask.detach().to(at::kCPU, at::kFloat).contiguous() : at::Tensor();
  const int64_t frames = r.numel() / pixels;
  std::vector<PointCloud> clouds(frames);
  const float* rp = r.data_ptr<float>();
  const float* mp = m.defined() ? m.data_ptr<float>() : nullptr;
  for (int64_t f = 0; f < frames; ++f) {
    absl::Span<const float> mask_span;
    if (mp != nullptr) mask_span = absl::MakeConstSpan(mp + f * pixels, pixels);
    clouds[f] =
        projector.Reproject(absl::MakeConstSpan(rp + f * pixels, pixels), mask_span, options);
  }
  return clouds;
}

}  // namespace lidarcast
