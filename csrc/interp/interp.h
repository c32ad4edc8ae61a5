/*
 * interp.h -- multilinear interpolation on rectilinear grids, 1 to 6 dimensions.
 *
 * A grid is the tensor product of strictly increasing 1-D axes (uniform or not).
 * Values are C-contiguous with shape (n_0, ..., n_{d-1}, nchan): several
 * channels share one location step, which is what a policy table (two controls)
 * or a map with gradients wants.
 *
 * Per query point: locate the cell along each axis (directly on a uniform axis; else a
 * bucket table built at set-up gives the first cell the point can lie in and a short
 * scan -- or, on strongly clustered axes, a bisection -- finishes), gather the 2^d corner values through a corner-offset table
 * fixed at set-up, and reduce them by d rounds of linear blends.
 *
 * Out-of-range points: BC_INTERP_CLAMP clamps each coordinate to its axis;
 * BC_INTERP_NAN returns NaN.  A NaN coordinate gives NaN in either mode.
 * bc_interp_point is static inline so that the DP kernels call it in their own loops.
 */
#ifndef BC_INTERP_H
#define BC_INTERP_H

#include <math.h>
#include <stdint.h>
#include <string.h>

#include "core/compiler.h"
#include "core/status.h"

#define BC_INTERP_MAXDIM 6
#define BC_INTERP_NBUCKET 256

enum { BC_INTERP_CLAMP = 0, BC_INTERP_NAN = 1 };


typedef struct bc_axis {
    const double *g;          /* the nodes */
    int64_t n;                /* number of nodes (>= 2) */
    double g0, glast;         /* first and last node */
    double scale;             /* uniform: cells per unit; else buckets per unit */
    int64_t stride;           /* in doubles, channel axis included */
    int uniform;              /* nodes are g0 + k h to round-off: the cell is computed directly */
    int bisect;               /* some bucket spans more than 8 cells: bisect inside buckets */
    int32_t bucket[BC_INTERP_NBUCKET + 1]; /* first cell that any point of each bucket can lie in */
} bc_axis;

typedef struct bc_interp {
    int ndim;
    int mode;
    int64_t nchan;
    bc_axis axis[BC_INTERP_MAXDIM];
    int64_t corner[1 << BC_INTERP_MAXDIM];         /* offset of corner c; bit k of c = +1 on axis k */
    int64_t pair[1 << (BC_INTERP_MAXDIM - 1)];     /* nchan == 1: offset of corner pair c over axes 0..d-2 */
    const double *values;
} bc_interp;

/*
 * Validate the axes (length >= 2, finite, strictly increasing) and fill `it`.
 * Pointers are borrowed: grids and values must outlive `it`.
 */
int bc_interp_init(bc_interp *it, int ndim, const int64_t *shape, const double *const *grids,
                   const double *values, int64_t nchan, int mode, bc_err *err);

/* Interpolate npts points (row-major npts x ndim) into out (npts x nchan). */
int bc_interp_eval(const bc_interp *it, int64_t npts, const double *pts, double *out, int nthreads,
                   bc_err *err);

/*
 * Cell index i in [0, n-2] and weight t in [0, 1] on axis d.
 * Returns 0 inside, 1 outside the axis (t is then clamped to 0 or 1), 2 for NaN.
 */
BC_INLINE int bc_interp_locate(const bc_interp *it, int d, double x, int64_t *i, double *t)
{
    const bc_axis *ax = &it->axis[d];
    const double *g = ax->g;
    const double u = (x - ax->g0) * ax->scale;
    if (!(u > 0.0)) {                   /* at or left of the first node, or NaN */
        *i = 0;
        *t = 0.0;
        return isnan(x) ? 2 : (x < ax->g0);
    }
    if (!(x < ax->glast)) {             /* at or right of the last node */
        *i = ax->n - 2;
        *t = 1.0;
        return x > ax->glast;
    }
    if (ax->uniform) {
        int64_t k = (int64_t)u;
        if (k > ax->n - 2) k = ax->n - 2;
        *i = k;
        *t = u - (double)k;
        return 0;
    }
    int64_t b = (int64_t)u;
    if (b >= BC_INTERP_NBUCKET) b = BC_INTERP_NBUCKET - 1;
    int64_t lo = ax->bucket[b];         /* g[lo] <= x by construction */
    if (ax->bisect) {
        int64_t hi = (int64_t)ax->bucket[b + 1] + 2;
        if (hi > ax->n - 1) hi = ax->n - 1;
        while (hi - lo > 1) {           /* invariant: g[lo] <= x < g[hi] */
            const int64_t mid = lo + (hi - lo) / 2;
            if (g[mid] <= x) lo = mid; else hi = mid;
        }
    } else {
        while (x >= g[lo + 1]) ++lo;    /* stops by lo = n-2 since x < g[n-1] */
    }
    *i = lo;
    *t = (x - g[lo]) / (g[lo + 1] - g[lo]);
    return 0;
}

