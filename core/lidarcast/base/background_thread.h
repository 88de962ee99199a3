// Work that must never take the cores of the work a process is for: a server's model loads and
// warm-ups beside the live sensors' windows.
#pragma once

namespace lidarcast {

// Puts the calling thread in the background for the rest of its life: the lowest CPU priority
// (nice 19: under contention it gets about 1.5% of a core against a thread at the default
// priority, and all of an idle one), which threads it starts inherit, and ParallelFor on it runs
// every block itself (one core at most). Not undone: raising a priority again needs a privilege.
// Returns false where the priority could not be lowered (the ParallelFor bound holds anyway).
bool RunThisThreadInTheBackground();

}  // namespace lidarcast
