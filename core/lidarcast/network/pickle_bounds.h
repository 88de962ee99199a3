// A pickle's opcodes walked before LibTorch's unpickler runs them: every length and memo index a
// pickle declares must fit in the pickle, since the unpickler allocates what it is told (a string
// of 4 GB, a memo table of 2^32 entries) before it finds the bytes missing.
#pragma once

#include "absl/status/status.h"
#include "absl/strings/string_view.h"

namespace lidarcast::internal {

// OK when every length-prefixed argument lies within `pickle` and every memo index is below its
// size; DATA_LOSS naming the first that does not. Opcodes it does not know end the walk (OK):
// the unpickler refuses those itself.
absl::Status CheckPickleBounds(absl::string_view pickle);

}  // namespace lidarcast::internal
