#include "lidarcast/network/caching_cpu_allocator.h"

#include <c10/core/Allocator.h>
#include <c10/core/CPUAllocator.h>
#include <malloc.h>
#include <torch/version.h>

#include <cstdlib>
#include <map>
#include <mutex>
#include <unordered_map>

// LibTorch 2.x made Allocator::allocate non-const and added the pure virtual copy_data (checked
// against 1.13 and 2.6; 2.0-2.2 are assumed to be like 2.6).
#if TORCH_VERSION_MAJOR >= 2
#define LIDARCAST_ALLOCATE_CONST
#else
#define LIDARCAST_ALLOCATE_CONST const
#endif

namespace lidarcast {
namespace {

constexpr size_t kLargeBlock = size_t{1} << 20;
constexpr size_t kAlignment = 64;  // as LibTorch's own CPU allocator

class CachingCpuAllocator final : public c10::Allocator {
 public:
  CachingCpuAllocator(c10::Allocator* fallback, size_t max_cached)
      : fallback_(fallback), max_cached_(max_cached) {}

  c10::DataPtr allocate(size_t n) LIDARCAST_ALLOCATE_CONST override {
    // Small blocks come from the fallback but carry our deleter, so that raw_deleter() is right
    // for every block this allocator hands out.
    if (n < kLargeBlock) {
      void* small = fallback_->raw_allocate(n);
      return {small, small, &Release, c10::Device(c10::DeviceType::CPU)};
    }
    const size_t size = (n + kLargeBlock - 1) / kLargeBlock * kLargeBlock;
    void* ptr = nullptr;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      auto it = free_.find(size);
      if (it != free_.end()) {
        ptr = it->second;
        free_.erase(it);
        cached_ -= size;
        ++hits_;
      } else {
        ++misses_;
      }
    }
    if (ptr == nullptr && posix_memalign(&ptr, kAlignment, size) != 0) {
      throw std::bad_alloc();  // inside LibTorch's allocation path, as its own allocator does
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      sizes_[ptr] = size;
    }
    return {ptr, ptr, &Release, c10::Device(c10::DeviceType::CPU)};
  }

  c10::DeleterFnPtr raw_deleter() const override { return &Release; }
#if TORCH_VERSION_MAJOR >= 2
  void copy_data(void* dest, const void* src, std::size_t count) const override {
    default_copy_data(dest, src, count);
  }
#endif

  size_t ReleaseCached() {
    std::multimap<size_t, void*> blocks;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      blocks.swap(free_);
      cached_ = 0;
    }
    size_t released = 0;
    for (const auto& [size, ptr] : blocks) {
      released += size;
      std::free(ptr);
    }
    return released;
  }

  void SetLimit(size_t max_cached) {
    std::lock_guard<std::mutex> lock(mutex_);
    max_cached_ = max_cached;
  }

  CachingCpuAllocatorStats Stats() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return {cached_, hits_, misses_};
  }

  static CachingCpuAllocator* instance;

 private:
  static void Release(void* ptr) { instance->Free(ptr); }

  void Free(void* ptr) const {
    std::unique_lock<std::mutex> lock(mutex_);
    auto it = sizes_.find(ptr);
    if (it == sizes_.end()) {
      // A small block from the fallback, freed through raw_deleter().
      lock.unlock();
      fallback_->raw_deleter()(ptr);
      return;
    }
    const size_t size = it->second;
    sizes_.erase(it);
    if (cached_ + size > max_cached_) {
      lock.unlock();
      std::free(ptr);
      return;
    }
    free_.emplace(size, ptr);
    cached_ += size;
  }

  c10::Allocator* fallback_;
  size_t max_cached_;
  mutable std::mutex mutex_;
  mutable std::multimap<size_t, void*> free_;
  mutable std::unordered_map<void*, size_t> sizes_;
  mutable size_t cached_ = 0;
  mutable size_t hits_ = 0;
  mutable size_t misses_ = 0;
};

CachingCpuAllocator* CachingCpuAllocator::instance = nullptr;
std::once_flag install_once;

}  // namespace

void InstallCachingCpuAllocator(size_t max_cached_bytes) {
  std::call_once(install_once, [max_cached_bytes] {
    // Never destroyed: tensors may be freed during static destruction.
    CachingCpuAllocator::instance =
        new CachingCpuAllocator(c10::GetCPUAllocator(), max_cached_bytes);
    c10::SetCPUAllocator(CachingCpuAllocator::instance, /*priority=*/100);
  });
}

size_t ReleaseCachingCpuAllocatorCache() {
  if (CachingCpuAllocator::instance == nullptr) return 0;
  const size_t released = CachingCpuAllocator::instance->ReleaseCached();
  malloc_trim(0);  // glibc keeps freed heap memory otherwise
  return released;
}

void SetCachingCpuAllocatorLimit(size_t max_cached_bytes) {
  if (CachingCpuAllocator::instance != nullptr) {
    CachingCpuAllocator::instance->SetLimit(max_cached_bytes);
  }
}

bool CachingCpuAllocatorInstalled() { return CachingCpuAllocator::instance != nullptr; }

CachingCpuAllocatorStats GetCachingCpuAllocatorStats() {
  if (CachingCpuAllocator::instance == nullptr) return {};
  return CachingCpuAllocator::instance->Stats();
}

}  // namespace lidarcast
