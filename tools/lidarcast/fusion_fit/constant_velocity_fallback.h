// A selector that loses to constant velocity leave-one-drive-out is not served: the model written
// answers every window slower than kMaxConstantVelocityBelowM a frame (that is, every window)
// with constant velocity's points alone.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "lidarcast/fusion_fit/fusion_lodo.h"
#include "lidarcast/fusion_fit/train_fusion_options.h"

namespace lidarcast {

// Where the selector's mean over all windows is above constant velocity's, e.g. "0.500 against
// 0.400 with poses, 0.700 against 0.600 by ICP"; empty where it is nowhere (a motion source
// without windows is skipped).
std::string WhereConstantVelocityWins(const LodoResults& lodo);

// Where constant velocity wins, sets served->cv_below to kMaxConstantVelocityBelowM and returns
// what lodo.md says of it (else ""); sets report's fallback_to_constant_velocity either way.
std::string FallBackWhereConstantVelocityWins(const LodoResults& lodo, TrainingSettings* served,
                                              nlohmann::json* report);

}  // namespace lidarcast
