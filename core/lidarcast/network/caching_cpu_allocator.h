// A caching allocator for LibTorch's large CPU tensors. A TCNet forward at 64 x 2048 allocates
// tensors of 40-90 MB; glibc serves those with fresh mmaps, and faulting their pages in costs
// more than a third of the forward. Caching freed blocks by size lets every forward after the
// first reuse the memory of the one before.
#pragma once

#include <cstddef>

namespace lidarcast {

struct CachingCpuAllocatorStats {
  size_t cached_bytes = 0;  // free blocks held for reuse
  size_t hits = 0;          // allocations served from the cache
  size_t misses = 0;        // large allocations that needed new memory
};

// Installs the allocator process-wide for CPU tensors (idempotent). Blocks of at least 1 MiB are
// cached, up to `max_cached_bytes` in total; smaller ones go to LibTorch's default allocator.
void InstallCachingCpuAllocator(size_t max_cached_bytes = size_t{8} << 30);
bool CachingCpuAllocatorInstalled();
// Frees every cached block (and trims glibc's heap); returns the bytes the cache held. A server
// calls it after its warm-up, which touches every batch size once.
size_t ReleaseCachingCpuAllocatorCache();
// Bounds the cache from now on (blocks freed beyond it go back to the system).
void SetCachingCpuAllocatorLimit(size_t max_cached_bytes);
CachingCpuAllocatorStats GetCachingCpuAllocatorStats();

}  // namespace lidarcast
