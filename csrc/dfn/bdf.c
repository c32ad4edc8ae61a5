/*
 * bdf.c -- battctl's own integrator for the DFN DAE F(t, y, y') = 0 (residual.c): variable-step,
 * variable-order backward differentiation formulas (orders 1..BDF_KMAX) in Lagrange form, modified
 * Newton with the coloured difference-quotient (or analytic) iteration matrix factorised by KLU
 * (band LU where the build has no KLU), limits located on the step's interpolating polynomial.
 *
 * Why a second integrator beside IDA: the closed-loop work of the thesis changes the input every
 * second, and IDA pays each change with IDAReInit + IDACalcIC + a fresh linear-solver analysis
 * and restarts its step-size ramp; on a 1-Hz drive profile that is most of the time.  Here an
 * input change costs one consistent-initialisation Newton solve, and everything else (history,
 * factorisation, step size) is kept whenever the input is unchanged.  The method is textbook
 * (Brenan, Campbell & Petzold, "Numerical Solution of Initial-Value Problems in DAEs", SIAM 1996,
 * ch. 3; Hairer & Wanner, "Solving ODEs II", sec. III.5 and VI.1):
 *
 *   step t_n -> t_{n+1} = t_n + h at order k, nodes x_0 = t_{n+1}, x_j = t_{n+1-j} (j = 1..k):
 *     y'_{n+1} = sum_j l_j'(x_0) y_{n+1-j}     (l_j: Lagrange basis of the k+1 nodes)
 *     solve F(t_{n+1}, y, c0 y + sum_{j>=1} l_j'(x_0) y_{n+1-j}) = 0 for y,  c0 = l_0'(x_0),
 *     by Newton with the matrix dF/dy + c0 dF/dy': dF/dy' is a constant diagonal, so dF/dy is
 *     stored and the matrix refactorised from it when c0 moves by more than a factor BDF_DCJ (in
 *     between, IDA's correction scaling 2 / (1 + c0/c0_J)); dF/dy itself is recomputed when the
 *     iteration stalls or converges slowly, after BDF_MSBJ steps, or as soon as the measured rate
 *     cannot pass the test by the last allowed iteration;
 *   predictor: the polynomial through t_n .. t_{n-k} extrapolated to t_{n+1};
 *   local error: E = C_k / (1 + C_k) * ||y - y_pred||, C_k the BDF error constants 1/2, 2/9, 3/22,
 *     12/125, 10/137 (Milne's device with equal-step constants), in IDA's weighted RMS norm over
 *     all components (the first step after a reset, whose Taylor predictor has no derivative for
 *     the algebraic ones, over the differential components);
 *   step size: doubled when the error allows 2 h (up to 10x at order 1), cut by 0.5..0.9 when it
 *     asks for less, kept otherwise (so the factorisation survives); where the error grows from
 *     step to step the growth is extrapolated (predictive control, Gustafsson 1994); order:
 *     lowered when the order k-1 estimate is smaller, raised after k+1 steps at order k when the
 *     order k-1 estimate is at least twice the order k one (the solution is smooth enough to pay
 *     for the higher order).
 *
 * Linear algebra: the matrix is row- and column-equilibrated before KLU (and KLU's own scaling
 * off); on the KLU path the particle shells are condensed out first (condense.h: a Thomas solve
 * per particle, KLU on the rest) and the solves read KLU's factors in place (klu_fast.h); the band
 * path keeps the full matrix.
 *
 * Input changes (a new segment value or mode, a restored state): consistent algebraic variables
 * and y' come from one implicit-Euler step of h_ic = BDF_HIC from the previous state (the
 * algebraic components are taken from it, the differential ones kept; (y_ic - y)/h_ic is y'), with
 * continuation of the input in 8, then 64 sub-steps when Newton fails (as the IDA driver).  A
 * power input has two roots of P = V I; a state on the one beyond the maximum-power point
 * (dI/dP < 0) is rejected and the solve restarted from the current the old voltage gives.  The
 * first step uses the Taylor predictor y + h y' (error constant 1/2) and order 1.  An error test
 * or Newton iteration that keeps failing as h shrinks re-solves the algebraic variables the same
 * way and restarts the history.
 */
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "bdf_linear.h"
#include "bdf_vec.h"

/* Tuning, measured on PETLION's case, the 1C discharge and the 1-Hz drive profile of the benchmarks
 * (benchmarks/README.md has the numbers). */
#define BDF_KMAX 3        /* highest order: 5 took more steps than 3 on all three cases */
#define BDF_NH (BDF_KMAX + 2)  /* history kept: order k uses k points, its predictor k + 1, raising it k + 2 */
_Static_assert(BDF_NH <= BDF_VEC_MAXNODES, "bdf_vec.h combines at most BDF_VEC_MAXNODES states");
#define BDF_EPCON 0.33    /* Newton tolerance in error-test units (IDA's value; here in the max norm) */
#define BDF_DCJ 1.5       /* the matrix is refactorised (from the stored dF/dy) when c0 moves by more than
                           * this factor: 1.3-2 within 5 %, 4.1 (a new dF/dy) 20-30 % slower */
#define BDF_SSREF 0.05    /* rate memory (ss) at least this after such a refactorisation (the first
                           * correction passes up to 0.33 / 0.05 = 6.6 tolerances): 0.02-0.05 best */
