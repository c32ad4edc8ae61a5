#include "dp/ddp.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/compiler.h"
#include "core/parallel.h"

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

static int ddp_range(void *ctx, int64_t begin, int64_t end)
{
    const ddp_step *st = (const ddp_step *)ctx;
    switch (st->pb->ncell) {
    case 1: ddp_states(st, begin, end, 1); break;
    case 2: ddp_states(st, begin, end, 2); break;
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
    int status = BC_OK;
    for (int64_t k = nsteps - 1; k >= 0; --k) {
        if (bc_cancelled(cancel)) {
            status = bc_fail(err, BC_EINTR, "DDP interrupted: steps %lld .. %lld of %lld done", (long long)k + 1,
                             (long long)nsteps - 1, (long long)nsteps);
            err->t_reached = (double)(k + 1);
            memcpy(value0, va, (size_t)S * sizeof *va);
            break;
        }
        st.tab = &pb->tables[step_table[k]];
        st.forced = forced != NULL ? forced[k] : -1;
        st.vnext = va;
        st.vcur = vb;
        st.pol = policy + k * S;
        status = bc_parallel_for(nthreads, S, 4096, ddp_range, &st);
        if (status != BC_OK) {
            bc_fail(err, status, "DDP step %lld could not run", (long long)k);
            break;
        }
        double *tmp = va;
        va = vb;
        vb = tmp;
    }
    if (status == BC_OK) memcpy(value0, va, (size_t)S * sizeof *va);
    free(vb);
    free(va);
    return status;
}
