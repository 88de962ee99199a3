// Functions compiled once per instruction set and picked at run time (GCC's and Clang's
// target_clones), so that one binary runs everywhere and uses wider lanes where it can.
#pragma once

// The ifunc resolver of target_clones runs while the program is relocated, before a
// ThreadSanitizer runtime exists, and crashes once instrumented: TSAN builds take the default.
#if defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define LIDARCAST_NO_TARGET_CLONES
#endif
#endif

#ifdef LIDARCAST_NO_TARGET_CLONES
#define LIDARCAST_TARGET_CLONES(...)
#else
#define LIDARCAST_TARGET_CLONES(...) __attribute__((target_clones(__VA_ARGS__)))
#endif