#define BDF_CRESET 0.3    /* rate memory reset to 1 (a second iteration) when c0 is off by more than 30 % */
#define BDF_SSJAC 0.2     /* a converged rate above ss = 0.2 (contraction 1/6) asks for a new dF/dy */
#define BDF_ICSLOW 0.5   /* initialisation: a new matrix when a correction is more than half the last */
#define BDF_MSBJ 20       /* steps between new dF/dy at most (CVODE's msbp) */
#define BDF_GROW1 10.0    /* largest step growth at order 1 (no step-ratio limit; 2.4 at order 2, 2 above) */
#define BDF_ESAFE 1.5     /* safety factor on the error estimate: 1.0 gave 2-4x IDA's voltage error at
                           * equal rtol on PETLION's case, 1.5 is within 2x for 6 % more time */
#define BDF_HIC 1e-7      /* consistent-initialisation step [s]: the differential components move by
                           * h_ic y' (below any tolerance); bdf_linear.h on its conditioning */
#define BDF_H0FAC 2.0     /* first step after a reset: BDF_H0FAC / ||y'|| (0.5: 12 % slower, 8: error-test
                           * failures) */
#define BDF_MAXSTEPS 500000

static const double bdf_C[6] = { 0.0, 0.5, 2.0 / 9.0, 3.0 / 22.0, 12.0 / 125.0, 10.0 / 137.0 };

struct bc_dfn_bdf {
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
    double *yp0, *y, *yp, *ypred, *ylow, *hsum, *ewt, *mask, *w1, *w2, *w3, *jval, *ytmp;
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
};

void bc_dfn_bdf_free(bc_dfn_bdf *b)
{
    if (b == NULL) return;
    for (int j = 0; j < BDF_NH; ++j) free(b->hist[j]);
    for (int j = 0; j < 2; ++j) bdf_lin_free(&b->lin[j]);
    bc_dfn_cplan_free(&b->plan);
    double *arr[] = { b->del, b->res, b->yp0, b->y, b->yp, b->ypred, b->ylow, b->hsum, b->ewt, b->mask,
                      b->w1, b->w2, b->w3, b->jval, b->ytmp, b->jsave, b->mcoef };
    for (size_t j = 0; j < sizeof arr / sizeof arr[0]; ++j) free(arr[j]);
    free(b->mpos);
    free(b);
}

int bc_dfn_bdf_new(const bc_dfn_sim *s, bc_dfn_bdf **out, bc_err *err)
{
    *out = NULL;
    bc_dfn_bdf *b = (bc_dfn_bdf *)calloc(1, sizeof *b);
    if (b == NULL) return bc_fail(err, BC_ENOMEM, "cannot allocate the BDF work space");
    const int64_t n = s->m.n;
    const size_t sz = (size_t)n * sizeof(double);
    b->n = n;
    int ok = 1;
    for (int j = 0; j < BDF_NH; ++j) ok &= (b->hist[j] = (double *)malloc(sz)) != NULL;
    double **arr[] = { &b->del, &b->res, &b->yp0, &b->y, &b->yp, &b->ypred, &b->ylow, &b->hsum, &b->ewt, &b->mask,
                       &b->w1, &b->w2, &b->w3, &b->ytmp };
    for (size_t j = 0; j < sizeof arr / sizeof arr[0]; ++j) ok &= (*arr[j] = (double *)malloc(sz)) != NULL;
    const size_t nnz = (size_t)(s->csc.nnz > 0 ? s->csc.nnz : 1);
    b->jval = (double *)malloc(nnz * sizeof(double));
    b->jsave = (double *)malloc(nnz * sizeof(double));
    b->mcoef = (double *)malloc(sz);
    b->mpos = (sunindextype *)malloc((size_t)n * sizeof(sunindextype));
    if (ok && b->mpos && b->mcoef) b->nmass = bc_dfn_mass_diag(&s->m, &s->csc, b->mpos, b->mcoef);
    if (!ok || b->jval == NULL || b->jsave == NULL || b->mpos == NULL || b->mcoef == NULL) {
        bc_dfn_bdf_free(b);
        return bc_fail(err, BC_ENOMEM, "cannot allocate the BDF work space");
    }
    if (b->nmass < 0) {
        bc_dfn_bdf_free(b);
        return bc_fail(err, BC_EINTERNAL, "BDF: dF/dy' has an entry outside the Jacobian's pattern");
    }
    /* the shells are condensed out on the KLU path (the plan is empty where the pattern is not
     * the expected one); the band path keeps the full matrix */
    if ((s->linsol == BC_DFN_LS_KLU && bc_dfn_cplan_build(&s->m, &s->csc, &b->plan, err) != BC_OK) ||
        bdf_lin_init(&b->lin[0], s, &b->plan, err) != BC_OK || bdf_lin_init(&b->lin[1], s, &b->plan, err) != BC_OK) {
        bc_dfn_bdf_free(b);
        return err->status;
    }
    bc_dfn_diff_id(&s->m, b->mask);
    for (int64_t i = 0; i < n; ++i) b->ndiff += b->mask[i] != 0.0;
    *out = b;
    return BC_OK;
}

/* ---------------------------------------------------------------- small helpers */

static void set_ewt(const bc_dfn_sim *s, bc_dfn_bdf *b, const double *y)
{
    const double *restrict av = N_VGetArrayPointer(s->atolv), *restrict yy = y;
    double *restrict ewt = b->ewt;
    const double rtol = s->rtol;
    const int64_t n = b->n;
    for (int64_t i = 0; i < n; ++i) ewt[i] = 1.0 / (rtol * fabs(yy[i]) + av[i]);
}

