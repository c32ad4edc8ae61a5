/*
 * curve.h -- a material curve y(x) as data: a table interpolated by the monotone cubic of Fritsch
 * and Carlson with Fritsch-Butland slopes (the algorithm of SciPy's PchipInterpolator), or linearly;
 * outside the table, linear continuation with the end value and end slope, or the end value held.  The NumPy twin is
 * battctl.params.curves.Curve; tests/test_curves.py holds the two to round-off.
 *
 * Tables live inline in the model (no allocation, copied with it); y and the node slopes are stored
 * multiplied by the curve's scale (an Arrhenius factor), so evaluation is one Hermite cubic.
 */
#ifndef BC_DFN_CURVE_H
#define BC_DFN_CURVE_H

#include "core/status.h"

#define BC_CURVE_MAXN 2049
#define BC_CURVE_NBUCKET 1024   /* equal-width buckets over the table that narrow a bisection */
/* kind: NONE = the slot's built-in closed form or constant; HERMITE: node derivatives given */
enum { BC_CURVE_NONE = 0, BC_CURVE_PCHIP = 1, BC_CURVE_LINEAR = 2, BC_CURVE_HERMITE = 3 };

typedef struct bc_curve {
    int kind, n;
    int uniform;        /* equal steps (to 1e-12 relative): the interval by index, not bisection */
    int clamp;          /* beyond the table: 0 continue linearly, 1 hold the end value */
    double scale;
    double x0, inv_h;   /* uniform grids: first node and 1/step */
    double bscale;      /* other grids: buckets per unit of x; bucket b's points lie in nodes */
    int bucket[BC_CURVE_NBUCKET + 1];  /* [bucket[b], bucket[b + 1] + 2] (checked: else the whole table) */
    double x[BC_CURVE_MAXN], y[BC_CURVE_MAXN], d[BC_CURVE_MAXN];  /* nodes, scale*values, scale*slopes */
} bc_curve;

/* Set c from n nodes (and, for HERMITE, the node derivatives dydx; else NULL); validates (n in
 * [2, BC_CURVE_MAXN], finite, x strictly increasing, scale > 0) and names `name` in the error. */
int bc_curve_init(bc_curve *c, int kind, int n, const double *x, const double *y, const double *dydx, double scale,
                  int clamp, const char *name, bc_err *err);

/* y(xq) and, if dy != NULL, dy/dx at xq. */
static inline double bc_curve_eval(const bc_curve *c, double xq, double *dy)
{
    const int n = c->n;
    if (xq <= c->x[0] || xq >= c->x[n - 1]) {  /* the ends, and the linear continuation beyond them */
        int e = xq <= c->x[0] ? 0 : n - 1;
        double s = c->clamp ? 0.0 : c->d[e];
        if (dy) *dy = s;
        return c->y[e] + s * (xq - c->x[e]);
    }
    int k;
    if (c->uniform) {
        k = (int)((xq - c->x0) * c->inv_h);
        if (k > n - 2) k = n - 2;
        if (k < 0) k = 0;
    } else {
        int b = (int)((xq - c->x[0]) * c->bscale);
        if (b > BC_CURVE_NBUCKET - 1) b = BC_CURVE_NBUCKET - 1;
        int lo = c->bucket[b], hi = c->bucket[b + 1] + 2;
        if (hi > n - 1) hi = n - 1;
        if (!(c->x[lo] <= xq && xq < c->x[hi])) lo = 0, hi = n - 1;  /* rounding at a bucket edge */
        while (hi - lo > 1) {  /* the one k with x[k] <= xq < x[k + 1], as over the whole table */
            int mid = (lo + hi) >> 1;
            if (c->x[mid] <= xq) lo = mid;
            else hi = mid;
        }
        k = lo;
    }
    const double h = c->x[k + 1] - c->x[k], y0 = c->y[k], y1 = c->y[k + 1];
    if (c->kind == BC_CURVE_LINEAR) {
        double s = (y1 - y0) / h;
        if (dy) *dy = s;
        return y0 + s * (xq - c->x[k]);
    }
    const double d0 = c->d[k], d1 = c->d[k + 1], t = (xq - c->x[k]) / h;
    const double c2 = 3.0 * (y1 - y0) - h * (2.0 * d0 + d1), c3 = 2.0 * (y0 - y1) + h * (d0 + d1);
    if (dy) *dy = d0 + t * (2.0 * c2 + 3.0 * t * c3) / h;
    return y0 + t * (h * d0 + t * (c2 + t * c3));
}

#endif /* BC_DFN_CURVE_H */
