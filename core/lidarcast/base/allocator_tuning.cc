#include "lidarcast/base/allocator_tuning.h"

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace lidarcast {

void KeepLargeBuffersInTheHeap() {
#if defined(__GLIBC__)
  mallopt(M_MMAP_THRESHOLD, 64 << 20);
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
#endif
}

}  // namespace lidarcast