/* Locate a point on every axis: flat index of its cell's lower corner and the weights t. */
BC_INLINE int bc_interp_cell(const bc_interp *it, const double *x, const int nd, int64_t *base, double *t)
{
    int flags = 0;
    *base = 0;
    BC_UNROLL
    for (int d = 0; d < nd; ++d) {
        int64_t i;
        flags |= bc_interp_locate(it, d, x[d], &i, &t[d]);
        *base += i * it->axis[d].stride;
    }
    return flags;
}

/*
 * One point with the dimension as an argument; called with a literal `nd` from the
 * dispatching switches, the compiler unrolls every loop below.
 */
BC_INLINE void bc_interp_point_fixed(const bc_interp *it, const double *x, double *out, const int nd)
{
    double t[BC_INTERP_MAXDIM];
    int64_t base;
    const int flags = bc_interp_cell(it, x, nd, &base, t);
    if (flags && ((flags & 2) || it->mode == BC_INTERP_NAN)) {
        for (int64_t c = 0; c < it->nchan; ++c) out[c] = NAN;
        return;
    }
    const int ncorner = 1 << nd;
    const double *v0 = it->values + base;
    for (int64_t ch = 0; ch < it->nchan; ++ch) {
        double v[1 << BC_INTERP_MAXDIM];
        BC_UNROLL
        for (int c = 0; c < ncorner; ++c) v[c] = v0[it->corner[c] + ch];
        int m = ncorner;
        BC_UNROLL
        for (int d = 0; d < nd; ++d) {
            m >>= 1;
            const double td = t[d];
            BC_UNROLL
            for (int j = 0; j < m; ++j) v[j] = v[2 * j] + td * (v[2 * j + 1] - v[2 * j]);
        }
        out[ch] = v[0];
    }
}

/* Two doubles as one vector (GCC/Clang vector extension: SSE2 on x86-64, NEON on arm64). */
typedef double bc_v2d __attribute__((vector_size(16)));

/*
 * Single-channel blend at a located cell: the two corners along the last (contiguous) axis are
 * loaded as one vector, the blends along the other axes work on both lanes at once, and a last
 * scalar blend finishes along the last axis -- half the loads and blends.
 */
BC_INLINE double bc_interp_blend1_fixed(const bc_interp *it, int64_t base, const double *t, const int nd)
{
    const double *v0 = it->values + base;
    bc_v2d p[1 << (BC_INTERP_MAXDIM - 1)];
    const int npair = 1 << (nd - 1);
    BC_UNROLL
    for (int c = 0; c < npair; ++c) memcpy(&p[c], v0 + it->pair[c], sizeof p[c]);
    int m = npair;
    BC_UNROLL
    for (int d = 0; d < nd - 1; ++d) {
        m >>= 1;
        const double td = t[d];
        BC_UNROLL
        for (int j = 0; j < m; ++j) p[j] = p[2 * j] + td * (p[2 * j + 1] - p[2 * j]);
    }
    return p[0][0] + t[nd - 1] * (p[0][1] - p[0][0]);
}

/* Single-channel point: locate, then blend. */
BC_INLINE double bc_interp_point1_fixed(const bc_interp *it, const double *x, const int nd, int *flags_out)
{
    double t[BC_INTERP_MAXDIM];
    int64_t base;
    *flags_out = bc_interp_cell(it, x, nd, &base, t);
    return bc_interp_blend1_fixed(it, base, t, nd);
}

/* One point; out receives nchan values. */
static inline void bc_interp_point(const bc_interp *it, const double *x, double *out)
{
    switch (it->ndim) {
    case 1: bc_interp_point_fixed(it, x, out, 1); break;
    case 2: bc_interp_point_fixed(it, x, out, 2); break;
    case 3: bc_interp_point_fixed(it, x, out, 3); break;
    case 4: bc_interp_point_fixed(it, x, out, 4); break;
    case 5: bc_interp_point_fixed(it, x, out, 5); break;
    default: bc_interp_point_fixed(it, x, out, 6); break;
    }
}

#endif /* BC_INTERP_H */
