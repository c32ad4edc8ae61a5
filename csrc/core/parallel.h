/*
 * bc_parallel.h -- a reentrant parallel-for over an index range, on POSIX threads.
 *
 * The number of threads is always an argument (the Python side owns the knob,
 * battctl.set_num_threads / BATTCTL_NUM_THREADS); nothing here keeps global state.
 * Each chunk's task returns a bc_status; the first non-zero status is returned.
 */
#ifndef BC_PARALLEL_H
#define BC_PARALLEL_H

#include <stdint.h>

typedef int (*bc_range_fn)(void *ctx, int64_t begin, int64_t end);

/*
 * Split [0, n) into at most `nthreads` contiguous chunks of at least `min_chunk`
 * items and run `fn` on each.  nthreads <= 1 (or a small n) runs inline.
 */
int bc_parallel_for(int nthreads, int64_t n, int64_t min_chunk, bc_range_fn fn, void *ctx);

/*
 * The same with dynamic scheduling, for loops whose items differ in cost: the threads take chunks
 * of `chunk` items from a shared counter until [0, n) is done, so none waits for another's
 * expensive half.  `fn` sees many small ranges (poll for cancellation on the item index, not on
 * the position inside a range).  After a non-zero status no new chunk starts.
 */
int bc_parallel_for_dynamic(int nthreads, int64_t n, int64_t chunk, bc_range_fn fn, void *ctx);

/*
 * Prepare phase `phase` of bc_parallel_phases (called by one thread while the others wait):
 * BC_OK runs it; any other status stops the loop and is returned.
 */
typedef int (*bc_phase_fn)(void *ctx, int64_t phase);

/*
 * `nphase` parallel-for loops over [0, n) in sequence, on one team of threads created once:
 * before each phase `prepare` runs on one thread, then every thread runs `fn` on its fixed
 * contiguous share (as bc_parallel_for splits it), then all meet.  For many short phases (a DP
 * step of a few ms) this keeps each thread on its core, where creating threads per phase lets
 * the scheduler run them one after the other.  The first non-zero status (of `prepare` or of a
 * share of the phase before) ends the loop; it is returned, and `prepare` is not called again.
 */
int bc_parallel_phases(int nthreads, int64_t nphase, int64_t n, int64_t min_chunk, bc_range_fn fn,
                       bc_phase_fn prepare, void *ctx);

#endif /* BC_PARALLEL_H */
