/*
 * dfn/bdf/step.c -- one step of the BDF (see bdf.c's header for the method): predictor, corrector,
 * error test, and the order and step size of the next step.
 */
#include <math.h>
#include <string.h>

#include "core/compiler.h"
#include "dfn/bdf/impl.h"

/* BDF error constants C_k (equal steps), k = 1..5. */
static const double bdf_C[6] = { 0.0, 0.5, 2.0 / 9.0, 3.0 / 22.0, 12.0 / 125.0, 10.0 / 137.0 };

/*
 * An error or a Newton failure that does not go away with h says the last accepted state is not
 * consistent enough (the RMS norms let one algebraic component through): re-solve the algebraic
 * variables at t_n and restart the history there (counted as a restart).  0 done or not possible
 * (the step goes on shrinking from the old history), -1 a linear-solver error.
 */
static int reconsist(bc_dfn_bdf *b)
{
    double hkeep = b->h;
    double *y = b->ys;
    memcpy(y, b->hist[0], (size_t)b->n * sizeof(double));
    int st = bdf_ic_solve(b);
    if (st < 0) return -1;
    if (st == 0) {
        bdf_restart_history(b, b->th[0], y);
        b->h = hkeep;
        b->st.restarts += 1;
    }
    return 0;
}

/*
 * The corrector from the predicted b->y at c0: the steps' matrix is computed when it is due (or
 * refactorised at the new c0), and a Newton iteration that fails on an old matrix is repeated once
 * with a new one.  0 converged, 1 not converged (recoverable), -1 linear-solver error.
 */
static int correct(bc_dfn_bdf *b, double c0, int ncf)
{
    bdf_lin *L = &b->lin[0];
    int fresh = 0;
    if (b->nsetup >= BDF_MSBJ || !b->jvalid) {
        int st = bdf_setup_matrix(b, L, c0, b->y);
        if (st != 0) return st;
        fresh = 1;
    } else if (L->cjJ == 0.0 || c0 / L->cjJ > BDF_DCJ || L->cjJ / c0 > BDF_DCJ) {
        if (bdf_refactor_at(b, c0) != 0) return 1;
    }
    /* after repeated failures allow a longer (full-Newton) iteration: strongly nonlinear states (a
     * depleted electrolyte at a high current) converge, but slowly */
    const int maxit = ncf >= 2 ? 10 : 4;
    int rc = bdf_newton(b, L, c0, b->hsum, b->y, maxit, 0);
    if (rc > 0 && !fresh) {
        memcpy(b->y, b->ypred, (size_t)b->n * sizeof(double));
        int st = bdf_setup_matrix(b, L, c0, b->y);
        if (st != 0) return st;
        rc = bdf_newton(b, L, c0, b->hsum, b->y, maxit, 0);
    }
    return rc;
}

/* The order and size of the next step after an accepted step of order k and size h with (scaled)
 * error E (elow: the unscaled distance to the order k - 1 predictor, INFINITY if not computed). */
static void next_order_and_size(bc_dfn_bdf *b, int k, double h, double E, double elow, int taylor)
{
    int knew = k;
    double Ek = E;
    if (b->nh >= k + 1 && b->nsame >= k) {
        double Ekm1 = k >= 2 ? bdf_C[k - 1] * elow : INFINITY;
        if (k >= 2 && Ekm1 <= Ek) {
            knew = k - 1;
            Ek = Ekm1;
        } else if (k < BDF_KMAX && b->nh >= k + 2 && (k == 1 || Ekm1 >= 2.0 * Ek)) {
            knew = k + 1;
        }
    }
    /* the size follows the error of the order just used (also when the order goes up: that order's
     * error is the smaller one), within the zero-stability limits of variable-step BDF on the step
     * ratio: none at order 1, 1 + sqrt(2) at order 2, 2 above as IDA */
    double hnew = h;
    const int kr = knew < k ? knew : k;
    double r = pow(2.0 * Ek + 1e-4, -1.0 / (kr + 1));
    const double grow = knew == 1 ? BDF_GROW1 : (knew == 2 ? 2.4 : 2.0);
    /* predictive control (Gustafsson 1994; Hairer & Wanner II, IV.8): where the error grows from step
     * to step at this order (the knee of a discharge), extrapolate that growth, so that the size
     * falls ahead of it instead of after an error-test failure */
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
}

/* Shift the accepted state b->y at t1 into the history (hist[0] the newest). */
static void push_history(bc_dfn_bdf *b, double t1)
{
    double *last = b->hist[BDF_NH - 1];
    memmove(b->hist + 1, b->hist, (BDF_NH - 1) * sizeof b->hist[0]);
    memmove(b->th + 1, b->th, (BDF_NH - 1) * sizeof b->th[0]);
    memmove(b->hrow + 1, b->hrow, (BDF_NH - 1) * sizeof b->hrow[0]);
    b->hist[0] = last;
    memcpy(last, b->y, (size_t)b->n * sizeof(double));
    b->th[0] = t1;
    bc_dfn_output_row(&b->pb->m, t1, last, b->hrow[0]);
    if (b->nh < BDF_NH) ++b->nh;
}

static int linear_failure(const bc_dfn_bdf *b, bc_err *err)
{
    bc_fail(err, BC_EINTERNAL, "BDF: linear solver failure at t = %g s", b->th[0]);
    err->t_reached = b->th[0];
    return err->status;
}

BC_HOT_CLONES
int bdf_step(bc_dfn_bdf *b, double tend, bc_err *err)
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
            predict(n, k + 1, b->hist, w, d + 1, b->ypred, b->y, b->hsum);
            /* and the order k - 1 predictor where the order may be lowered after the step */
            low = b->nsame >= k && k >= 2;
            if (low) bdf_interp(b, k, t1, b->ylow);
            kappa = BDF_ESAFE * bdf_C[k] / (1.0 + bdf_C[k]);
        } else {  /* first step after a reset: Taylor predictor */
            lincomb(n, k, b->hist, d + 1, b->hsum);
            for (int64_t i = 0; i < n; ++i) b->ypred[i] = b->y[i] = b->hist[0][i] + h * b->yp0[i];
            kappa = 0.5;
        }
        bdf_set_ewt(b, b->hist[0]);
        int rc = correct(b, c0, ncf);
        if (rc < 0) return linear_failure(b, err);
        if (rc > 0) {
            b->st.newton_failures += 1;
            ++ncf;
            b->h = 0.25 * h;
            if (ncf >= 3) b->k = 1;
            if (ncf == 4 && reconsist(b) < 0) return linear_failure(b, err);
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
            b->st.error_test_failures += 1;
            ++nef;
            double r = isfinite(E) ? 0.9 * pow(E, -1.0 / (k + 1)) : 0.25;
            b->h = h * fmin(0.9, fmax(0.2, r));
            if (nef >= 3) {
                b->k = 1;
                b->h = fmin(b->h, 0.25 * h);
            }
            if (nef == 4 && reconsist(b) < 0) return linear_failure(b, err);
            continue;
        }
        /* accepted */
        b->st.steps += 1;
        const bdf_lin *L = &b->lin[0];
        if (L->ss > BDF_SSJAC && L->ss < 20.0) b->nsetup = BDF_MSBJ;  /* slow: new dF/dy next step */
        b->nsetup += 1;
        next_order_and_size(b, k, h, E, elow, taylor);
        push_history(b, t1);
        return BC_OK;
    }
}