static void predict(bc_dfn_bdf *b, int m, const double *w, const double *d)
{
    double *const *v = b->hist;
    const int64_t n = b->n;
    switch (m) {
    case 2: predict_m(n, 2, v, w, d, b->ypred, b->y, b->hsum); break;
    case 3: predict_m(n, 3, v, w, d, b->ypred, b->y, b->hsum); break;
    case 4: predict_m(n, 4, v, w, d, b->ypred, b->y, b->hsum); break;
    default: predict_m(n, BDF_VEC_MAXNODES, v, w, d, b->ypred, b->y, b->hsum); break;
    }
}

/* out = polynomial through hist[0..m-1] evaluated at t. */
static void interp(const bc_dfn_bdf *b, int m, double t, double *out)
{
    double w[BDF_NH];
    lagrange(b->th, m, t, w);
    lincomb(b->n, m, b->hist, w, out);
}

/* ---------------------------------------------------------------- Newton */

/* L factorised at c0 from the stored dF/dy: M = jsave + c0 dF/dy' (a constant diagonal).  reuse:
 * equilibrate with L's last factors.  0 ok, 1 singular. */
static int factor_at(bc_dfn_sim *s, bc_dfn_bdf *b, bdf_lin *L, double c0, int reuse)
{
    double *restrict val = b->jval;
    const sunindextype *restrict pos = b->mpos;
    const double *restrict coef = b->mcoef;
    const int64_t nm = b->nmass;
    memcpy(val, b->jsave, (size_t)s->csc.nnz * sizeof(double));
    for (int64_t q = 0; q < nm; ++q) val[pos[q]] += c0 * coef[q];
    return bdf_lin_factor(L, s, &b->plan, val, c0, reuse) != 0;
}

/* dF/dy at (y, c0 y + b->hsum) into b->jsave, and L factorised at c0 from it.  0 ok, 1 residual
 * failure or a derivative not finite at this iterate (recoverable), -1 solver error. */
static int setup_matrix(bc_dfn_sim *s, bc_dfn_bdf *b, bdf_lin *L, double c0, const double *y)
{
    const bc_dfn_model *m = &s->m;
    s->stats[2] += 1;
    double *jac = b->jsave;
    b->nsetup = 0;
    b->jvalid = 0;
    if (s->analytic) {
        int rc = bc_dfn_jac_analytic(m, &s->csc, s->mode, s->value, 0.0, y, jac);
        if (rc != 0) return rc == 1 ? 1 : -1;  /* 1: not finite at this iterate (recoverable) */
    } else {
        double *yp = b->yp;
        for (int64_t i = 0; i < m->n; ++i) yp[i] = c0 * y[i] + b->hsum[i];
        s->stats[1] += 1 + s->csc.ncolor;
        if (bc_dfn_residual(m, y, yp, s->mode, s->value, b->ytmp) != 0) return 1;
        const double *av = N_VGetArrayPointer(s->atolv);
        const double sq = 1.4901161193847656e-08;
        for (int64_t k = 0; k < m->n; ++k) {
            double a1 = s->rtol * fabs(y[k]) + av[k], a2 = sq * s->scale[k];
            s->incfloor[k] = a1 > a2 ? a1 : a2;
        }
        if (bc_dfn_jac_fd(m, &s->csc, s->mode, s->value, 0.0, y, yp, b->ytmp, s->incfloor, b->w1, b->w2, b->w3,
                          jac) != 0)
            return 1;
    }
    b->jvalid = 1;
    return factor_at(s, b, L, c0, 0);
}

/*
 * The steps' matrix at a new c0 from the stored dF/dy: no derivatives, only the factorisation.  The
 * rate memory is kept (not below BDF_SSREF): it measures how far dF/dy has moved since it was
 * computed, which the new c0 does not change.  0 ok, 1 singular.
 */
static int refactor_at(bc_dfn_sim *s, bc_dfn_bdf *b, double c0)
{
    bdf_lin *L = &b->lin[0];
    const double ss = L->ss;
    s->stats[8] += 1;
    if (factor_at(s, b, L, c0, 1) != 0) return 1;
    L->ss = fmax(ss, BDF_SSREF);
    return 0;
}

/*
 * Solve F(t, y, c0 y + hsum) = 0 in place from y (y' is never formed: bc_dfn_residual_h takes c0
 * and hsum).  0 converged, 1 not converged or residual failure (recoverable), -1 linear-solver
 * error.
 */
