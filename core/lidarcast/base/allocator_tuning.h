// How the C library's allocator treats the megabyte buffers of a served window.
#pragma once

#include <cstddef>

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

// The heap's free bytes (glibc's mallinfo2 fordblks; 0 outside glibc): what a burst of windows
// left behind for the next ones.
size_t FreeHeapBytes();

// Gives the heap's free pages back to the system (glibc's malloc_trim; nothing outside glibc).
// It holds the heap's lock for the milliseconds it runs, so every allocating thread waits: call
// it rarely, and from a thread of normal priority (one the scheduler would leave waiting while
// it holds the lock stalls the others longer).
void ReleaseFreeHeapMemory();

}  // namespace lidarcast
