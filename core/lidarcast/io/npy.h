// NumPy .npy files (format 1.0 to 3.0), float32 and int32 in C order, as the reference
// implementation's processed data uses them.
#pragma once

#include <cstdint>
#include <filesystem>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/types/span.h"

namespace lidarcast {

enum class NpyDtype { kFloat32, kInt32 };

struct NpyArray {
  NpyDtype dtype = NpyDtype::kFloat32;
  std::vector<int64_t> shape;
  std::vector<float> f32;    // filled when dtype is kFloat32
  std::vector<int32_t> i32;  // filled when dtype is kInt32
  int64_t element_count() const;
};

absl::StatusOr<NpyArray> ReadNpy(const std::filesystem::path& path);
absl::Status WriteNpy(const std::filesystem::path& path, absl::Span<const int64_t> shape,
                      absl::Span<const float> data);
absl::Status WriteNpy(const std::filesystem::path& path, absl::Span<const int64_t> shape,
                      absl::Span<const int32_t> data);

}  // namespace lidarcast