static int newton(bc_dfn_sim *s, bc_dfn_bdf *b, bdf_lin *L, double c0, const double *hsum, double *y, int maxit,
                  int strict)
{
    const int64_t n = b->n;
    double oldnrm = 0.0, prevn = 0.0;
    const double scale = (L->cjJ != c0) ? 2.0 / (1.0 + c0 / L->cjJ) : 1.0;
    /* the rate remembered from the last solve speaks for this matrix only while c0 is close */
    if (fabs(c0 / L->cjJ - 1.0) > BDF_CRESET && L->ss < 1.0) L->ss = 1.0;
    for (int it = 0; it < maxit; ++it) {
        s->stats[1] += 1;
        if (bc_dfn_residual_h(&s->m, y, c0, hsum, s->mode, s->value, b->res) != 0) return 1;
        /* the correction is -scale M^-1 F: solved for F, the sign and scale go into the update (a
         * non-finite F gives a non-finite correction, caught by the norm) */
        if (bdf_lin_solve(L, &b->plan, b->res, b->del) != 0) return 1;
        s->stats[3] += 1;
        /* weighted max norm: with the RMS norm one algebraic component (a potential, which sets
         * the terminal voltage) may lag by sqrt(n) tolerances; 5x the voltage error of IDA */
        /* the max in four lanes: one chain of dependent compares was the loop's bound */
        double mx[4] = { 0.0, 0.0, 0.0, 0.0 };
        int fin[4] = { 1, 1, 1, 1 };  /* a NaN, which the max skips, fails the comparison */
        const double msc = -scale;
        const double *restrict del = b->del;
        double *restrict yy = y;
        const double *restrict ewt = b->ewt;
        int64_t i = 0;
        for (; i + 4 <= n; i += 4)
            for (int l = 0; l < 4; ++l) {
                double d = msc * del[i + l];  /* not stored back: only the update and its norm use it */
                yy[i + l] += d;  /* y' = c0 y + hsum is never formed: the residual takes c0 and hsum */
                double q = fabs(d * ewt[i + l]);
                mx[l] = q > mx[l] ? q : mx[l];  /* not fmax: a libm call in this loop */
                fin[l] &= q <= DBL_MAX;
            }
        for (; i < n; ++i) {
            double d = msc * del[i];
            yy[i] += d;
            double q = fabs(d * ewt[i]);
            mx[0] = q > mx[0] ? q : mx[0];
            fin[0] &= q <= DBL_MAX;
        }
        if (!(fin[0] & fin[1] & fin[2] & fin[3])) return 1;
        double dn = mx[0];
        for (int l = 1; l < 4; ++l) dn = mx[l] > dn ? mx[l] : dn;
        /* initialisation: a matrix that contracts by less than BDF_ICSLOW per iteration is
         * replaced (the caller computes one at this iterate) instead of iterated to the limit */
        if (strict && it >= 2 && dn > BDF_ICSLOW * prevn) return 1;
        prevn = dn;
        if (it == 0) {
            oldnrm = dn;
            if (dn <= 1e-4 * BDF_EPCON) goto converged;
        } else {
            double rate = pow(dn / oldnrm, 1.0 / it);
            if (rate > 0.9) return 1;
            L->ss = rate / (1.0 - rate);
            /* at this rate the test below fails up to the last iteration allowed: give up now (the
             * caller refreshes the matrix); 1C discharge 226 -> 216 iterations, PETLION's 170 -> 155 */
            if (!strict && it + 1 < maxit && L->ss * dn * pow(rate, maxit - 1 - it) > BDF_EPCON) return 1;
        }
        /* strict (initialisation): the last correction itself must be small too; a rate measured
         * on the first two corrections of a far start says little */
        if (L->ss * dn <= BDF_EPCON && (!strict || dn <= BDF_EPCON)) goto converged;
    }
    return 1;
converged:
    return 0;
}

/* ---------------------------------------------------------------- consistent initialisation */

/*
 * Which root of P = V I the consistent state b->y is on.  At a given (differential) state P(I) rises
 * to the cell's maximum power and falls beyond it, so a power has two roots; the cell's is the one
 * where more power draws more current, dI/dP > 0 (the other lies below about half the open-circuit
 * voltage, or at V < 0 with the current against the power's sign).  dy/dP solves M dy/dP = e_I
 * (the input row is V I - P), with M the iteration matrix at b->y.  0 the cell's root, 2 the other,
 * 1 matrix or solve failure (recoverable), -1 solver error.
 */
static int power_branch(bc_dfn_sim *s, bc_dfn_bdf *b, bdf_lin *L, double c0)
{
    const int64_t n = b->n, iI = bc_dfn_i_I(&s->m);
    int st = setup_matrix(s, b, L, c0, b->y);
    if (st != 0) return st < 0 ? -1 : 1;
    memset(b->res, 0, (size_t)n * sizeof(double));
    b->res[iI] = 1.0;
    if (bdf_lin_solve(L, &b->plan, b->res, b->del) != 0) return 1;  /* as in newton: recoverable */
    return b->del[iI] > 0.0 ? 0 : 2;
}

/* One implicit-Euler step of BDF_HIC from s->yy under the current input; on success s->yy holds
 * the consistent state (differential components unchanged) and b->yp0 its derivative.  0 ok,
 * 1 Newton failure (recoverable), 2 (power input) converged to the root of P = V I that is not
 * the cell's (power_branch), -1 solver error. */
static int ic_solve(bc_dfn_sim *s, bc_dfn_bdf *b)
{
    const int64_t n = b->n;
    double *y0 = N_VGetArrayPointer(s->yy);
    const double c0 = 1.0 / BDF_HIC;
    set_ewt(s, b, y0);
    for (int64_t i = 0; i < n; ++i) b->hsum[i] = -c0 * y0[i] * b->mask[i];
    memcpy(b->y, y0, (size_t)n * sizeof(double));
    /* its own matrix, so that the steps' factorisation survives the input change (reusing the
     * last initialisation's matrix cost more Newton iterations than it saved) */
    bdf_lin *L = &b->lin[1];
    int rc = 1;
    for (int attempt = 0; attempt < 4 && rc == 1; ++attempt) {
        int st = setup_matrix(s, b, L, c0, b->y);
        if (st < 0) return -1;
        if (st > 0) return 1;
        rc = newton(s, b, L, c0, b->hsum, b->y, 8, 1);
        if (rc < 0) return -1;
    }
    if (rc != 0) {
        s->stats[6] += 1;
        return 1;
    }
    for (int64_t i = 0; i < n; ++i)
        if (!isfinite(b->y[i])) return 1;
    if (s->mode == BC_DFN_POWER) {
        int br = power_branch(s, b, L, c0);
        if (br != 0) return br;
    }
    for (int64_t i = 0; i < n; ++i)
        if (b->mask[i] == 0.0) y0[i] = b->y[i];
    /* y' of the consistent state from the residual itself: every differential row is m_i y'_i
     * minus terms in y (residual.c), so y'_i = -F_i(y, 0) / (F_i(y, e) - F_i(y, 0)) */
    memset(b->yp, 0, (size_t)n * sizeof(double));
    s->stats[1] += 2;
    if (bc_dfn_residual(&s->m, y0, b->yp, s->mode, s->value, b->res) != 0) return 1;
    memcpy(b->yp, b->mask, (size_t)n * sizeof(double));
    if (bc_dfn_residual(&s->m, y0, b->yp, s->mode, s->value, b->ytmp) != 0) return 1;
    for (int64_t i = 0; i < n; ++i) {
        double mi = b->ytmp[i] - b->res[i];
        b->yp0[i] = (b->mask[i] != 0.0 && mi != 0.0) ? -b->res[i] / mi : 0.0;
        if (!isfinite(b->yp0[i])) return 1;
    }
    return 0;
}

