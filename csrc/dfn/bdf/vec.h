/*
 * dfn/bdf/vec.h -- the BDF integrator's vector kernels over its history (step.c, bdf.c): weighted RMS norms,
 * Lagrange weights, and the linear combinations of history states that give the predictor, the
 * history part of y' and interpolated states.  Header-only: step.c instantiates the combinations
 * per number of nodes so that their loops unroll and vectorise; the combinations are forced inline, so
 * that they take the instruction set of the step's clone (BC_HOT_CLONES).
 */
#ifndef BC_DFN_BDF_VEC_H
#define BC_DFN_BDF_VEC_H

#include <math.h>
#include <stdint.h>

#include "core/compiler.h"

#define BDF_VEC_MAXNODES 7  /* the most history states one combination reads */

/* Weighted RMS norm of a - c (c NULL: of a) over the components where mask is 1 (count of them).
 * Four partial sums: one running sum is a chain of dependent additions. */
static inline double wrms_diff2(const double *a, const double *c, const double *w, const double *mask, int64_t n,
                         int64_t count)
{
    double s[4] = { 0.0, 0.0, 0.0, 0.0 };
    int64_t i = 0;
    for (; i + 4 <= n; i += 4)
        for (int l = 0; l < 4; ++l) {
            double q = (a[i + l] - (c ? c[i + l] : 0.0)) * w[i + l] * mask[i + l];
            s[l] += q * q;
        }
    for (; i < n; ++i) {
        double q = (a[i] - (c ? c[i] : 0.0)) * w[i] * mask[i];
        s[0] += q * q;
    }
    return sqrt(((s[0] + s[1]) + (s[2] + s[3])) / (double)(count > 0 ? count : 1));
}

/* The RMS norms of (y - a) w and, where c is not NULL, (y - c) w over all n components, in one pass. */
static inline void wrms_pair(const double *y, const double *a, const double *c, const double *w, int64_t n, double *na,
                      double *nc)
{
    double sa[4] = { 0.0, 0.0, 0.0, 0.0 }, sc[4] = { 0.0, 0.0, 0.0, 0.0 };
    int64_t i = 0;
    if (c == NULL) {
        for (; i + 4 <= n; i += 4)
            for (int l = 0; l < 4; ++l) {
                double q = (y[i + l] - a[i + l]) * w[i + l];
                sa[l] += q * q;
            }
    } else {
        for (; i + 4 <= n; i += 4)
            for (int l = 0; l < 4; ++l) {
                double q = (y[i + l] - a[i + l]) * w[i + l], r = (y[i + l] - c[i + l]) * w[i + l];
                sa[l] += q * q;
                sc[l] += r * r;
            }
    }
    for (; i < n; ++i) {
        double q = (y[i] - a[i]) * w[i], r = c ? (y[i] - c[i]) * w[i] : 0.0;
        sa[0] += q * q;
        sc[0] += r * r;
    }
    const double inv = 1.0 / (double)(n > 0 ? n : 1);
    *na = sqrt(((sa[0] + sa[1]) + (sa[2] + sa[3])) * inv);
    *nc = c ? sqrt(((sc[0] + sc[1]) + (sc[2] + sc[3])) * inv) : INFINITY;
}

/* Lagrange weights at x of the nodes z[0..m-1]. */
static inline void lagrange(const double *z, int m, double x, double *w)
{
    for (int j = 0; j < m; ++j) {
        double v = 1.0;
        for (int i = 0; i < m; ++i)
            if (i != j) v *= (x - z[i]) / (z[j] - z[i]);
        w[j] = v;
    }
}

/* Derivative weights at x[0] of the Lagrange basis of the nodes x[0..m-1]. */
static inline void lagrange_d0(const double *x, int m, double *d)
{
    double d0 = 0.0;
    for (int i = 1; i < m; ++i) d0 += 1.0 / (x[0] - x[i]);
    d[0] = d0;
    for (int j = 1; j < m; ++j) {
        double num = 1.0, den = 1.0;
        for (int i = 1; i < m; ++i)
            if (i != j) num *= x[0] - x[i];
        for (int i = 0; i < m; ++i)
            if (i != j) den *= x[j] - x[i];
        d[j] = num / den;
    }
}

