/*
 * dfn/bdf/impl.h -- the BDF backend's private state and the functions its files share.
 *
 *   bdf.c     the backend: set-up, the advance over a segment (rows, limits), the operations table
 *   step.c    one step: predictor, corrector, error test, order and step-size selection
 *   newton.c  the iteration matrix (stored dF/dy, refactorisation at a new c0) and the Newton solve
 *   init.c    consistent initialisation after an input change (continuation, the power root)
 *
 * The method is described at the top of bdf.c; linear.h has the linear algebra.
 */
#ifndef BC_DFN_BDF_IMPL_H
#define BC_DFN_BDF_IMPL_H

#include <math.h>
#include <stdint.h>

#include "dfn/bdf/linear.h"
#include "dfn/bdf/vec.h"
#include "dfn/sim/backend.h"

#ifndef BDF_KMAX
#define BDF_KMAX 4        /* highest order (benchmarks/README.md: 38 % fewer steps than order 3 at rtol 1e-8; 5 is no faster) */
#endif
#define BDF_NH (BDF_KMAX + 2)  /* history kept: order k uses k points, its predictor k + 1, raising it k + 2 */
_Static_assert(BDF_NH <= BDF_VEC_MAXNODES, "vec.h combines at most BDF_VEC_MAXNODES states");
#define BDF_EPCON 0.33    /* Newton tolerance in error-test units (IDA's value; here in the max norm) */
#define BDF_DCJ 1.5       /* the matrix is refactorised (from the stored dF/dy) when c0 moves by more than this */
#define BDF_SSREF 0.05    /* rate memory (ss) at least this after such a refactorisation: the first correction
                           * may then pass up to BDF_EPCON / BDF_SSREF tolerances */
#define BDF_CRESET 0.3    /* rate memory reset to 1 (a second iteration) when c0 is off by more than 30 % */
#define BDF_SSJAC 0.2     /* a converged rate above ss = 0.2 (contraction 1/6) asks for a new dF/dy */
#define BDF_ICSLOW 0.5    /* initialisation: a new matrix when a correction is more than half the last */
#define BDF_MSBJ 20       /* steps between new dF/dy at most (CVODE's msbp) */
#define BDF_GROW1 10.0    /* largest step growth at order 1 (no step-ratio limit; 2.4 at order 2, 2 above) */
#define BDF_ESAFE 1.5     /* safety factor on the error estimate (keeps the voltage error within 2x IDA's at
                           * equal rtol on PETLION's case) */
#define BDF_HIC 1e-7      /* consistent-initialisation step [s]: the differential components move by h_ic y'
                           * (below any tolerance); linear.h on its conditioning */
#define BDF_H0FAC 2.0     /* first step after a reset: BDF_H0FAC / ||y'|| */

typedef struct bc_dfn_bdf {
    bc_dfn_backend base;
    bc_dfn_problem *pb;    /* the problem (model, input, tolerances, pattern): the core's */
    double *ys;            /* the core's state array */
    const double *limits;  /* of the present advance */
    bc_dfn_stats st;
    bc_dfn_cplan plan;     /* static condensation of the shells (KLU path; npart 0: none) */
    int64_t n;
    double *hist[BDF_NH];  /* accepted states, hist[0] the newest, at times th[] */
    double th[BDF_NH];
    double hrow[BDF_NH][BC_DFN_NOUT];  /* the output row (V, I, SOC, ...) of each history state */
    int nh;                /* valid history points */
    int k;                 /* order of the next step */
    int klast;             /* order of the last accepted step */
    int nsame;             /* accepted steps since the order last changed */
    double h;              /* next step size [s] */
    double *del, *res;     /* Newton correction and right-hand side */
    double *yp0, *y, *yp, *ypred, *ylow, *hsum, *ewt, *mask, *w1, *w2, *w3, *jval, *ytmp, *ysave, *floor;
    int64_t ndiff;
    double *jsave;         /* dF/dy where it was last computed (full CSC values) */
    int jvalid;            /* jsave holds one */
    sunindextype *mpos;    /* dF/dy' (a constant diagonal): positions in the CSC values, coefficients */
    double *mcoef;
    int64_t nmass;
    bdf_lin lin[2];        /* iteration matrices: [0] the steps', [1] the consistent initialisation's */
    int nsetup;            /* steps since dF/dy was last computed */
    double e_last, h_last; /* error estimate and size of the last accepted step (e_last 0: none) */
    int k_elast;           /* its order */
    double g_prev[BC_DFN_NLIM];
} bc_dfn_bdf;

/* Error weights 1 / (rtol |y_i| + atol_i) at y. */
static inline void bdf_set_ewt(const bc_dfn_bdf *b, const double *y)
{
    const double *restrict av = b->pb->atol, *restrict yy = y;
    double *restrict ewt = b->ewt;
    const double rtol = b->pb->rtol;
    const int64_t n = b->n;
    for (int64_t i = 0; i < n; ++i) ewt[i] = 1.0 / (rtol * fabs(yy[i]) + av[i]);
}

/* out = polynomial through hist[0..m-1] evaluated at t. */
BC_INLINE void bdf_interp(const bc_dfn_bdf *b, int m, double t, double *out)
{
    double w[BDF_NH];
    lagrange(b->th, m, t, w);
    lincomb(b->n, m, b->hist, w, out);
}

/* newton.c: 0 ok, 1 recoverable (singular, residual or derivative not finite), -1 solver error. */
int bdf_setup_matrix(bc_dfn_bdf *b, bdf_lin *L, double c0, const double *y);
int bdf_refactor_at(bc_dfn_bdf *b, double c0);
int bdf_newton(bc_dfn_bdf *b, bdf_lin *L, double c0, const double *hsum, double *y, int maxit, int strict);

/* init.c */
int bdf_ic_solve(bc_dfn_bdf *b);
void bdf_restart_history(bc_dfn_bdf *b, double t, const double *y);
int bdf_reset(bc_dfn_backend *be, double t, double tnext, bc_err *err);

/* step.c: advance from th[0] by at most b->h, not beyond tend.  0 ok, the status (err set) on failure. */
int bdf_step(bc_dfn_bdf *b, double tend, bc_err *err);

#endif /* BC_DFN_BDF_IMPL_H */
