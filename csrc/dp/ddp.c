#include "dp/ddp.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/compiler.h"
#include "core/parallel.h"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

typedef struct {
    const bc_ddp_problem *pb;
    int64_t stride[BC_DDP_MAXCELLS];
    int64_t nstate;
    const bc_ddp_table *tab; /* table of the current step */
    int forced;              /* configuration imposed at this step, or -1 */
    const double *vnext;     /* V_{k+1} */
    double *vcur;            /* V_k */
    uint8_t *pol;            /* policy row of step k */
} ddp_step;

/* Interpolated V_{k+1} for a multi-cell configuration c: sum over the sub-masks of c. */
BC_INLINE double multi_value(const ddp_step *st, const int n, const int c, int64_t base, const double *t)
{
    double acc = 0.0;
    int m = c;
    for (;;) {
        double w = 1.0;
        int64_t off = base;
        BC_UNROLL
        for (int j = 0; j < n; ++j) {
            if (!(c >> j & 1)) continue;
            if (m >> j & 1) {
                w *= t[j];
                off += st->stride[j];
            } else {
                w *= 1.0 - t[j];
            }
        }
        if (w != 0.0) acc += w * st->vnext[off];
        if (m == 0) break;
        m = (m - 1) & c;
    }
    return acc;
}

/* One chunk of states; `n` is a literal at every call site, so the loops over cells unroll. */
BC_INLINE void ddp_states(const ddp_step *st, int64_t begin, int64_t end, const int n)
{
    const bc_ddp_problem *pb = st->pb;
    const bc_ddp_table *tb = st->tab;
    const int M = bc_ddp_nmulti(n);
    int64_t idx[BC_DDP_MAXCELLS];
    int64_t rem = begin;
    for (int j = 0; j < n; ++j) {
        idx[j] = rem / st->stride[j];
        rem %= st->stride[j];
    }
    for (int64_t s = begin; s < end; ++s) {
        /* configuration 0 and the single-cell ones, from the per-axis terms */
        double F = 0.0, Z = 0.0, W = 0.0;
        BC_UNROLL
        for (int j = 0; j < n; ++j) {
            F += tb->axis[j].film_rest[idx[j]];
            Z += tb->axis[j].zviol[idx[j]];
            W += tb->axis[j].vviol_rest[idx[j]];
        }
        const double zpen = pb->alpha_soc * Z * Z;
        double best = F + zpen + pb->alpha_voltage * W * W + st->vnext[s];
        int arg = 0;
        if (!(best < INFINITY) || st->forced > 0) {
            best = INFINITY;
            arg = BC_DDP_NONE;
        }
        int mcol = 0;
        BC_UNROLL
        for (int c = 1; c < (1 << n); ++c) {
            double v;
            const int skip = st->forced >= 0 && c != st->forced;
            if ((c & (c - 1)) == 0) {          /* one cell connected: cell j with c = 2^j */
                int j = 0;
                while (!(c >> j & 1)) ++j;
                const bc_ddp_axis *ax = &tb->axis[j];
                const int64_t i = idx[j];
                const double df = ax->dfilm_on[i];
                if (skip || !(df < INFINITY)) continue;
                const double Wj = W + ax->dvviol_on[i];
                const double g = (F + df) + zpen + pb->alpha_voltage * Wj * Wj;
                const int64_t lo = s + ax->on_shift[i];
                const double t = ax->on_t[i];
                double next = 0.0;
                if (t != 1.0) next += (1.0 - t) * st->vnext[lo];
                if (t != 0.0) next += t * st->vnext[lo + st->stride[j]];
                v = g + next;
            } else {
                const int64_t q = s * M + mcol++;
                const double g = tb->multi_cost[q];
                if (skip || !(g < INFINITY)) continue;
                v = g + multi_value(st, n, c, tb->multi_base[q], tb->multi_t + q * n);
            }
            if (v < best) {
                best = v;
                arg = c;
            }
        }
        st->vcur[s] = best;
        st->pol[s] = (uint8_t)arg;
        for (int j = n - 1; j >= 0; --j) {     /* odometer step to the next state */
            if (++idx[j] < pb->shape[j]) break;
            idx[j] = 0;
        }
    }
}

