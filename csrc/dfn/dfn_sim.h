/*
 * dfn_sim.h -- a DFN simulator that keeps its state (and its IDA memory) in C.
 *
 * A run integrates a schedule of constant-input segments (current, voltage or power),
 * writes the outputs at the requested times, and stops at the first limit crossed
 * (voltage, SOC, |I| taper) -- a termination reason, not an error.  An input may jump between
 * segments: the integrator then computes consistent algebraic variables (IDA: IDAReInit +
 * IDACalcIC; battctl's BDF, bdf.c: one implicit-Euler solve of 1e-7 s) and restarts its history.
 */
#ifndef BC_DFN_SIM_H
#define BC_DFN_SIM_H

#include <stdint.h>

#include "bc_status.h"
#include "dfn_model.h"

/* Scalar outputs per row. */
enum { BC_DFN_OUT_T = 0, BC_DFN_OUT_V, BC_DFN_OUT_I, BC_DFN_OUT_SOC, BC_DFN_OUT_DELTA, BC_DFN_OUT_LILOST,
       BC_DFN_NOUT };

/* Limits (a NaN disables one) and the termination codes they produce. */
enum { BC_DFN_LIM_VMIN = 0, BC_DFN_LIM_VMAX, BC_DFN_LIM_SOCMIN, BC_DFN_LIM_SOCMAX, BC_DFN_LIM_IMIN, BC_DFN_NLIM };
enum { BC_DFN_END = 0 /* end of schedule; limit k gives code k + 1 */ };

enum { BC_DFN_NSTAT = 9 };  /* steps, residual evals (incl. Jacobian DQ), Jacobian evals, Newton iters,
                               error-test failures, re-initialisations, Newton convergence failures,
                               runs the BDF handed to IDA after failing, the BDF's refactorisations
                               from a stored Jacobian at a new c0 */

typedef struct bc_dfn_sim bc_dfn_sim;

/* Linear solvers: band LU with IDA's difference quotients (the BDF integrator fills the band from
 * the coloured sparse difference quotients), KLU with a coloured sparse
 * difference-quotient Jacobian (jac_sparse.h), or KLU with the analytic Jacobian (jacobian.c). */
enum { BC_DFN_LS_BAND = 0, BC_DFN_LS_KLU = 1, BC_DFN_LS_KLU_ANALYTIC = 2 };

/* Integrators: SUNDIALS IDA, or battctl's own variable-step variable-order BDF (bdf.c). */
enum { BC_DFN_INT_IDA = 0, BC_DFN_INT_BDF = 1 };

int bc_dfn_sim_new(const bc_dfn_params *p, int nn, int ns, int np, int nr_n, int nr_p, double rtol, double atol,
                   int linsol, int integrator, bc_dfn_sim **out, bc_err *err);
void bc_dfn_sim_free(bc_dfn_sim *s);

const bc_dfn_model *bc_dfn_sim_model(const bc_dfn_sim *s);
double bc_dfn_sim_time(const bc_dfn_sim *s);
/* Spatially averaged film thickness of the current state [m]. */
double bc_dfn_sim_mean_delta(const bc_dfn_sim *s);
/* Copy the state vector (length model->n) out / in.  Setting a state schedules a consistent IC. */
void bc_dfn_sim_get_state(const bc_dfn_sim *s, double *y);
void bc_dfn_sim_set_state(bc_dfn_sim *s, double t, const double *y);
/* Rest at `soc` (film thicknesses delta[nn] or NULL), time t. */
void bc_dfn_sim_rest(bc_dfn_sim *s, double t, double soc, const double *delta);
void bc_dfn_sim_stats(const bc_dfn_sim *s, long *stats);

/*
 * Integrate nseg segments [seg_t[k], seg_t[k+1]) with input (seg_mode[k], seg_val[k]); seg_t[0] is
 * the simulator's time.  Rows are written at the times t_out[0..nout) (increasing, inside the
 * schedule) into out[(row) * BC_DFN_NOUT + q] and, if out_y is not NULL, the state into
 * out_y[row * n ...]; a final row is added at the termination time when it is not already the last
 * row, so the buffers hold nout + 1 rows.  *nrow receives the rows written, *term the termination
 * code.  On solver failure: BC_ESOLVER with err->t_reached and the rows written so far.
 */
int bc_dfn_sim_run(bc_dfn_sim *s, int64_t nseg, const double *seg_t, const int *seg_mode, const double *seg_val,
                   int64_t nout, const double *t_out, const double *limits, double *out, double *out_y,
                   int64_t *nrow, int *term, bc_err *err);

#endif /* BC_DFN_SIM_H */