/*
 * out = sum_{j<m} w[j] v[j], with m a compile-time constant in each instance (the switch below), so
 * that the loop over j unrolls and the one over i vectorises (with m a run-time bound the history
 * passes were a sixth of a 1C discharge).  The sum runs in the order of j.
 */
BC_INLINE void lincomb_m(int64_t n, const int m, double *const *v, const double *w, double *restrict out)
{
    const double *p[BDF_VEC_MAXNODES];
    for (int j = 0; j < m; ++j) p[j] = v[j];
    for (int64_t i = 0; i < n; ++i) {
        double a = 0.0;
        for (int j = 0; j < m; ++j) a += w[j] * p[j][i];
        out[i] = a;
    }
}

/* The counts up to 6 have their own unrolled case; any other count (none at BDF_KMAX <= 4) takes
 * the loop with m as a run-time bound.  A default that read BDF_VEC_MAXNODES states for a smaller m
 * combined weights that were never set (benchmarks/README.md: that made orders 4 and 5 look
 * unstable; tests/c/test_bdf_vec.c checks every count). */
BC_INLINE void lincomb(int64_t n, int m, double *const *v, const double *w, double *out)
{
    switch (m) {
    case 1: lincomb_m(n, 1, v, w, out); break;
    case 2: lincomb_m(n, 2, v, w, out); break;
    case 3: lincomb_m(n, 3, v, w, out); break;
    case 4: lincomb_m(n, 4, v, w, out); break;
    case 5: lincomb_m(n, 5, v, w, out); break;
    case 6: lincomb_m(n, 6, v, w, out); break;
    default: lincomb_m(n, m, v, w, out); break;
    }
}

/*
 * The predictor pass of a step at order m - 1: ypred (and the Newton start y) = sum_{j<m} w[j] h_j
 * and hsum = sum_{j<m-1} d[j] h_j in one pass over the history (m a
 * compile-time constant per instance, as lincomb; the order m - 2 predictor for the order decision
 * is a pass of its own: in this one its weights spilled the registers and kept the loop scalar).
 */
BC_INLINE void predict_m(int64_t n, const int m, double *const *v, const double *w, const double *d,
                             double *restrict ypred, double *restrict y, double *restrict hsum)
{
    const double *p[BDF_VEC_MAXNODES];
    for (int j = 0; j < m; ++j) p[j] = v[j];
    for (int64_t i = 0; i < n; ++i) {
        double a = 0.0, b = 0.0;
        for (int j = 0; j < m; ++j) {
            const double x = p[j][i];
            a += w[j] * x;
            if (j < m - 1) b += d[j] * x;
        }
        ypred[i] = a;
        y[i] = a;
        hsum[i] = b;
    }
}

/* predict_m with m a run-time count 2 .. BDF_VEC_MAXNODES, dispatched as lincomb. */
BC_INLINE void predict(int64_t n, int m, double *const *v, const double *w, const double *d,
                           double *restrict ypred, double *restrict y, double *restrict hsum)
{
    switch (m) {
    case 2: predict_m(n, 2, v, w, d, ypred, y, hsum); break;
    case 3: predict_m(n, 3, v, w, d, ypred, y, hsum); break;
    case 4: predict_m(n, 4, v, w, d, ypred, y, hsum); break;
    case 5: predict_m(n, 5, v, w, d, ypred, y, hsum); break;
    case 6: predict_m(n, 6, v, w, d, ypred, y, hsum); break;
    default: predict_m(n, m, v, w, d, ypred, y, hsum); break;
    }
}

#endif /* BC_DFN_BDF_VEC_H */
