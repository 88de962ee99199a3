// The tools' --dataset: a comma-separated list of dataset roots (ROOT with sequences/NN, each
// ROOT or ROOT:SEQUENCES) and recorded drives (a KITTI sequence folder, a folder of .pcd or .ply
// files, a ROS bag), opened as drives with the names reports give them.
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "lidarcast/drive/recorded_drive.h"

namespace lidarcast {

struct ListedDrive {
  std::string name;  // the sequence id, or "root/sequence" when several roots are listed
  std::string root;  // the list item's path
  std::string id;    // the sequence id, or the drive's file or folder name
  RecordedDrive drive;
};

// A root without its own sequence list takes default_sequences (e.g. "08-10").
absl::StatusOr<std::vector<ListedDrive>> OpenDatasetList(const std::string& spec,
                                                         const std::string& default_sequences,
                                                         const DriveOptions& options);

}  // namespace lidarcast
