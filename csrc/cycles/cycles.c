/*
 * cycles.c -- Markov-chain drive-cycle sampler (see cycles.h for the chain's arrays).
 *
 * One step of a path in state (v_k, a_k = ag[ia]), k = 0, 1, ...:
 *   iv    = 0 if v_k <= 1e-9, else 1 + #{j : mid_j < v_k},  mid_j = (sg[j+1] + sg[j+2]) / 2
 *   v1    = v_k + ag[ia] dt                                   (the next speed, v_{k+1})
 *   w_j   = P[iv, ia, j] if 0 <= v1 + ag[j] dt <= sg[n_v-1] (+-1e-9) else 0   (feasible a_{k+1})
 *   s     = sum_j w_j (sequential); if s <= 0: w = e_{i0}, s = 1
 *   poff  = p_off[iv, ia] if terminate and k >= 1 else 0
 *   c_j   = sum_{i<=j} w_i (1 - poff) / s (sequential); u = uniform(path, k) in [0, 1)
 *   j*    = #{j : c_j < u};  j* == n_a and poff > 0  -> vehicle off, the path has k + 1 samples
 *   else a_{k+1} = ag[min(j*, n_a - 1)], v_{k+1} = max(v1, 0), distance += (v_k + v_{k+1}) dt / 2
 * The NumPy twin battctl/slow/cycles.py performs the same operations in the same order, so both
 * give bit-identical paths.
 *
 * Uniforms: SplitMix64 (Steele, Lea, Flood, OOPSLA 2014) with state key_p + (k+1) * gamma,
 * key_p = mix(seed ^ mix(p + gamma)), u = (z >> 11) * 2^-53.
 */
#include "cycles/cycles.h"

#include <stdlib.h>

#include "core/parallel.h"

#define BC_GAMMA 0x9E3779B97F4A7C15ULL
#define BC_ZERO_SPEED 1e-9
#define BC_FEAS_TOL 1e-9

static inline uint64_t mix64(uint64_t z)
{
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}

static inline uint64_t path_key(uint64_t seed, int64_t p)
{
    return mix64(seed ^ mix64((uint64_t)p + BC_GAMMA));
}

static inline double uniform_at(uint64_t key, int64_t k)
{
    return (double)(mix64(key + ((uint64_t)k + 1u) * BC_GAMMA) >> 11) * 0x1.0p-53;
}

/* bin of speed v: 0 at rest, else 1 + number of midpoints below v */
static inline int speed_bin(const double *mid, int n_mid, double v)
{
    if (v <= BC_ZERO_SPEED) return 0;
    int lo = 0, hi = n_mid;           /* count of mid[j] < v, by bisection */
    while (lo < hi) {
        int m = (lo + hi) / 2;
        if (mid[m] < v) lo = m + 1; else hi = m;
    }
    return 1 + lo;
}

static inline int64_t state_index(const bc_mc_chain *ch, int iv, int ia)
{
    return (int64_t)iv * ch->n_a + ia;
}

typedef struct {
    const bc_mc_chain *ch;
    const double *mid;
    uint64_t seed;
    int64_t max_steps;
    int terminate;
    int64_t *lengths;
    const int64_t *offsets;
    double *speeds;
    const double *grid;
    int64_t n_grid;
    int64_t *visits;
    bc_cancel *cancel;
} sim_ctx;

