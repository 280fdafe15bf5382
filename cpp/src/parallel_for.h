// Parallel loops on one persistent pool of worker threads per process.
//
// The solvers parallelise over video frames. A clip of 51 frames takes a few
// milliseconds per parallel section, and the focal search and the branch choice run
// such sections dozens of times, so starting std::threads for every section (tens of
// microseconds each, plus the first-touch costs of a fresh thread) ate what the
// second core gave. Workers here are started once, on first use; between sections
// they watch for the next one for 200 microseconds, then sleep on a condition variable
// (a wake-up from sleep costs about as much as half a short section).
//
// Why not OpenMP or TBB: libgomp's pool does not survive fork() (a child that uses
// it hangs), and Python users fork (multiprocessing's default start method on Linux
// before Python 3.14); TBB would be a new dependency for every find_package(motionrecon)
// user. This pool re-creates itself in a forked child (pthread_atfork).
//
// The calling thread always works on its own loop, so a loop finishes even when every
// worker is busy with another caller's loop (two Python threads solving at once) or
// when a loop body itself runs a parallel loop: no deadlock, only less parallelism.
#pragma once

#include <functional>

namespace motionrecon::internal {

// The threads a `num_threads` option asks for: 0 means every core; the result is
// in [1, 256].
int ResolveThreads(int num_threads);

// Calls body(i) once for each i in [0, count), on up to `num_threads` threads (the
// caller's included), handing out indices one at a time. Returns when every call has
// returned. If bodies throw, the remaining indices are skipped and the first exception
// is rethrown here.
void ParallelFor(int count, int num_threads, const std::function<void(int)>& body);

// Calls body(begin, end) on `num_threads` contiguous ranges of equal length that
// cover [0, count) (fewer when count is small): for loops whose per-range work
// must not depend on the order in which indices are handed out.
void ParallelForRanges(int count, int num_threads, const std::function<void(int, int)>& body);

// Calls body(begin, end) on contiguous chunks that cover [0, count), about four per
// thread and of at least `min_length` indices, handed out one at a time: a thread that
// joins late or runs slower takes fewer (one range per thread made the caller wait for its
// helper). For loops whose every index's work is its own.
void ParallelForChunks(int count, int num_threads, int min_length, const std::function<void(int, int)>& body);

// How many worker threads the pool has started so far (for tests).
int PoolWorkers();

}  // namespace motionrecon::internal
