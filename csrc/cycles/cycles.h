/*
 * cycles.h -- sampling paths of the drive-cycle Markov chain (battctl.cycles).
 *
 * The chain (thesis eqs. 2.41-2.43) lives on a speed grid sg[0..n_v) (sg[0] = 0) and an
 * acceleration grid ag[0..n_a) (ag[i0] = 0):
 *     P[(iv*n_a + ia)*n_a + ja] = Pr(a_{k+1} = ag[ja] | a_k = ag[ia], v_k in bin iv)
 *     p_off[iv*n_a + ia]        = Pr(vehicle off      | a_k = ag[ia], v_k in bin iv)
 * with the speed update v_{k+1} = max(v_k + a_k dt, 0).  Paths are independent and each draws
 * its uniforms from its own SplitMix64 stream keyed by (seed, path), so results do not depend
 * on the number of paths simulated together or on the thread count.
 */
#ifndef BC_CYCLES_H
#define BC_CYCLES_H

#include <stdint.h>

#include "core/cancel.h"
#include "core/status.h"

typedef struct {
    int n_v, n_a, i0;
    const double *speed_grid;   /* n_v */
    const double *accel_grid;   /* n_a */
    const double *P;            /* n_v * n_a * n_a */
    const double *p_off;        /* n_v * n_a */
    const double *off_states;   /* n_v * n_a, nonzero = vehicle-off may be entered; NULL if unused */
    double dt;
} bc_mc_chain;

/*
 * Simulate n_paths paths of at most max_steps steps.
 *   lengths[p]  (required)  number of speed samples v_0..v_{L-1} of path p (max_steps + 1 if it
 *                           never reached vehicle-off, always so when terminate == 0)
 *   speeds      (optional)  speeds[offsets[p] + k] = v_k for k < lengths[p]
 *   visits      (optional)  visits[p*n_grid + g] = number of off-state visits (steps k >= 1,
 *                           k < max_steps) at a distance <= grid[g] (grid increasing)
 * terminate == 0 ignores p_off and renormalises nothing: rows of P must then be the
 * continuation law P / (1 - p_off).
 * cancel (core/cancel.h; NULL: never), polled between paths and every 65536 steps: BC_EINTR, with
 * lengths[p] = 0 for every path not finished.
 */
int bc_mc_simulate(const bc_mc_chain *ch, uint64_t seed, int64_t n_paths, int64_t max_steps, int terminate,
                   int64_t *lengths, const int64_t *offsets, double *speeds,
                   const double *grid, int64_t n_grid, int64_t *visits, int nthreads, bc_cancel *cancel,
                   bc_err *err);

#endif /* BC_CYCLES_H */
