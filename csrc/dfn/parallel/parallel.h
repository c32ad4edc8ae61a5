/*
 * dfn/parallel/parallel.h -- N DFN cells in parallel behind relay switches, as one coupled DAE on
 * SUNDIALS IDA (the session of dfn/sim/ida.h).
 *
 * The connected cells share one terminal voltage V (an algebraic unknown of the DAE), their
 * currents sum to the pack current, and a cell whose switch is open carries no current.  See
 * parallel.c for the equations and the index map.  A run integrates segments of constant pack
 * current and switch configuration; each segment start re-initialises IDA and computes consistent
 * algebraic variables (the split jumps when a switch moves).
 */
#ifndef BC_DFN_PARALLEL_H
#define BC_DFN_PARALLEL_H

#include <stdint.h>

#include "core/status.h"
#include "dfn/model/model.h"
#include "dfn/sim/sim.h"

/* Outputs per row: the shared columns, then each per-cell quantity for cells 0 .. ncell-1. */
#define BC_PAR_OUTPUTS(X) X(T, "time_s") X(V, "voltage_V") X(I, "current_A")
#define BC_PAR_CELL_OUTPUTS(X) X(I, "cell_current_A") X(SOC, "soc") X(DELTA, "film_thickness_m") \
    X(V, "cell_voltage_V")
#define BC_PAR_OUT_ENUM(id, name) BC_PAR_OUT_##id,
#define BC_PAR_CELL_ENUM(id, name) BC_PAR_CELL_##id,
enum { BC_PAR_OUTPUTS(BC_PAR_OUT_ENUM) BC_PAR_OUT_CELLS };
enum { BC_PAR_CELL_OUTPUTS(BC_PAR_CELL_ENUM) BC_PAR_NCELLOUT };
/* Column of cell quantity q (BC_PAR_CELL_*) of cell j. */
static inline int bc_par_col(int ncell, int q, int j) { return BC_PAR_OUT_CELLS + q * ncell + j; }
static inline int bc_par_nout(int ncell) { return BC_PAR_OUT_CELLS + BC_PAR_NCELLOUT * ncell; }

/* Limits on the bus voltage (NaN disables one); termination code k + 1 for limit k. */
#define BC_PAR_LIMITS(X) X(VMIN, "voltage_min") X(VMAX, "voltage_max")
#define BC_PAR_LIM_ENUM(id, name) BC_PAR_LIM_##id,
enum { BC_PAR_LIMITS(BC_PAR_LIM_ENUM) BC_PAR_NLIM };

#define BC_PAR_MAXCELLS 64

extern const char *const bc_par_output_names[BC_PAR_OUT_CELLS];
extern const char *const bc_par_cell_output_names[BC_PAR_NCELLOUT];
extern const char *const bc_par_limit_names[BC_PAR_NLIM];

typedef struct bc_dfn_parallel bc_dfn_parallel;

/* ncell identical cells of model m (each keeps its own state: SOC, film).  KLU when built with it,
 * dense LU otherwise (the bus couples every cell: no narrow band).  max_steps <= 0: the default. */
int bc_dfn_parallel_new(const bc_dfn_model *m, int ncell, double rtol, double atol, long max_steps,
                        bc_dfn_parallel **out, bc_err *err);
void bc_dfn_parallel_free(bc_dfn_parallel *s);

/* Runs poll c between segments and stop with BC_EINTR (rows so far kept); NULL turns it off. */
void bc_dfn_parallel_set_cancel(bc_dfn_parallel *s, bc_cancel *c);
int bc_dfn_parallel_ncell(const bc_dfn_parallel *s);
/* Length of the pack state: ncell * model->n + 1 (the shared voltage V last). */
int64_t bc_dfn_parallel_size(const bc_dfn_parallel *s);
const bc_dfn_model *bc_dfn_parallel_model(const bc_dfn_parallel *s);
double bc_dfn_parallel_time(const bc_dfn_parallel *s);
void bc_dfn_parallel_get_state(const bc_dfn_parallel *s, double *y);
void bc_dfn_parallel_set_state(bc_dfn_parallel *s, double t, const double *y);
/* Every cell at rest at soc[j] with film delta[j * nn ..] (delta NULL: no film). */
void bc_dfn_parallel_rest(bc_dfn_parallel *s, double t, const double *soc, const double *delta);
/* The IDA session's counters (the BDF fields stay 0). */
void bc_dfn_parallel_stats(const bc_dfn_parallel *s, bc_dfn_stats *st);

/* The pack residual (see parallel.c): ncell cells of model m with switches sw[ncell], pack current
 * i0 [A], and V held at v_hold when every switch is open.  Returns the DFN residual's status. */
int bc_dfn_parallel_residual(const bc_dfn_model *m, int ncell, const int *sw, double i0, double v_hold,
                             const double *y, const double *yp, double *res);

/*
 * Integrate nseg segments [seg_t[k], seg_t[k+1]) under pack current seg_I[k] [A] (positive =
 * discharge) with switches seg_sw[k * ncell + j] (nonzero = closed); seg_t[0] is the pack's time.
 * A segment with every switch open must have zero pack current (BC_EVALUE otherwise).  Rows are
 * written at t_out[0..nout) (increasing) into out[row * bc_par_nout(ncell) + q]; a final row at the
 * termination time is added when it is not the last one, so `out` holds nout + 1 rows.  *term is 0
 * at the end of the schedule or k + 1 when limit k (pack voltage) was crossed.  On solver failure:
 * BC_ESOLVER with err->t_reached and the rows written so far.
 */
int bc_dfn_parallel_run(bc_dfn_parallel *s, int64_t nseg, const double *seg_t, const double *seg_I, const int *seg_sw,
                        int64_t nout, const double *t_out, const double *limits, double *out, int64_t *nrow, int *term,
                        bc_err *err);

#endif /* BC_DFN_PARALLEL_H */
