/*
 * dfn_sim_impl.h -- the simulator's private state, shared by the IDA driver (driver.c) and
 * battctl's own BDF integrator (bdf.c).  Not part of the kernel's public contract (dfn_sim.h).
 */
#ifndef BC_DFN_SIM_IMPL_H
#define BC_DFN_SIM_IMPL_H

#include <nvector/nvector_serial.h>
#include <sundials/sundials_linearsolver.h>
#include <sundials/sundials_matrix.h>

#include "bc_sundials.h"
#include "dfn_sim.h"
#include "jac_sparse.h"

typedef struct bc_dfn_bdf bc_dfn_bdf;

struct bc_dfn_sim {
    bc_dfn_model m;
    SUNContext ctx;
    void *mem;
    N_Vector yy, yp, id, atolv, ysave, ypsave;
    double *scale;          /* bc_dfn_fd_scales: difference-quotient increment floor */
    double *incfloor;       /* work: increment floor of the current Jacobian */
    double *yrun;           /* BDF path: the state the run started from (for the IDA fallback) */
    double rtol;
    bc_dfn_csc csc;         /* KLU path: pattern and colouring */
    int linsol;
    int analytic;           /* KLU path: analytic (1) or coloured difference-quotient (0) Jacobian */
    int ida_analytic;       /* the same for IDA (0 when IDA is the BDF's fallback) */
    SUNMatrix A;
    SUNLinearSolver LS;
    double t;
    int mode;
    double value;
    int need_ic;
    double limits[BC_DFN_NLIM];
    long stats[BC_DFN_NSTAT];  /* totals before the last IDAReInit */
    bc_err sink;
    int integrator;         /* BC_DFN_INT_IDA or BC_DFN_INT_BDF */
    bc_dfn_bdf *bdf;        /* BDF work space (bdf.c), NULL on the IDA path */
};

/* Row q of the output table from the state y at time t (driver.c). */
void bc_dfn_write_row(const bc_dfn_sim *s, double t, const double *y, double *out, double *out_y, int64_t row);
/* The limit functions g (a limit is crossed when g <= 0) of the state y (driver.c). */
void bc_dfn_limit_values(const bc_dfn_sim *s, const double *y, double *g);
/* The same from the state's voltage [V], SOC and current [A] (all three linear in the state). */
void bc_dfn_limits_of(const bc_dfn_sim *s, double V, double soc, double I, double *g);

/* BDF integrator (bdf.c): work space, and the run with bc_dfn_sim_run's contract. */
int bc_dfn_bdf_new(const bc_dfn_sim *s, bc_dfn_bdf **out, bc_err *err);
void bc_dfn_bdf_free(bc_dfn_bdf *b);
int bc_dfn_bdf_run(bc_dfn_sim *s, int64_t nseg, const double *seg_t, const int *seg_mode, const double *seg_val,
                   int64_t nout, const double *t_out, const double *limits, double *out, double *out_y,
                   int64_t *nrow, int *term, bc_err *err);

#endif /* BC_DFN_SIM_IMPL_H */
