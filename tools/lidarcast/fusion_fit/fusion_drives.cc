#include "lidarcast/fusion_fit/fusion_drives.h"

#include <cstdint>
#include <utility>

#include "absl/strings/str_cat.h"
#include "lidarcast/base/status_macros.h"
#include "lidarcast/cli/progress_bar.h"
#include "lidarcast/fusion_fit/fusion_window.h"

namespace lidarcast {

absl::StatusOr<LoadedDrives> LoadDrives(const std::vector<DriveSpec>& specs,
                                        const DriveOptions& drive_options,
                                        const RangeProjector& projector,
                                        const FusionExampleOptions& examples) {
  constexpr int kWindowFrames = kFusionPastFrames + kFusionFutureFrames;
  LoadedDrives loaded;
  tools::ProgressBar bar("drives", static_cast<int64_t>(specs.size()));
  for (const DriveSpec& s : specs) {
    LIDARCAST_ASSIGN_OR_RETURN(const RecordedDrive recorded,
                               OpenRecordedDrive(s.dir, drive_options));
    LIDARCAST_ASSIGN_OR_RETURN(FusionDrive d, LoadFusionDrive(s.name, recorded, projector));
    if (static_cast<int>(d.ranges.size()) < kWindowFrames) {
      return absl::InvalidArgumentError(
          absl::StrCat("drive ", s.name, " has fewer than ", kWindowFrames, " frames"));
    }
    LIDARCAST_ASSIGN_OR_RETURN(FusionExamples e, CollectFusionExamples(d, projector, examples));
    loaded.drives.push_back(std::move(d));
    loaded.examples.push_back(std::move(e));
    bar.Update(static_cast<int64_t>(loaded.drives.size()), s.name);
  }
  bar.Finish();
  return loaded;
}

}  // namespace lidarcast