static double input_value(const bc_dfn_sim *s, const double *y, int mode)
{
    double I = y[bc_dfn_i_I(&s->m)], V = bc_dfn_voltage(&s->m, y);
    return mode == BC_DFN_VOLTAGE ? V : (mode == BC_DFN_POWER ? V * I : I);
}

/* The history is the single (consistent) state y at time t; the next step is of order 1. */
static void restart_history(const bc_dfn_sim *s, bc_dfn_bdf *b, double t, const double *y)
{
    bc_dfn_write_row(s, t, y, b->hrow[0], NULL, 0);
    memcpy(b->hist[0], y, (size_t)b->n * sizeof(double));
    b->th[0] = t;
    b->nh = 1;
    b->k = b->klast = 1;
    b->nsame = 0;
    b->e_last = 0.0;
}

/* Restart the history at s->t under (s->mode, s->value). */
static int reset(bc_dfn_sim *s, bc_dfn_bdf *b, double tnext, bc_err *err)
{
    s->stats[5] += 1;
    double target = s->value;
    double *y = N_VGetArrayPointer(s->yy), *y_in = N_VGetArrayPointer(s->ysave);
    memcpy(y_in, y, (size_t)b->n * sizeof(double));
    int st = ic_solve(s, b);
    if (st == 2) {
        /* power on the other root: start from the current the old voltage gives at this power,
         * which lies on the cell's side of the maximum (the voltage rises as the current falls) */
        memcpy(y, y_in, (size_t)b->n * sizeof(double));
        double v_in = bc_dfn_voltage(&s->m, y);
        st = 1;
        if (v_in > 0.0 && isfinite(v_in)) {
            s->mode = BC_DFN_CURRENT;
            s->value = target / v_in;
            st = ic_solve(s, b);
            s->mode = BC_DFN_POWER;
            s->value = target;
            if (st == 0) st = ic_solve(s, b);
            if (st == 2) st = 1;
        }
        if (st == 1) memcpy(y, y_in, (size_t)b->n * sizeof(double));
    }
    for (int nsub = 8; st == 1 && nsub <= 64; nsub *= 8) {
        /* continuation from the value the old state delivers (its algebraic part is consistent
         * with the previous input unless this is the first start) */
        memcpy(y, y_in, (size_t)b->n * sizeof(double));
        double from = input_value(s, y, s->mode);
        if (!isfinite(from)) from = 0.0;
        st = 0;
        for (int k = 1; k <= nsub && st == 0; ++k) {
            s->value = from + (target - from) * (double)k / nsub;
            st = ic_solve(s, b);
            if (st == 2) st = 1;  /* the other power root: try the finer continuation */
        }
        s->value = target;
    }
    if (st != 0) {
        memcpy(y, y_in, (size_t)b->n * sizeof(double));
        bc_fail(err, BC_ESOLVER, "consistent initial conditions: Newton failed under the new input at t = %g s "
                "(input not reachable?)", s->t);
        err->t_reached = s->t;
        return err->status;
    }
    restart_history(s, b, s->t, y);
    set_ewt(s, b, y);
    /* forget the steps' matrix: a run from a given state and input then does not depend on what
     * ran before (snapshot/restore replays exactly); the first step's is factorised from the dF/dy
     * the initialisation just computed, so the rate the initialisation measured with it carries
     * over (as to a refactorisation) */
    b->lin[0].cjJ = 0.0;
    b->lin[0].ss = fmax(b->lin[1].ss, BDF_SSREF);
    double ypn = wrms_diff2(b->yp0, NULL, b->ewt, b->mask, b->n, b->ndiff);
    double span = tnext - s->t;
    double h0 = ypn > 0.0 ? BDF_H0FAC / ypn : span;
    b->h = fmax(fmin(h0, span), 1e-9 * fmax(1.0, span));
    bc_dfn_limit_values(s, y, b->g_prev);
    s->need_ic = 0;
    return BC_OK;
}

/* ---------------------------------------------------------------- one step */

/*
 * An error or a Newton failure that does not go away with h says the last accepted state is not
 * consistent enough (the RMS norms let one algebraic component through): re-solve the algebraic
 * variables at t_n and restart the history there (counted as a restart).
 */
