/*
 * curve.c -- set-up of a tabulated material curve (curve.h): validation and the node slopes.
 *
 * Slopes (Fritsch and Butland, SIAM J. Sci. Stat. Comput. 5 (1984) 300; the rule of SciPy's
 * PchipInterpolator): zero at an interior node where the secants change sign or one is zero, else the
 * weighted harmonic mean of the two secants; at the ends the one-sided three-point estimate, set to
 * zero if its sign differs from the end secant's and limited to three times that secant where the
 * two first secants differ in sign.  A linear table's node slopes are the secants (the last repeats);
 * a Hermite table's are given.
 */
#include "dfn/model/curve.h"

#include <math.h>

static double sgn(double v) { return (v > 0.0) - (v < 0.0); }

static double edge_slope(double h0, double h1, double m0, double m1)
{
    double d = ((2.0 * h0 + h1) * m0 - h0 * m1) / (h0 + h1);
    if (sgn(d) != sgn(m0)) return 0.0;
    if (sgn(m0) != sgn(m1) && fabs(d) > fabs(3.0 * m0)) return 3.0 * m0;
    return d;
}

int bc_curve_init(bc_curve *c, int kind, int n, const double *x, const double *y, const double *dydx, double scale,
                  int clamp, const char *name, bc_err *err)
{
    c->kind = BC_CURVE_NONE;
    c->n = 0;
    if (kind != BC_CURVE_PCHIP && kind != BC_CURVE_LINEAR && kind != BC_CURVE_HERMITE)
        return bc_fail(err, BC_EVALUE, "%s: unknown interpolation code %d", name, kind);
    if (n < 2 || n > BC_CURVE_MAXN)
        return bc_fail(err, BC_EVALUE, "%s: a table needs 2 to %d points, got %d", name, BC_CURVE_MAXN, n);
    if (!(scale > 0.0) || !isfinite(scale)) return bc_fail(err, BC_EVALUE, "%s: scale must be positive, got %g", name, scale);
    for (int k = 0; k < n; ++k) {
        if (!isfinite(x[k]) || !isfinite(y[k]) || (kind == BC_CURVE_HERMITE && !isfinite(dydx[k])))
            return bc_fail(err, BC_EVALUE, "%s: the table holds a NaN or infinite value (point %d)", name, k);
        if (k > 0 && !(x[k] > x[k - 1]))
            return bc_fail(err, BC_EVALUE, "%s: x must be strictly increasing (x[%d] = %g, x[%d] = %g)", name, k - 1,
                           x[k - 1], k, x[k]);
    }
    double m[BC_CURVE_MAXN], h[BC_CURVE_MAXN];
    for (int k = 0; k + 1 < n; ++k) {
        h[k] = x[k + 1] - x[k];
        m[k] = (y[k + 1] - y[k]) / h[k];
    }
    for (int k = 0; k < n; ++k) {
        c->x[k] = x[k];
        c->y[k] = scale * y[k];
    }
    if (kind == BC_CURVE_HERMITE) {
        for (int k = 0; k < n; ++k) c->d[k] = dydx[k];
    } else if (kind == BC_CURVE_LINEAR || n == 2) {
        for (int k = 0; k + 1 < n; ++k) c->d[k] = m[k];
        c->d[n - 1] = m[n - 2];
    } else {
        for (int k = 1; k + 1 < n; ++k) {
            double a = m[k - 1], b = m[k];
            if (a * b <= 0.0 || a == 0.0 || b == 0.0) {
                c->d[k] = 0.0;
            } else {
                double w1 = 2.0 * h[k] + h[k - 1], w2 = h[k] + 2.0 * h[k - 1];
                c->d[k] = 1.0 / ((w1 / a + w2 / b) / (w1 + w2));
            }
        }
        c->d[0] = edge_slope(h[0], h[1], m[0], m[1]);
        c->d[n - 1] = edge_slope(h[n - 2], h[n - 3], m[n - 2], m[n - 3]);
    }
    for (int k = 0; k < n; ++k) c->d[k] *= scale;
    double step = (x[n - 1] - x[0]) / (n - 1);
    c->uniform = 1;
    for (int k = 0; k + 1 < n && c->uniform; ++k)
        if (fabs(h[k] - step) > 1e-12 * fabs(step) + 1e-15 * fabs(x[k])) c->uniform = 0;
    c->x0 = x[0];
    c->inv_h = 1.0 / step;
    /* bucket b holds the points with b <= (xq - x0) bscale < b + 1; its first node is taken a millionth
     * of a bucket to the left of its edge, so that rounding cannot skip one */
    const double span = x[n - 1] - x[0];
    c->bscale = BC_CURVE_NBUCKET / span;
    for (int b = 0, k = 0; b <= BC_CURVE_NBUCKET; ++b) {
        const double xb = x[0] + span * (((double)b - 1e-6) / BC_CURVE_NBUCKET);
        while (k < n - 2 && x[k + 1] <= xb) ++k;
        c->bucket[b] = k;
    }
    c->scale = scale;
    c->clamp = clamp != 0;
    c->kind = kind;
    c->n = n;
    return BC_OK;
}
