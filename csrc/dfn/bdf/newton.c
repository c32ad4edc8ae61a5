/*
 * dfn/bdf/newton.c -- the BDF's iteration matrix and its Newton solve (see impl.h).
 *
 * M = dF/dy + c0 dF/dy' with dF/dy' a constant diagonal: dF/dy is stored (analytic, or coloured
 * difference quotients) and M refactorised from it when c0 moves, without new derivatives.
 */
#include <float.h>
#include <math.h>
#include <string.h>

#include "core/compiler.h"
#include "dfn/bdf/impl.h"

/* L factorised at c0 from the stored dF/dy: M = jsave + c0 dF/dy' (a constant diagonal).  reuse:
 * equilibrate with L's last factors.  0 ok, 1 singular. */
static int factor_at(bc_dfn_bdf *b, bdf_lin *L, double c0, int reuse)
{
    double *restrict val = b->jval;
    const sunindextype *restrict pos = b->mpos;
    const double *restrict coef = b->mcoef;
    const int64_t nm = b->nmass;
    memcpy(val, b->jsave, (size_t)b->pb->csc.nnz * sizeof(double));
    for (int64_t q = 0; q < nm; ++q) val[pos[q]] += c0 * coef[q];
    return bdf_lin_factor(L, b->pb, &b->plan, val, c0, reuse) != 0;
}

/* dF/dy at (y, c0 y + b->hsum) into b->jsave, and L factorised at c0 from it.  0 ok, 1 residual
 * failure or a derivative not finite at this iterate (recoverable), -1 solver error. */
int bdf_setup_matrix(bc_dfn_bdf *b, bdf_lin *L, double c0, const double *y)
{
    const bc_dfn_problem *pb = b->pb;
    const bc_dfn_model *m = &pb->m;
    b->st.jacobian_evals += 1;
    double *jac = b->jsave;
    b->nsetup = 0;
    b->jvalid = 0;
    if (pb->jacobian == BC_DFN_JAC_ANALYTIC) {
        int rc = bc_dfn_jac_analytic(m, &pb->csc, pb->mode, pb->value, 0.0, y, jac);
        if (rc != 0) return rc == 1 ? 1 : -1;  /* 1: not finite at this iterate (recoverable) */
    } else {
        double *yp = b->yp;
        for (int64_t i = 0; i < m->n; ++i) yp[i] = c0 * y[i] + b->hsum[i];
        b->st.residual_evals += 1 + pb->csc.ncolor;
        if (bc_dfn_residual(m, y, yp, pb->mode, pb->value, b->ytmp) != 0) return 1;
        bc_dfn_fd_floor(pb, y, b->floor);
        if (bc_dfn_jac_fd(m, &pb->csc, pb->mode, pb->value, 0.0, y, yp, b->ytmp, b->floor, b->w1, b->w2, b->w3,
                          jac) != 0)
            return 1;
    }
    b->jvalid = 1;
    return factor_at(b, L, c0, 0);
}

/*
 * The steps' matrix at a new c0 from the stored dF/dy: no derivatives, only the factorisation.  The
 * rate memory is kept (not below BDF_SSREF): it measures how far dF/dy has moved since it was
 * computed, which the new c0 does not change.  0 ok, 1 singular.
 */
int bdf_refactor_at(bc_dfn_bdf *b, double c0)
{
    bdf_lin *L = &b->lin[0];
    const double ss = L->ss;
    b->st.refactorizations += 1;
    if (factor_at(b, L, c0, 1) != 0) return 1;
    L->ss = fmax(ss, BDF_SSREF);
    return 0;
}

/*
 * Solve F(t, y, c0 y + hsum) = 0 in place from y (y' is never formed: bc_dfn_residual_h takes c0
 * and hsum).  0 converged, 1 not converged or residual failure (recoverable), -1 linear-solver
 * error.
 */
BC_HOT_CLONES
int bdf_newton(bc_dfn_bdf *b, bdf_lin *L, double c0, const double *hsum, double *y, int maxit, int strict)
{
    const int64_t n = b->n;
    double oldnrm = 0.0, prevn = 0.0;
    const double scale = (L->cjJ != c0) ? 2.0 / (1.0 + c0 / L->cjJ) : 1.0;
    /* the rate remembered from the last solve speaks for this matrix only while c0 is close */
    if (fabs(c0 / L->cjJ - 1.0) > BDF_CRESET && L->ss < 1.0) L->ss = 1.0;
    for (int it = 0; it < maxit; ++it) {
        b->st.residual_evals += 1;
        if (bc_dfn_residual_h(&b->pb->m, y, c0, hsum, b->pb->mode, b->pb->value, b->res) != 0) return 1;
        /* the correction is -scale M^-1 F: solved for F, the sign and scale go into the update (a
         * non-finite F gives a non-finite correction, caught by the norm) */
        if (bdf_lin_solve(L, &b->plan, b->res, b->del) != 0) return 1;
        b->st.newton_iters += 1;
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
             * caller refreshes the matrix) */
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