/* Two doubles as one vector, and its lane masks (GCC/Clang vector extensions: SSE2, NEON). */
typedef double ddp_v2d __attribute__((vector_size(16)));
typedef int64_t ddp_v2i __attribute__((vector_size(16)));

/* w * v lane by lane, 0 where the weight is 0 (v may be +inf there: the sum skips that node). */
BC_INLINE ddp_v2d wterm2(ddp_v2d w, ddp_v2d v)
{
    const ddp_v2i keep = w != 0.0;
    const ddp_v2d p = w * v;
    ddp_v2i bits;
    memcpy(&bits, &p, sizeof bits);
    bits &= keep;
    ddp_v2d out;
    memcpy(&out, &bits, sizeof out);
    return out;
}

BC_INLINE ddp_v2d load2(const double *p)
{
    ddp_v2d v;
    memcpy(&v, p, sizeof v);
    return v;
}

BC_INLINE ddp_v2d bits_d(ddp_v2i m)
{
    ddp_v2d d;
    memcpy(&d, &m, sizeof d);
    return d;
}

BC_INLINE ddp_v2i bits_i(ddp_v2d d)
{
    ddp_v2i m;
    memcpy(&m, &d, sizeof m);
    return m;
}

/* Lane-wise m ? a : b for a comparison mask m (all ones or all zeros per lane). */
BC_INLINE ddp_v2d sel_d(ddp_v2i m, ddp_v2d a, ddp_v2d b)
{
    return bits_d((m & bits_i(a)) | (~m & bits_i(b)));
}

BC_INLINE ddp_v2i sel_i(ddp_v2i m, ddp_v2i a, ddp_v2i b)
{
    return (m & a) | (~m & b);
}

/* Candidate v of configuration c against the best so far, lane by lane (the first strict minimum wins). */
BC_INLINE void take2(ddp_v2d v, int64_t c, ddp_v2d *best, ddp_v2i *arg)
{
    const ddp_v2i better = v < *best;
#if defined(__SSE2__)
    *best = (ddp_v2d)_mm_min_pd((__m128d)v, (__m128d)*best);   /* v < best ? v : best, in one instruction */
#else
    *best = sel_d(better, v, *best);
#endif
    *arg = sel_i(better, (ddp_v2i){ c, c }, *arg);
}

/*
 * Two neighbouring states of a row at once (lanes = states s and s + 1), each lane doing exactly
 * the scalar state's operations below: the row's per-axis arrays, V_{k+1} at the state and at its
 * cell-0 move are contiguous over the pair, the other moves are loaded lane by lane.
 */