static void reconsist(bc_dfn_sim *s, bc_dfn_bdf *b)
{
    double hkeep = b->h;
    double *y = N_VGetArrayPointer(s->yy);
    memcpy(y, b->hist[0], (size_t)b->n * sizeof(double));
    if (ic_solve(s, b) == 0) {
        restart_history(s, b, b->th[0], y);
        b->h = hkeep;
        s->stats[5] += 1;
    }
}

/*
 * Advance from th[0] by at most b->h, not beyond tend.  On success the new state is hist[0] (the
 * history shifted).  0 ok, BC_ESOLVER (err set) on failure.
 */
static int step(bc_dfn_sim *s, bc_dfn_bdf *b, double tend, bc_err *err)
{
    const int64_t n = b->n;
    int nef = 0, ncf = 0;
    for (;;) {
        const double tn = b->th[0];
        double h = b->h;
        /* land on the segment end in equal pieces of at most ~h (no sliver step at the end) */
        if (tn + h >= tend || tend - (tn + h) < 0.1 * h) {
            h = tend - tn;
        } else {
            double pieces = ceil((tend - tn) / h - 0.1);
            if (pieces <= 4.0) h = (tend - tn) / pieces;
        }
        const double hmin = 1e-12 * fmax(1.0, fabs(tn));
        if (!(h > hmin)) {
            bc_fail(err, BC_ESOLVER, "step size %g s below the minimum at t = %g s (%d error-test and %d Newton "
                    "failures in this step)", h, tn, nef, ncf);
            err->t_reached = tn;
            return err->status;
        }
        const double t1 = tn + h;
        int k = b->k < b->nh ? b->k : b->nh;  /* order k needs k history points */
        double x[BDF_NH + 1], d[BDF_NH + 1];
        x[0] = t1;
        for (int j = 1; j <= k; ++j) x[j] = b->th[j - 1];
        lagrange_d0(x, k + 1, d);
        const double c0 = d[0];
        double kappa;
        int taylor = b->nh < k + 1, low = 0;
        if (!taylor) {  /* the predictor and the history part of y' in one pass */
            double w[BDF_NH];
            lagrange(b->th, k + 1, t1, w);
            predict(b, k + 1, w, d + 1);
            /* and the order k - 1 predictor where the order may be lowered after the step */
            low = b->nsame >= k && k >= 2;
            if (low) interp(b, k, t1, b->ylow);
            kappa = BDF_ESAFE * bdf_C[k] / (1.0 + bdf_C[k]);
        } else {  /* first step after a reset: Taylor predictor */
            lincomb(n, k, b->hist, d + 1, b->hsum);
            for (int64_t i = 0; i < n; ++i) b->ypred[i] = b->y[i] = b->hist[0][i] + h * b->yp0[i];
            kappa = 0.5;
        }
        set_ewt(s, b, b->hist[0]);
        int fresh = 0;
        bdf_lin *L = &b->lin[0];
        if (b->nsetup >= BDF_MSBJ || !b->jvalid) {
            int st = setup_matrix(s, b, L, c0, b->y);
            if (st < 0) goto linfail;
            fresh = st == 0;
            if (st > 0) goto newton_failed;
        } else if (L->cjJ == 0.0 || c0 / L->cjJ > BDF_DCJ || L->cjJ / c0 > BDF_DCJ) {
            if (refactor_at(s, b, c0) != 0) goto newton_failed;
        }
        /* after repeated failures allow a longer (full-Newton) iteration: strongly nonlinear
         * states (a depleted electrolyte at a high current) converge, but slowly */
        const int maxit = ncf >= 2 ? 10 : 4;
        int rc = newton(s, b, L, c0, b->hsum, b->y, maxit, 0);
        if (rc < 0) goto linfail;
        if (rc > 0 && !fresh) {
            memcpy(b->y, b->ypred, (size_t)n * sizeof(double));
            int st = setup_matrix(s, b, L, c0, b->y);
            if (st < 0) goto linfail;
            rc = st > 0 ? 1 : newton(s, b, L, c0, b->hsum, b->y, maxit, 0);
            if (rc < 0) goto linfail;
        }
        if (rc > 0) {
        newton_failed:
            s->stats[6] += 1;
            ++ncf;
            b->h = 0.25 * h;
            if (ncf >= 3) b->k = 1;
            if (ncf == 4) reconsist(s, b);
            continue;
        }
        /* all components once the predictor is a polynomial (as IDA); the Taylor predictor of the
         * first step after a reset has no derivative for the algebraic ones */
        double E, elow = INFINITY;  /* elow: ||y - (order k-1 predictor)||, for the order decision */
        if (taylor) {
            E = kappa * wrms_diff2(b->y, b->ypred, b->ewt, b->mask, n, b->ndiff);
        } else {
            wrms_pair(b->y, b->ypred, low ? b->ylow : NULL, b->ewt, n, &E, &elow);
            E *= kappa;
        }
        if (!(E <= 1.0)) {
            s->stats[4] += 1;
            ++nef;
            double r = isfinite(E) ? 0.9 * pow(E, -1.0 / (k + 1)) : 0.25;
            b->h = h * fmin(0.9, fmax(0.2, r));
            if (nef >= 3) {
                b->k = 1;
                b->h = fmin(b->h, 0.25 * h);
            }
            if (nef == 4) reconsist(s, b);
            continue;
        }
        /* accepted: order and step size for the next step */
        s->stats[0] += 1;
        if (L->ss > BDF_SSJAC && L->ss < 20.0) b->nsetup = BDF_MSBJ;  /* slow: new dF/dy next step */
        b->nsetup += 1;
        int knew = k;
        double Ek = E;
        if (b->nh >= k + 1 && b->nsame >= k) {
            double Ekm1 = INFINITY;
            if (k >= 2) {
                Ekm1 = bdf_C[k - 1] * elow;
            }
            if (k >= 2 && Ekm1 <= Ek) {
                knew = k - 1;
                Ek = Ekm1;
            } else if (k < BDF_KMAX && b->nh >= k + 2 && (k == 1 || Ekm1 >= 2.0 * Ek)) {
                knew = k + 1;
            }
        }
        /* the size follows the error of the order just used (also when the order goes up: that
         * order's error is the smaller one), within the zero-stability limits of variable-step
         * BDF on the step ratio: none at order 1, 1 + sqrt(2) at order 2, 2 above as IDA */
        double hnew = h;
        const int kr = knew < k ? knew : k;
        double r = pow(2.0 * Ek + 1e-4, -1.0 / (kr + 1));
        const double grow = knew == 1 ? BDF_GROW1 : (knew == 2 ? 2.4 : 2.0);
        /* predictive control (Gustafsson 1994; Hairer & Wanner II, IV.8): where the error grows
         * from step to step at this order (the knee of a discharge), extrapolate that growth, so
         * that the size falls ahead of it instead of after an error-test failure (1C: 9 -> 2
         * failures; PETLION's case 155 -> 139 iterations) */
        if (knew == k && b->e_last > 0.0 && b->k_elast == k && Ek > b->e_last) {
            double rp = r * (h / b->h_last) * pow(b->e_last / Ek, 1.0 / (k + 1));
            if (rp < r) r = rp;
        }
        b->e_last = taylor ? 0.0 : Ek;  /* the Taylor step's estimate is over another set of components */
        b->h_last = h;
        b->k_elast = k;
        if (r >= 2.0) hnew = fmin(r, grow) * h;
        else if (r <= 1.0) hnew = h * fmax(0.5, fmin(0.9, r));
        b->nsame = knew == k ? b->nsame + 1 : 0;
        b->k = knew;
        b->klast = k;
        /* a step shortened to end its segment says nothing against the size planned before */
        b->h = (h < b->h && hnew >= h) ? fmax(b->h, hnew) : hnew;
        double *last = b->hist[BDF_NH - 1];
        memmove(b->hist + 1, b->hist, (BDF_NH - 1) * sizeof b->hist[0]);
        memmove(b->th + 1, b->th, (BDF_NH - 1) * sizeof b->th[0]);
        memmove(b->hrow + 1, b->hrow, (BDF_NH - 1) * sizeof b->hrow[0]);
        b->hist[0] = last;
        memcpy(last, b->y, (size_t)n * sizeof(double));
        b->th[0] = t1;
        bc_dfn_write_row(s, t1, last, b->hrow[0], NULL, 0);
        if (b->nh < BDF_NH) ++b->nh;
        return BC_OK;
    }
linfail:
    bc_fail(err, BC_EINTERNAL, "BDF: linear solver failure at t = %g s", b->th[0]);
    err->t_reached = b->th[0];
    return err->status;
}

