#include "lidarcast/base/background_thread.h"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include "lidarcast/base/parallel_for.h"

namespace lidarcast {

bool RunThisThreadInTheBackground() {
  internal::ParallelForWithoutHelpers() = true;
#if defined(__linux__)
  // On Linux a nice value belongs to the thread (its task id), not to the whole process.
  const auto tid = static_cast<id_t>(syscall(SYS_gettid));
  return setpriority(PRIO_PROCESS, tid, 19) == 0;
#else
  return false;
#endif
}

}  // namespace lidarcast