BC_INLINE void ddp_pair2(const ddp_step *st, const bc_ddp_axis *a1, int64_t s, int64_t i1, double f0, double z0,
                         double w0, double df0, double dv0, int64_t sh0, ddp_v2d wt0lo, ddp_v2d wt0hi, int ok0)
{
    const bc_ddp_problem *pb = st->pb;
    const bc_ddp_table *tb = st->tab;
    const int64_t s0 = st->stride[0];
    const double az = pb->alpha_soc, av = pb->alpha_voltage, inf = INFINITY;
    const double *vn = st->vnext;
    const ddp_v2d F = (ddp_v2d){ f0, f0 } + load2(a1->film_rest + i1);
    const ddp_v2d Z = (ddp_v2d){ z0, z0 } + load2(a1->zviol + i1);
    const ddp_v2d W = (ddp_v2d){ w0, w0 } + load2(a1->vviol_rest + i1);
    const ddp_v2d zpen = az * Z * Z;
    const ddp_v2d INF2 = { inf, inf };
    ddp_v2d best = F + zpen + av * W * W + load2(vn + s);
    const ddp_v2i fin = best < INF2;
    ddp_v2i arg = sel_i(fin, (ddp_v2i){ 0, 0 }, (ddp_v2i){ BC_DDP_NONE, BC_DDP_NONE });
    best = sel_d(fin, best, INF2);
    {   /* c = 1: cell 0 alone; its nodes lo, lo + s0 are contiguous over the pair */
        const ddp_v2d Wj = W + dv0;
        const ddp_v2d g = (F + df0) + zpen + av * Wj * Wj;
        const ddp_v2d next = ((ddp_v2d){ 0.0, 0.0 } + wterm2(wt0lo, load2(vn + s + sh0))) + wterm2(wt0hi, load2(vn + s + sh0 + s0));
        take2(ok0 ? g + next : INF2, 1, &best, &arg);
    }
    {   /* c = 2: cell 1 alone */
        const ddp_v2d df = load2(a1->dfilm_on + i1), t = load2(a1->on_t + i1);
        const ddp_v2d Wj = W + load2(a1->dvviol_on + i1);
        const ddp_v2d g = (F + df) + zpen + av * Wj * Wj;
        const int64_t la = s + a1->on_shift[i1], lb = s + 1 + a1->on_shift[i1 + 1];
        const ddp_v2d next = ((ddp_v2d){ 0.0, 0.0 } + wterm2(1.0 - t, (ddp_v2d){ vn[la], vn[lb] }))
                             + wterm2(t, (ddp_v2d){ vn[la + 1], vn[lb + 1] });
        take2(sel_d(df < INF2, g + next, INF2), 2, &best, &arg);
    }
    {   /* c = 3: both; the sub-masks 3, 2, 1, 0 are the nodes (+s0+1), (+1), (+s0), (0) */
        const ddp_v2d g = load2(tb->multi_cost + s);
        const int64_t ba = tb->multi_base[s], bb = tb->multi_base[s + 1];
        const ddp_v2d ta = load2(tb->multi_t + 2 * s), tb2 = load2(tb->multi_t + 2 * s + 2);
        const ddp_v2d u0 = { ta[0], tb2[0] }, u1 = { ta[1], tb2[1] };
        const ddp_v2d acc = (((((ddp_v2d){ 0.0, 0.0 } + wterm2(u0 * u1, (ddp_v2d){ vn[ba + s0 + 1], vn[bb + s0 + 1] }))
                               + wterm2((1.0 - u0) * u1, (ddp_v2d){ vn[ba + 1], vn[bb + 1] }))
                              + wterm2(u0 * (1.0 - u1), (ddp_v2d){ vn[ba + s0], vn[bb + s0] }))
                             + wterm2((1.0 - u0) * (1.0 - u1), (ddp_v2d){ vn[ba], vn[bb] }));
        take2(sel_d(g < INF2, g + acc, INF2), 3, &best, &arg);
    }
    memcpy(st->vcur + s, &best, sizeof best);
    st->pol[s] = (uint8_t)arg[0];
    st->pol[s + 1] = (uint8_t)arg[1];
}

/*
 * Two cells with no forced configuration (the common case), row by row: the first cell's terms
 * are fixed along a row, the interpolation weights and values go two at a time, and every choice
 * is a select instead of a branch.  The operations, their order and the skipped zero weights are
 * those of ddp_states (a product with a zero weight is dropped, as the generic loop skips it), so
 * values and policies are the same bit for bit (the tests compare both with the NumPy twin).
 */
