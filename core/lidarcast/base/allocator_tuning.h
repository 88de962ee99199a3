// How the C library's allocator treats the megabyte buffers of a served window.
#pragma once

namespace lidarcast {

// By default glibc maps every buffer above a threshold (128 KB, raised as it sees larger ones)
// with its own mmap and unmaps it when freed, so each window's range images and candidates
// page-fault in afresh, and concurrent windows fault in each other's way (measured: a batch of
// two windows at 64 x 2048 took 4.6 times one). Buffers up to 32 MB come from the heap instead,
// up to 128 MB of freed memory at the heap's top is kept for the next window, and every thread
// allocates from the one heap (glibc gives threads heaps of their own, "arenas", so that the
// memory one engine thread faulted in would not serve a window on another: the first windows
// of each thread took 3 to 6 times as long). Call once, at the start of main, in processes that
// predict windows. No effect outside glibc.
void TuneAllocatorForWindows();

}  // namespace lidarcast
