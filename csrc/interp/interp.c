#include "interp/interp.h"

#include <float.h>
#include <math.h>

#include "core/parallel.h"

int bc_interp_init(bc_interp *it, int ndim, const int64_t *shape, const double *const *grids,
                   const double *values, int64_t nchan, int mode, bc_err *err)
{
    if (ndim < 1 || ndim > BC_INTERP_MAXDIM)
        return bc_fail(err, BC_EVALUE, "grid has %d dimensions; 1 to %d are supported", ndim, BC_INTERP_MAXDIM);
    if (nchan < 1) return bc_fail(err, BC_EVALUE, "values need at least one channel");
    if (mode != BC_INTERP_CLAMP && mode != BC_INTERP_NAN)
        return bc_fail(err, BC_EVALUE, "unknown out-of-range mode %d", mode);
    it->ndim = ndim;
    it->mode = mode;
    it->nchan = nchan;
    it->values = values;
    for (int d = 0; d < ndim; ++d) {
        const int64_t n = shape[d];
        const double *g = grids[d];
        if (n < 2) return bc_fail(err, BC_EVALUE, "grid axis %d has %lld points; at least 2 are needed", d, (long long)n);
        if (n > INT32_MAX) return bc_fail(err, BC_EVALUE, "grid axis %d has too many points", d);
        for (int64_t k = 0; k < n; ++k) {
            if (!isfinite(g[k])) return bc_fail(err, BC_EVALUE, "grid axis %d has a non-finite point at index %lld", d, (long long)k);
            if (k > 0 && !(g[k] > g[k - 1]))
                return bc_fail(err, BC_EVALUE, "grid axis %d is not strictly increasing at index %lld", d, (long long)k);
        }
        bc_axis *ax = &it->axis[d];
        const double span = g[n - 1] - g[0];
        ax->g = g;
        ax->n = n;
        ax->g0 = g[0];
        ax->glast = g[n - 1];
        /* uniform: every node within a few ulps of g0 + k h (as numpy.linspace makes them) */
        const double h = span / (double)(n - 1);
        int uni = 1;
        for (int64_t k = 1; k < n - 1 && uni; ++k)
            if (fabs(g[k] - (g[0] + (double)k * h)) > 8.0 * DBL_EPSILON * (fabs(g[k]) + fabs(g[0]) + span)) uni = 0;
        ax->uniform = uni;
        if (uni) {
            ax->scale = 1.0 / h;
            ax->bisect = 0;
            continue;
        }
        ax->scale = BC_INTERP_NBUCKET / span;
        /* bucket b holds points with b <= (x - g0) * scale < b + 1; its first cell is taken a
         * millionth of a bucket to the left of its edge so that rounding cannot skip a cell */
        int64_t cell = 0, widest = 0;
        for (int b = 0; b <= BC_INTERP_NBUCKET; ++b) {
            const double xb = g[0] + span * (((double)b - 1e-6) / BC_INTERP_NBUCKET);
            while (cell < n - 2 && g[cell + 1] <= xb) ++cell;
            ax->bucket[b] = (int32_t)cell;
            if (b > 0 && ax->bucket[b] - ax->bucket[b - 1] > widest) widest = ax->bucket[b] - ax->bucket[b - 1];
        }
        ax->bisect = widest > 8;
    }
    int64_t s = nchan;
    for (int d = ndim - 1; d >= 0; --d) {
        it->axis[d].stride = s;
        s *= shape[d];
    }
    for (int c = 0; c < (1 << ndim); ++c) {
        int64_t off = 0;
        for (int d = 0; d < ndim; ++d)
            if (c & (1 << d)) off += it->axis[d].stride;
        it->corner[c] = off;
    }
    for (int c = 0; c < (1 << (ndim - 1)); ++c) {
        int64_t off = 0;
        for (int d = 0; d < ndim - 1; ++d)
            if (c & (1 << d)) off += it->axis[d].stride;
        it->pair[c] = off;
    }
    return BC_OK;
}

#define INTERP_BLOCK 64   /* points located before their corners are loaded */

typedef struct {
    const bc_interp *it;
    const double *pts;
    double *out;
} interp_job;

BC_INLINE void interp_loop(const interp_job *job, int64_t begin, int64_t end,
                                                              const int nd)
{
    /* a private copy: the stores below cannot alias it, so its fields stay in registers */
    const bc_interp local = *job->it;
    const bc_interp *it = &local;
    if (it->nchan == 1) {
        /* in blocks: locate every point of the block, then blend them -- the corner loads of the
         * second loop have their addresses ready, so their cache misses overlap */
        int64_t base[INTERP_BLOCK];
        double t[INTERP_BLOCK][BC_INTERP_MAXDIM];
        int flags[INTERP_BLOCK];
        for (int64_t p0 = begin; p0 < end; p0 += INTERP_BLOCK) {
            const int nb = (int)(end - p0 < INTERP_BLOCK ? end - p0 : INTERP_BLOCK);
            for (int k = 0; k < nb; ++k) {
                flags[k] = bc_interp_cell(it, job->pts + (p0 + k) * nd, nd, &base[k], t[k]);
                const double *v0 = it->values + base[k];
                for (int c = 0; c < (1 << (nd - 1)); ++c) __builtin_prefetch(v0 + it->pair[c]);
            }
            for (int k = 0; k < nb; ++k) {
                const double r = bc_interp_blend1_fixed(it, base[k], t[k], nd);
                const int f = flags[k];
                job->out[p0 + k] = (f && ((f & 2) || it->mode == BC_INTERP_NAN)) ? NAN : r;
            }
        }
        return;
    }
    const int64_t nc = it->nchan;
    for (int64_t p = begin; p < end; ++p)
        bc_interp_point_fixed(it, job->pts + p * nd, job->out + p * nc, nd);
}

static int interp_range(void *ctx, int64_t begin, int64_t end)
{
    const interp_job *job = (const interp_job *)ctx;
    switch (job->it->ndim) {  /* a loop per dimension, so each one is fully unrolled */
    case 1: interp_loop(job, begin, end, 1); break;
    case 2: interp_loop(job, begin, end, 2); break;
    case 3: interp_loop(job, begin, end, 3); break;
    case 4: interp_loop(job, begin, end, 4); break;
    case 5: interp_loop(job, begin, end, 5); break;
    default: interp_loop(job, begin, end, 6); break;
    }
    return BC_OK;
}

int bc_interp_eval(const bc_interp *it, int64_t npts, const double *pts, double *out, int nthreads,
                   bc_err *err)
{
    interp_job job = { it, pts, out };
    int st = bc_parallel_for(nthreads, npts, 4096, interp_range, &job);
    if (st != BC_OK) return bc_fail(err, st, "interpolation could not start its threads");
    return BC_OK;
}