BC_INLINE void ddp_states2(const ddp_step *st, int64_t begin, int64_t end)
{
    const bc_ddp_axis *a0 = &st->tab->axis[0], *a1 = &st->tab->axis[1];
    const int64_t n1 = st->pb->shape[1];
    int64_t s = begin;
    while (s < end) {
        const int64_t i0 = s / n1;
        const int64_t row_end = (i0 + 1) * n1 < end ? (i0 + 1) * n1 : end;
        const double f0 = 0.0 + a0->film_rest[i0], z0 = 0.0 + a0->zviol[i0], w0 = 0.0 + a0->vviol_rest[i0];
        const double df0 = a0->dfilm_on[i0], dv0 = a0->dvviol_on[i0], t0 = a0->on_t[i0];
        const int64_t sh0 = a0->on_shift[i0];
        const int ok0 = df0 < INFINITY;
        int64_t i1 = s - i0 * n1;
        for (; s + 1 < row_end; s += 2, i1 += 2)
            ddp_pair2(st, a1, s, i1, f0, z0, w0, df0, dv0, sh0, (ddp_v2d){ 1.0 - t0, 1.0 - t0 }, (ddp_v2d){ t0, t0 }, ok0);
        if (s < row_end) {   /* a row of odd length: its last state on the generic loop (the same operations) */
            ddp_states(st, s, row_end, 2);
            s = row_end;
        }
    }
}

BC_HOT_CLONES
static int ddp_range(void *ctx, int64_t begin, int64_t end)
{
    const ddp_step *st = (const ddp_step *)ctx;
    switch (st->pb->ncell) {
    case 1: ddp_states(st, begin, end, 1); break;
    case 2:
        if (st->forced < 0) ddp_states2(st, begin, end);
        else ddp_states(st, begin, end, 2);
        break;
    case 3: ddp_states(st, begin, end, 3); break;
    case 4: ddp_states(st, begin, end, 4); break;
    case 5: ddp_states(st, begin, end, 5); break;
    default: ddp_states(st, begin, end, 6); break;
    }
    return BC_OK;
}

static int check_table(const bc_ddp_problem *pb, const int64_t *stride, int64_t S, int ti, bc_err *err)
{
    const bc_ddp_table *tb = &pb->tables[ti];
    const int n = pb->ncell;
    for (int j = 0; j < n; ++j) {
        const bc_ddp_axis *ax = &tb->axis[j];
        for (int64_t i = 0; i < pb->shape[j]; ++i) {
            const int64_t sh = ax->on_shift[i];
            const int64_t lo = i + sh / stride[j];
            if (sh % stride[j] != 0 || lo < 0 || lo > pb->shape[j] - 2 || !(ax->on_t[i] >= 0.0 && ax->on_t[i] <= 1.0))
                return bc_fail(err, BC_EVALUE, "table %d, axis %d, node %lld: next node or weight %g off the grid",
                               ti, j, (long long)i, ax->on_t[i]);
        }
    }
    int mcol = 0;
    const int M = bc_ddp_nmulti(n);
    for (int c = 1; c < (1 << n); ++c) {
        if ((c & (c - 1)) == 0) continue;
        for (int64_t s = 0; s < S; ++s) {
            const int64_t q = s * M + mcol;
            int64_t top = tb->multi_base[q];
            for (int j = 0; j < n; ++j) if (c >> j & 1) top += stride[j];
            if (tb->multi_base[q] < 0 || top >= S)
                return bc_fail(err, BC_EVALUE, "table %d: the next state of state %lld, configuration %d is off the grid",
                               ti, (long long)s, c);
        }
        ++mcol;
    }
    return BC_OK;
}

/* The backward loop's state between steps (bc_parallel_phases: phase p is step K-1-p). */
typedef struct {
    ddp_step *st;
    const bc_ddp_problem *pb;
    int64_t nsteps;
    const int32_t *step_table, *forced;
    double *va, *vb;         /* V_{k+1} and the buffer V_k goes to */
    uint8_t *policy;
    bc_cancel *cancel;
    bc_err *err;
    double *value0;
} ddp_run;

static int ddp_run_range(void *ctx, int64_t begin, int64_t end)
{
    return ddp_range(((ddp_run *)ctx)->st, begin, end);
}