/* One path; 0, or 1 when cancelled part-way (lengths[p] then stays 0). */
static int run_path(const sim_ctx *c, int64_t p, double *cum)
{
    const bc_mc_chain *ch = c->ch;
    const int n_a = ch->n_a, n_mid = ch->n_v - 2 > 0 ? ch->n_v - 2 : 0;
    const double vmax = ch->speed_grid[ch->n_v - 1], dt = ch->dt;
    const uint64_t key = path_key(c->seed, p);
    double *vout = c->speeds != NULL ? c->speeds + c->offsets[p] : NULL;
    int64_t *K = c->visits != NULL ? c->visits + p * c->n_grid : NULL;
    int64_t g = 0, cnt = 0;
    double v = 0.0, dist = 0.0;
    int ia = ch->i0;
    int64_t length = c->max_steps + 1;
    int64_t k;
    for (k = 0; k < c->max_steps; ++k) {
        if ((k & 0xFFFF) == 0xFFFF && bc_cancelled(c->cancel)) return 1;
        if (vout != NULL) vout[k] = v;
        int iv = speed_bin(c->mid, n_mid, v);
        int64_t s_idx = state_index(ch, iv, ia);
        if (K != NULL && k >= 1 && ch->off_states[s_idx] != 0.0) {
            while (g < c->n_grid && c->grid[g] < dist) K[g++] = cnt;
            ++cnt;
        }
        const double *row = ch->P + s_idx * n_a;
        double poff = (c->terminate && k >= 1) ? ch->p_off[s_idx] : 0.0;
        double v1 = v + ch->accel_grid[ia] * dt;
        double s = 0.0;
        for (int j = 0; j < n_a; ++j) {
            double v2 = v1 + ch->accel_grid[j] * dt;
            cum[j] = (v2 >= -BC_FEAS_TOL && v2 <= vmax + BC_FEAS_TOL) ? row[j] : 0.0;
            s += cum[j];
        }
        if (s <= 0.0) {
            for (int j = 0; j < n_a; ++j) cum[j] = 0.0;
            cum[ch->i0] = 1.0;
            s = 1.0;
        }
        double scale = (1.0 - poff) / s, acc = 0.0, u = uniform_at(key, k);
        int jstar = 0;
        for (int j = 0; j < n_a; ++j) {
            acc += cum[j] * scale;
            if (acc < u) jstar = j + 1;
        }
        if (jstar >= n_a && poff > 0.0) {
            length = k + 1;
            break;
        }
        if (jstar > n_a - 1) jstar = n_a - 1;
        double vn = v1 > 0.0 ? v1 : 0.0;
        dist += 0.5 * (v + vn) * dt;
        v = vn;
        ia = jstar;
    }
    if (k == c->max_steps && vout != NULL) vout[k] = v;
    if (K != NULL)
        while (g < c->n_grid) K[g++] = cnt;
    c->lengths[p] = length;
    return 0;
}

typedef struct {
    const sim_ctx *c;
} range_ctx;

static int run_range(void *ctx, int64_t begin, int64_t end)
{
    const sim_ctx *c = ((const range_ctx *)ctx)->c;
    double *cum = malloc(sizeof(double) * (size_t)c->ch->n_a);
    if (cum == NULL) return BC_ENOMEM;
    int st = BC_OK;
    for (int64_t p = begin; p < end && st == BC_OK; ++p)
        if (bc_cancelled(c->cancel) || run_path(c, p, cum)) st = BC_EINTR;
    free(cum);
    return st;
}

int bc_mc_simulate(const bc_mc_chain *ch, uint64_t seed, int64_t n_paths, int64_t max_steps, int terminate,
                   int64_t *lengths, const int64_t *offsets, double *speeds,
                   const double *grid, int64_t n_grid, int64_t *visits, int nthreads, bc_cancel *cancel,
                   bc_err *err)
{
    double *mid = NULL;
    int st = BC_OK;
    if (ch->n_v < 2 || ch->n_a < 1 || ch->i0 < 0 || ch->i0 >= ch->n_a || !(ch->dt > 0.0))
        return bc_fail(err, BC_EVALUE, "chain: inconsistent grid sizes or time step");
    if (n_paths < 0 || max_steps < 1)
        return bc_fail(err, BC_EVALUE, "n_paths must be >= 0 and max_steps >= 1");
    if ((speeds != NULL) != (offsets != NULL))
        return bc_fail(err, BC_EINTERNAL, "speeds and offsets must be given together");
    if (visits != NULL && (grid == NULL || ch->off_states == NULL || n_grid < 1))
        return bc_fail(err, BC_EINTERNAL, "visits need grid, n_grid and off_states");
    int n_mid = ch->n_v - 2 > 0 ? ch->n_v - 2 : 0;
    mid = malloc(sizeof(double) * (size_t)(n_mid > 0 ? n_mid : 1));
    if (mid == NULL) {
        st = bc_fail(err, BC_ENOMEM, "cycles: out of memory");
        goto fail;
    }
    for (int j = 0; j < n_mid; ++j) mid[j] = 0.5 * (ch->speed_grid[j + 1] + ch->speed_grid[j + 2]);
    sim_ctx c = { ch, mid, seed, max_steps, terminate, lengths, offsets, speeds, grid, n_grid, visits, cancel };
    range_ctx rc = { &c };
    st = bc_parallel_for(nthreads, n_paths, 8, run_range, &rc);
    if (st == BC_EINTR) bc_fail(err, st, "cycle sampling interrupted (paths not finished have length 0)");
    else if (st != BC_OK) bc_fail(err, st, "cycles: out of memory in a worker");
fail:
    free(mid);
    return st;
}
