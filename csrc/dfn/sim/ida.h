/*
 * dfn/sim/ida.h -- one SUNDIALS IDA session: set-up, restart after an input change, and the advance
 * over one segment.  The single cell's IDA backend (ida_backend.c) and the parallel cells
 * (dfn/parallel/) are its two clients; nothing else calls IDA's integration functions.
 *
 * Restart: IDAReInit + IDACalcIC at the present input.  A large jump of the input can defeat
 * IDACalcIC's Newton iteration from the old state; then the input is moved there by continuation
 * from the value the present state delivers (8, then 64 equal sub-steps, each a consistent state).
 */
#ifndef BC_DFN_SIM_IDA_H
#define BC_DFN_SIM_IDA_H

#include <stdint.h>

#include <ida/ida.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_linearsolver.h>
#include <sundials/sundials_matrix.h>

#include "core/status.h"
#include "dfn/sim/sim.h"

/* Linear solvers of a session. */
enum { BC_IDA_DENSE = 0, BC_IDA_BAND = 1, BC_IDA_KLU = 2 };

/* What a client DAE gives the session. */
typedef struct bc_ida_spec {
    int64_t n;
    IDAResFn res;
    IDARootFn root;       /* limit functions, crossing zero downwards; NULL: none */
    int nroot;            /* at most 16 */
    void *user;           /* user data of res, root and jac */
    const double *id;     /* n: 1 differential, 0 algebraic */
    const double *atol;   /* n: absolute tolerances */
    double rtol;
    long max_steps;       /* IDASetMaxNumSteps: steps towards one output time */
    int ls;               /* BC_IDA_* */
    int64_t mu, ml;       /* BC_IDA_BAND: half-bandwidths */
    int64_t nnz;          /* BC_IDA_KLU: entries of the pattern the Jacobian function writes */
    IDALsJacFn jac;       /* BC_IDA_KLU: required; otherwise IDA's difference quotients */
    long dq_per_jac;      /* residual evaluations a Jacobian costs beyond IDA's count (coloured DQ) */
} bc_ida_spec;

typedef struct bc_ida {
    void *mem;
    N_Vector yy, yp;      /* wrap the client's state arrays */
    N_Vector id, atolv, ysave, ypsave;
    SUNMatrix A;
    SUNLinearSolver LS;
    long dq_per_jac;
    double rtol;          /* the first step after an input change scales with it (calc_ic) */
    bc_dfn_stats acc;     /* counters of the rounds before the last IDAReInit, and the restarts */
    bc_err sink;          /* SUNDIALS' messages */
} bc_ida;

/* Set up IDA for spec on the client's arrays y, yp (n each, read at set-up). */
int bc_ida_open(bc_ida *s, SUNContext ctx, const bc_ida_spec *spec, double *y, double *yp, bc_err *err);
void bc_ida_close(bc_ida *s);

/* The input value the client's present state delivers (the continuation's start). */
typedef double (*bc_ida_input_fn)(void *user);

/*
 * Restart at time t (the next output or segment end tnext sets the first step) under the input the
 * client's residual reads.  input (NULL: no continuation) points at that input's value, which the
 * continuation moves and restores.  On failure the state is the last consistent one and err names
 * `what`: BC_ESOLVER (t_reached = t) or BC_EINTERNAL.
 */
int bc_ida_restart(bc_ida *s, double t, double tnext, double *input, bc_ida_input_fn now, void *user,
                   const char *what, bc_err *err);

/* Called for every output time reached, with the state at that time in the client's arrays. */
typedef void (*bc_ida_row_fn)(void *ctx, double t);

enum { BC_IDA_END = 0, BC_IDA_ROOT = -1 };  /* beside the bc_status codes (> 0) */

/*
 * From IDA's current time to tend (IDASetStopTime(tend) is set here).  Output times t_out[*k_out..]
 * up to tend are written through row() as they are reached, *k_out advanced past them.  Returns
 * BC_IDA_END (*t = tend), BC_IDA_ROOT (*t = the root's time, *root = the first of the nroot limit
 * functions crossed, -1 if IDA names none), or the error status with err set (`what` names the
 * call; *t = the time of the state IDA returned, its last successful step).  *t holds the present
 * time on entry.
 */
int bc_ida_advance(bc_ida *s, double tend, const double *t_out, int64_t nout, int64_t *k_out, int nroot,
                   bc_ida_row_fn row, void *ctx, const char *what, double *t, int *root, bc_err *err);

/* acc += the session's counters (steps, residual evaluations, Jacobians, Newton iterations, error-test
 * and Newton failures, restarts). */
void bc_ida_add_stats(const bc_ida *s, bc_dfn_stats *acc);

#endif /* BC_DFN_SIM_IDA_H */