/* Before step k: swap in the last step's V_k as V_{k+1} and aim the threads at step k's tables. */
static int ddp_prepare(void *ctx, int64_t phase)
{
    ddp_run *r = (ddp_run *)ctx;
    const int64_t k = r->nsteps - 1 - phase;
    const int64_t S = r->st->nstate;
    if (phase > 0) {
        double *tmp = r->va;
        r->va = r->vb;
        r->vb = tmp;
    }
    if (bc_cancelled(r->cancel)) {
        bc_fail(r->err, BC_EINTR, "DDP interrupted: steps %lld .. %lld of %lld done", (long long)k + 1,
                (long long)r->nsteps - 1, (long long)r->nsteps);
        r->err->t_reached = (double)(k + 1);
        memcpy(r->value0, r->va, (size_t)S * sizeof *r->va);
        return BC_EINTR;
    }
    ddp_step *st = r->st;
    st->tab = &r->pb->tables[r->step_table[k]];
    st->forced = r->forced != NULL ? r->forced[k] : -1;
    st->vnext = r->va;
    st->vcur = r->vb;
    st->pol = r->policy + k * S;
    return BC_OK;
}

int bc_ddp_backward(const bc_ddp_problem *pb, int64_t nsteps, const int32_t *step_table, const int32_t *forced,
                    const double *terminal, double *value0, uint8_t *policy, int nthreads, bc_cancel *cancel,
                    bc_err *err)
{
    const int n = pb->ncell;
    if (n < 1 || n > BC_DDP_MAXCELLS) return bc_fail(err, BC_EVALUE, "ncell = %d; 1 to %d cells are supported", n, BC_DDP_MAXCELLS);
    if (nsteps < 1) return bc_fail(err, BC_EVALUE, "step_table: the horizon needs at least one step");
    ddp_step st;
    memset(&st, 0, sizeof st);
    st.pb = pb;
    int64_t S = 1;
    for (int j = n - 1; j >= 0; --j) {
        if (pb->shape[j] < 2) return bc_fail(err, BC_EVALUE, "grid axis %d has fewer than 2 points", j);
        st.stride[j] = S;
        S *= pb->shape[j];
    }
    st.nstate = S;
    for (int64_t k = 0; k < nsteps; ++k)
        if (step_table[k] < 0 || step_table[k] >= pb->ntab)
            return bc_fail(err, BC_EVALUE, "step %lld uses table %d; there are %d", (long long)k, step_table[k], pb->ntab);
    if (forced != NULL)
        for (int64_t k = 0; k < nsteps; ++k)
            if (forced[k] >= (1 << n))
                return bc_fail(err, BC_EVALUE, "step %lld forces configuration %d; there are %d", (long long)k, forced[k], 1 << n);
    for (int ti = 0; ti < pb->ntab; ++ti)
        if (check_table(pb, st.stride, S, ti, err) != BC_OK) return err->status;

    double *va = malloc((size_t)S * sizeof *va);
    double *vb = malloc((size_t)S * sizeof *vb);
    if (va == NULL || vb == NULL) {
        free(va);
        free(vb);
        return bc_fail(err, BC_ENOMEM, "cannot allocate the value function (%lld states)", (long long)S);
    }
    memcpy(va, terminal, (size_t)S * sizeof *va);
    ddp_run run = { &st, pb, nsteps, step_table, forced, va, vb, policy, cancel, err, value0 };
    /* one team for the whole horizon: a step takes a few ms, too short to create threads for */
    int status = bc_parallel_phases(nthreads, nsteps, S, 4096, ddp_run_range, ddp_prepare, &run);
    va = run.va;
    vb = run.vb;
    if (status != BC_OK && status != BC_EINTR) bc_fail(err, status, "DDP: the step threads could not run");
    if (status == BC_OK) memcpy(value0, vb, (size_t)S * sizeof *vb);   /* the last step wrote V_0 to vb */
    free(vb);
    free(va);
    return status;
}
