// A model repository as Triton and TensorFlow Serving lay one out: DIR/NAME/VERSION/model.lcm,
// VERSION a positive number, and an optional DIR/NAME/config.json with the model's batching
// ({"max_batch_size": 8, "max_queue_delay_us": 0}). A version policy picks which versions of each
// model are served: the latest, all, or specific ones.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace lidarcast::server {

struct VersionPolicy {
  enum class Kind { kLatest, kAll, kSpecific };
  Kind kind = Kind::kLatest;
  std::vector<int64_t> versions;  // kSpecific
};
// "latest", "all" or "specific:3,5".
absl::StatusOr<VersionPolicy> ParseVersionPolicy(absl::string_view text);

// A model's batching from its config.json; a field left out keeps the server's flag.
struct ModelBatching {
  std::optional<int> max_batch_size;
  std::optional<int> max_queue_delay_us;
};

struct RepositoryVersion {
  std::string name;
  int64_t version = 0;
  std::filesystem::path file;  // DIR/NAME/VERSION/model.lcm
  // The file's size and modification time: a failed version is tried again once they change.
  uintmax_t size = 0;
  int64_t modified_ns = 0;
};

struct RepositoryModel {
  std::string name;
  ModelBatching batching;
  std::string config_error;  // a config.json that could not be read (its versions are refused)
  std::vector<RepositoryVersion> versions;  // those the policy picks, ascending
};

// The models under dir (sorted by name) and the versions of each that the policy picks. A
// version folder without model.lcm, or a name that is not a number, is skipped (a copy still in
// progress is usually written elsewhere and moved in).
absl::StatusOr<std::vector<RepositoryModel>> ScanModelRepository(const std::filesystem::path& dir,
                                                                 const VersionPolicy& policy);

}  // namespace lidarcast::server
