// Batched range-image operations on LibTorch tensors of shape (B, T, H, W), for the engine and
// for training.
#pragma once

#include <ATen/core/Tensor.h>

#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "lidarcast/geometry/point_cloud.h"
#include "lidarcast/geometry/range_projector.h"

namespace lidarcast {

// Projects batch * time clouds, given batch-major, into a float32 (B, T, H, W) CPU tensor with -1
// at empty pixels, on up to `threads` threads (0: all cores).
absl::StatusOr<at::Tensor> ProjectBatch(const RangeProjector& projector,
                                        absl::Span<const PointCloud* const> clouds, int64_t batch,
                                        int64_t time, int threads = 0);

// Unit rays of all pixels as a float32 (H, W, 3) tensor.
at::Tensor PixelDirectionTensor(const RangeProjector& projector, PixelAnchor anchor);

// (..., H, W) ranges to (..., H, W, 3) points along the rays of `directions` (H, W, 3), on the
// ranges' device; differentiable in the ranges. Invalid pixels are not removed.
absl::StatusOr<at::Tensor> ReprojectTensor(const at::Tensor& range, const at::Tensor& directions);

// One cloud per (b, t), batch-major, of the pixels with range > 0 and, when mask (same shape,
// probabilities) is defined, mask >= options.mask_threshold.
absl::StatusOr<std::vector<PointCloud>> TensorToClouds(const RangeProjector& projector,
                                                       const at::Tensor& range,
                                                       const at::Tensor& mask,
                                                       const ReprojectionOptions& options = {});

}  // namespace lidarcast
