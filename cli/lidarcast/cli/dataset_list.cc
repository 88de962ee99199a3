#include "lidarcast/cli/dataset_list.h"

#include <filesystem>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/io/kitti_sequence.h"

namespace lidarcast {
namespace {

namespace fs = std::filesystem;

// The last component of a root ("a/b/" -> "b").
std::string RootName(const fs::path& root) {
  fs::path p = root.lexically_normal();
  if (p.filename().empty()) p = p.parent_path();
  return p.filename().string();
}

struct DatasetSpec {
  fs::path root;
  std::vector<std::string> sequences;  // for a root with sequences/
  bool named = false;                  // the sequences were given with the root
};

// "ROOT[:SEQUENCES],ROOT[:SEQUENCES],..." (a colon followed by a sequence list ends a root).
absl::StatusOr<std::vector<DatasetSpec>> ParseDatasets(const std::string& spec,
                                                       const std::string& default_sequences) {
  std::vector<DatasetSpec> out;
  for (absl::string_view item : absl::StrSplit(spec, ',', absl::SkipEmpty())) {
    std::string root(item), sequences = default_sequences;
    const size_t colon = root.rfind(':');
    const bool named = colon != std::string::npos && colon + 1 < root.size();
    if (named) {
      sequences = root.substr(colon + 1);
      root = root.substr(0, colon);
    }
    if (root.empty()) return absl::InvalidArgumentError(absl::StrCat("--dataset: '", item, "'"));
    LIDARCAST_ASSIGN_OR_RETURN(std::vector<std::string> ids, ParseSequenceList(sequences));
    out.push_back({root, std::move(ids), named});
  }
  if (out.empty()) return absl::InvalidArgumentError("--dataset is required (see --help)");
  return out;
}

}  // namespace

absl::StatusOr<std::vector<ListedDrive>> OpenDatasetList(const std::string& spec,
                                                         const std::string& default_sequences,
                                                         const DriveOptions& options) {
  LIDARCAST_ASSIGN_OR_RETURN(const std::vector<DatasetSpec> datasets,
                             ParseDatasets(spec, default_sequences));
  std::vector<ListedDrive> out;
  for (const DatasetSpec& ds : datasets) {
    // A root with sequences/ gives its sequences; any other path is one drive.
    const bool has_sequences = fs::is_directory(ds.root / "sequences");
    LIDARCAST_ASSIGN_OR_RETURN(
        std::vector<NamedDrive> drives,
        OpenDrives(ds.root, has_sequences || ds.named ? ds.sequences : std::vector<std::string>{},
                   options));
    for (NamedDrive& named : drives) {
      std::string name = datasets.size() == 1 || !has_sequences
                             ? named.id
                             : absl::StrCat(RootName(ds.root), "/", named.id);
      out.push_back({std::move(name), ds.root.string(), named.id, std::move(named.drive)});
    }
  }
  return out;
}

}  // namespace lidarcast