/* ---------------------------------------------------------------- limits */

/* First crossing of a limit inside (th[1], th[0]]: time and limit index; -1 when none. */
static int find_root(bc_dfn_sim *s, bc_dfn_bdf *b, double *troot)
{
    double g1[BC_DFN_NLIM], g0[BC_DFN_NLIM];
    const double *r0 = b->hrow[0];
    bc_dfn_limits_of(s, r0[BC_DFN_OUT_V], r0[BC_DFN_OUT_SOC], r0[BC_DFN_OUT_I], g1);
    int hit = 0;
    for (int q = 0; q < BC_DFN_NLIM; ++q) hit |= b->g_prev[q] > 0.0 && g1[q] <= 0.0;
    if (!hit) {
        memcpy(b->g_prev, g1, sizeof g1);
        return -1;
    }
    const int m = b->klast + 1 < b->nh ? b->klast + 1 : b->nh;  /* interpolating polynomial of the step */
    /* V, SOC and I are linear in the state: on the polynomial they are the polynomials through their
     * node values, so the search interpolates three numbers instead of the state */
    double nv[BDF_NH], ns[BDF_NH], ni[BDF_NH];
    for (int j = 0; j < m; ++j) {
        nv[j] = b->hrow[j][BC_DFN_OUT_V];
        ns[j] = b->hrow[j][BC_DFN_OUT_SOC];
        ni[j] = b->hrow[j][BC_DFN_OUT_I];
    }
    double tlo = b->th[1], thi = b->th[0];
    memcpy(g0, b->g_prev, sizeof g0);
    const double ttol = 1e-10 * (fabs(thi) + (thi - tlo));
    /* secant steps (kept 5 % inside the bracket) alternating with bisections */
    for (int it = 0; it < 120 && thi - tlo > ttol; ++it) {
        double tm = 0.5 * (tlo + thi);
        if (it % 2 == 0) {
            int qs = -1;
            double best = 0.0;
            for (int q = 0; q < BC_DFN_NLIM; ++q)
                if (g0[q] > 0.0 && g1[q] <= 0.0) {
                    double f = -g1[q] / (g0[q] - g1[q]);
                    if (qs < 0 || f > best) { qs = q; best = f; }
                }
            if (qs >= 0) {
                double a = g0[qs], c = g1[qs];
                tm = thi - c * (thi - tlo) / (c - a);
                double lo = tlo + 0.05 * (thi - tlo), hi = thi - 0.05 * (thi - tlo);
                if (!(tm > lo)) tm = lo;
                if (!(tm < hi)) tm = hi;
            }
        }
        double w[BDF_NH], vm = 0.0, sm = 0.0, im = 0.0, gm[BC_DFN_NLIM];
        lagrange(b->th, m, tm, w);
        for (int j = 0; j < m; ++j) {
            vm += w[j] * nv[j];
            sm += w[j] * ns[j];
            im += w[j] * ni[j];
        }
        bc_dfn_limits_of(s, vm, sm, im, gm);
        int crossed = 0;
        for (int q = 0; q < BC_DFN_NLIM; ++q) crossed |= g0[q] > 0.0 && gm[q] <= 0.0;
        if (crossed) {
            thi = tm;
            memcpy(g1, gm, sizeof gm);
        } else {
            tlo = tm;
            memcpy(g0, gm, sizeof gm);
        }
    }
    int first = -1;
    for (int q = 0; q < BC_DFN_NLIM && first < 0; ++q)
        if (b->g_prev[q] > 0.0 && g1[q] <= 0.0) first = q;
    if (first < 0)
        for (int q = 0; q < BC_DFN_NLIM && first < 0; ++q)
            if (g1[q] <= 0.0) first = q;
    *troot = thi;
    return first;
}

/* ---------------------------------------------------------------- the run */

int bc_dfn_bdf_run(bc_dfn_sim *s, int64_t nseg, const double *seg_t, const int *seg_mode, const double *seg_val,
                   int64_t nout, const double *t_out, const double *limits, double *out, double *out_y,
                   int64_t *nrow, int *term, bc_err *err)
{
    bc_dfn_bdf *b = s->bdf;
    int64_t row = 0, k_out = 0;
    double *y = N_VGetArrayPointer(s->yy);
    *nrow = 0;
    *term = BC_DFN_END;
    for (int q = 0; q < BC_DFN_NLIM; ++q) s->limits[q] = limits[q];
    if (seg_t[0] != s->t) s->need_ic = 1;
    s->t = seg_t[0];
    if (!s->need_ic) {
        /* limits may have changed since the last run: start their crossing test afresh */
        bc_dfn_limit_values(s, y, b->g_prev);
    }
    for (int64_t kseg = 0; kseg < nseg; ++kseg) {
        double tend = seg_t[kseg + 1];
        if (s->need_ic || seg_mode[kseg] != s->mode || seg_val[kseg] != s->value) {
            s->mode = seg_mode[kseg];
            s->value = seg_val[kseg];
            if (reset(s, b, tend, err) != BC_OK) goto done;
        }
        for (int q = 0; q < BC_DFN_NLIM; ++q)
            if (b->g_prev[q] < 0.0) {
                *term = q + 1;
                s->need_ic = 1;
                goto done;
            }
        while (k_out < nout && t_out[k_out] <= s->t) bc_dfn_write_row(s, t_out[k_out++], y, out, out_y, row++);
        long nst = 0;
        while (s->t < tend) {
            if (++nst > BDF_MAXSTEPS) {
                bc_fail(err, BC_ESOLVER, "BDF: more than %d steps in one segment (t = %g s)", BDF_MAXSTEPS, s->t);
                err->t_reached = s->t;
                s->need_ic = 1;
                goto done;
            }
            if (step(s, b, tend, err) != BC_OK) {
                s->need_ic = 1;
                goto done;
            }
            double troot;
            int q = find_root(s, b, &troot);
            double tstop = q >= 0 ? troot : b->th[0];
            const int m = b->klast + 1 < b->nh ? b->klast + 1 : b->nh;
            /* rows inside the step: the scalar outputs (V, I, SOC, mean film, lithium lost) are
             * linear in the state, so without states requested they are interpolated from their
             * values at the step's nodes (b->hrow, computed once per accepted state) instead of
             * interpolating the whole state per row */
            while (k_out < nout && t_out[k_out] <= tstop * (1 + 1e-15)) {
                double tq = t_out[k_out++];
                if (tq >= b->th[0] && out_y == NULL) {
                    memcpy(out + row * BC_DFN_NOUT, b->hrow[0], sizeof b->hrow[0]);
                    out[row++ * BC_DFN_NOUT + BC_DFN_OUT_T] = tq;
                } else if (tq >= b->th[0]) {
                    bc_dfn_write_row(s, tq, b->hist[0], out, out_y, row++);
                } else if (out_y == NULL) {
                    double w[BDF_NH];
                    lagrange(b->th, m, tq, w);
                    double *o = out + row * BC_DFN_NOUT;
                    for (int qq = 0; qq < BC_DFN_NOUT; ++qq) {
                        double v = 0.0;
                        for (int j = 0; j < m; ++j) v += w[j] * b->hrow[j][qq];
                        o[qq] = v;
                    }
                    o[BC_DFN_OUT_T] = tq;
                    ++row;
                } else {
                    interp(b, m, tq, b->ytmp);
                    bc_dfn_write_row(s, tq, b->ytmp, out, out_y, row++);
                }
            }
            if (q >= 0) {
                interp(b, m, troot, y);
                s->t = troot;
                *term = q + 1;
                s->need_ic = 1;
                goto done;
            }
            memcpy(y, b->hist[0], (size_t)b->n * sizeof(double));
            s->t = b->th[0];
        }
        s->t = tend;
    }
done:
    if (row == 0 || out[(row - 1) * BC_DFN_NOUT + BC_DFN_OUT_T] != s->t) bc_dfn_write_row(s, s->t, y, out, out_y, row++);
    *nrow = row;
    return err->status;
}
