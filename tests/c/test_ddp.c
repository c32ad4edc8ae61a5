/*
 * test_ddp.c -- the deterministic DP of switched parallel cells (csrc/dp/ddp.h, ddp.c) against
 * a brute-force backward recursion written here from the equations of ddp.h.
 *
 * Facts checked:
 *  - bc_ddp_backward = the recursion V_k(s) = min_c g(s, c) + V~_{k+1}(z'(s, c)) with the stage
 *    cost of ddp.h (per-axis terms for c = 0 and single cells, per-state tables for two or more
 *    cells), over a horizon that switches between two tables: exactly (values and policies) on
 *    problems with dyadic numbers for 1 and 2 cells, where every sum is exact, so the ties (many)
 *    must go to the lowest configuration index; to 1e-12 for 3 and 6 cells with real numbers;
 *  - infeasible choices (+inf film or cost) are skipped, an infinite value at a corner of zero
 *    weight never turns into NaN, and a state with no feasible choice gets +inf and BC_DDP_NONE;
 *  - a forced schedule allows only the forced configuration at its steps, and its V_0 bounds the
 *    optimum from above;
 *  - the thread count does not change the results;
 *  - bad problems (cell count, horizon, axis length, table index, forced configuration, next
 *    states or weights off the grid) are BC_EVALUE.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "dp/ddp.h"

#define NTAB 2
#define MAXS 4096

/* every allocation of a case, freed together */
typedef struct {
    void *p[512];
    int n;
} pool;

static int poll_stop(void *ctx)
{
    (void)ctx;
    return 1;
}

static void *pool_alloc(pool *pl, size_t bytes)
{
    void *x = calloc(1, bytes > 0 ? bytes : 1);
    if (pl->n < 512) pl->p[pl->n++] = x;
    return x;
}

static void pool_free(pool *pl)
{
    for (int i = 0; i < pl->n; ++i) free(pl->p[i]);
    pl->n = 0;
}

typedef struct {
    int n, M;
    int64_t shape[BC_DDP_MAXCELLS], stride[BC_DDP_MAXCELLS], S;
    bc_ddp_table tabs[NTAB];
    bc_ddp_problem pb;
    pool pl;
} ddp_case;

/* dyadic: a multiple of 1/8 in [0, k/8); else uniform in [0, k/8) */
static double val(check_rng *r, int dyadic, int k)
{
    return dyadic ? (double)check_rng_int(r, k) / 8.0 : check_rng_range(r, 0.0, k / 8.0);
}

static double weight(check_rng *r, int dyadic)
{
    const int64_t q = check_rng_int(r, 5);
    if (dyadic || q < 2) return (double)q / 4.0;   /* 0, 1/4, 1/2, 3/4, 1 (the ends often) */
    return check_rng_u01(r);
}

/*
 * Random tables.  symmetric (2 cells on equal axes): both axes carry the same terms and the
 * multi-cell table is symmetric under swapping the cells, so that on the diagonal configurations
 * 1 and 2 tie exactly (with a symmetric terminal value); to make them the best often, single
 * cells are always feasible and two cells never.
 */
static void case_build(check_rng *r, ddp_case *c, int n, const int64_t *shape, int dyadic, int symmetric)
{
    memset(c, 0, sizeof *c);
    c->n = n;
    c->M = bc_ddp_nmulti(n);
    c->S = 1;
    for (int j = n - 1; j >= 0; --j) {
        c->shape[j] = shape[j];
        c->stride[j] = c->S;
        c->S *= shape[j];
    }
    const int64_t S = c->S, M = c->M;
    for (int ti = 0; ti < NTAB; ++ti) {
        bc_ddp_table *tb = &c->tabs[ti];
        for (int j = 0; j < n; ++j) {
            const int64_t nj = shape[j];
            double *film_rest = pool_alloc(&c->pl, (size_t)nj * sizeof(double));
            double *dfilm_on = pool_alloc(&c->pl, (size_t)nj * sizeof(double));
            double *zviol = pool_alloc(&c->pl, (size_t)nj * sizeof(double));
            double *vviol_rest = pool_alloc(&c->pl, (size_t)nj * sizeof(double));
            double *dvviol_on = pool_alloc(&c->pl, (size_t)nj * sizeof(double));
            int64_t *on_shift = pool_alloc(&c->pl, (size_t)nj * sizeof(int64_t));
            double *on_t = pool_alloc(&c->pl, (size_t)nj * sizeof(double));
            for (int64_t i = 0; i < nj; ++i) {
                film_rest[i] = val(r, dyadic, 8);
                dfilm_on[i] = check_rng_int(r, 6) == 0 && !symmetric ? INFINITY : val(r, dyadic, 8);
                zviol[i] = (i == 0 || i == nj - 1) ? val(r, dyadic, 3) : 0.0;
                vviol_rest[i] = val(r, dyadic, 4);
                dvviol_on[i] = val(r, dyadic, 6) - 0.25;
                const int64_t lo = check_rng_int(r, nj - 1);   /* lower node of the next state */
                on_shift[i] = (lo - i) * c->stride[j];
                on_t[i] = weight(r, dyadic);
            }
            if (symmetric && j == 1) {   /* axis 0's terms, its shifts along this axis' stride */
                const bc_ddp_axis *a0 = &tb->axis[0];
                for (int64_t i = 0; i < nj; ++i) {
                    film_rest[i] = a0->film_rest[i];
                    dfilm_on[i] = a0->dfilm_on[i];
                    zviol[i] = a0->zviol[i];
                    vviol_rest[i] = a0->vviol_rest[i];
                    dvviol_on[i] = a0->dvviol_on[i];
                    on_shift[i] = a0->on_shift[i] / c->stride[0] * c->stride[1];
                    on_t[i] = a0->on_t[i];
                }
            }
            tb->axis[j] = (bc_ddp_axis){ film_rest, dfilm_on, zviol, vviol_rest, dvviol_on, on_shift, on_t };
        }
        int64_t *multi_base = pool_alloc(&c->pl, (size_t)(S * M) * sizeof(int64_t));
        double *multi_t = pool_alloc(&c->pl, (size_t)(S * M * n) * sizeof(double));
        double *multi_cost = pool_alloc(&c->pl, (size_t)(S * M) * sizeof(double));
        for (int64_t s = 0; s < S; ++s) {
            int mcol = 0;
            for (int cf = 1; cf < (1 << n); ++cf) {
                if ((cf & (cf - 1)) == 0) continue;
                const int64_t q = s * M + mcol++;
                int64_t base = 0, rem = s;
                for (int j = 0; j < n; ++j) {
                    const int64_t own = rem / c->stride[j];
                    rem %= c->stride[j];
                    /* connected cells move to a cell of their axis, the others stay on their node */
                    const int64_t ij = (cf >> j & 1) ? check_rng_int(r, shape[j] - 1) : own;
                    base += ij * c->stride[j];
                    multi_t[q * n + j] = (cf >> j & 1) ? weight(r, dyadic) : 0.0;
                }
                multi_base[q] = base;
                multi_cost[q] = check_rng_int(r, 6) == 0 || symmetric ? INFINITY : val(r, dyadic, 16);
            }
        }
        if (symmetric)   /* state (i, j) with i > j mirrors (j, i) */
            for (int64_t i = 0; i < shape[0]; ++i)
                for (int64_t j = 0; j < i; ++j) {
                    const int64_t q = i * c->stride[0] + j, qm = j * c->stride[0] + i, b = multi_base[qm];
                    multi_base[q] = (b % c->stride[0]) * c->stride[0] + b / c->stride[0];
                    multi_t[2 * q] = multi_t[2 * qm + 1];
                    multi_t[2 * q + 1] = multi_t[2 * qm];
                    multi_cost[q] = multi_cost[qm];
                }
        tb->multi_base = multi_base;
        tb->multi_t = multi_t;
        tb->multi_cost = multi_cost;
    }
    c->pb.ncell = n;
    for (int j = 0; j < n; ++j) c->pb.shape[j] = shape[j];
    c->pb.alpha_soc = 0.5;
    c->pb.alpha_voltage = 2.0;
    c->pb.ntab = NTAB;
    c->pb.tables = c->tabs;
}

/* ---- brute force -------------------------------------------------------------------------- */

/*
 * Value of configuration cf at state s with V = V_{k+1} (+inf if infeasible).  The multi_*
 * columns are the configurations with two or more cells in increasing order (as ddp.c reads them).
 */
static double brute_value(const ddp_case *c, const bc_ddp_table *tb, const double *V, int64_t s, int cf)
{
    const int n = c->n;
    int64_t idx[BC_DDP_MAXCELLS], rem = s;
    for (int j = 0; j < n; ++j) {
        idx[j] = rem / c->stride[j];
        rem %= c->stride[j];
    }
    double F = 0.0, Z = 0.0, W = 0.0;
    for (int j = 0; j < n; ++j) {
        F += tb->axis[j].film_rest[idx[j]];
        Z += tb->axis[j].zviol[idx[j]];
        W += tb->axis[j].vviol_rest[idx[j]];
    }
    const double az = c->pb.alpha_soc, av = c->pb.alpha_voltage;
    if (cf == 0) return F + az * Z * Z + av * W * W + V[s];
    if ((cf & (cf - 1)) == 0) {
        int j = 0;
        while (!(cf >> j & 1)) ++j;
        const bc_ddp_axis *ax = &tb->axis[j];
        const int64_t i = idx[j];
        if (!(ax->dfilm_on[i] < INFINITY)) return INFINITY;
        const double Wj = W + ax->dvviol_on[i];
        const double g = (F + ax->dfilm_on[i]) + az * Z * Z + av * Wj * Wj;
        const int64_t lo = s + ax->on_shift[i];
        const double t = ax->on_t[i];
        double next = 0.0;   /* corners of zero weight do not count (an infinite value there is harmless) */
        if (1.0 - t != 0.0) next += (1.0 - t) * V[lo];
        if (t != 0.0) next += t * V[lo + c->stride[j]];
        return g + next;
    }
    int mcol = 0;
    for (int q = 3; q < cf; ++q)
        if ((q & (q - 1)) != 0) ++mcol;
    const int64_t q = s * c->M + mcol;
    const double g = tb->multi_cost[q];
    if (!(g < INFINITY)) return INFINITY;
    const double *t = tb->multi_t + q * n;
    double next = 0.0;
    for (int m = 0; m < (1 << n); ++m) {
        if ((m & ~cf) != 0) continue;   /* sub-masks of cf: which moved cells take their upper node */
        double w = 1.0;
        int64_t off = tb->multi_base[q];
        for (int j = 0; j < n; ++j) {
            if (!(cf >> j & 1)) continue;
            if (m >> j & 1) {
                w *= t[j];
                off += c->stride[j];
            } else {
                w *= 1.0 - t[j];
            }
        }
        if (w != 0.0) next += w * V[off];
    }
    return g + next;
}

/* the recursion; gap (optional, K x S) receives second best - best (0: a tie; +inf: one choice) */
static void brute_backward(const ddp_case *c, int64_t K, const int32_t *step_table, const int32_t *forced,
                           const double *terminal, double *value0, uint8_t *policy, double *gap)
{
    const int64_t S = c->S;
    double *V = malloc((size_t)S * sizeof *V), *Vn = malloc((size_t)S * sizeof *Vn);
    memcpy(V, terminal, (size_t)S * sizeof *V);
    for (int64_t k = K - 1; k >= 0; --k) {
        const bc_ddp_table *tb = &c->tabs[step_table[k]];
        for (int64_t s = 0; s < S; ++s) {
            double best = INFINITY, second = INFINITY;
            int arg = BC_DDP_NONE;
            for (int cf = 0; cf < (1 << c->n); ++cf) {
                if (forced != NULL && forced[k] >= 0 && cf != forced[k]) continue;
                const double v = brute_value(c, tb, V, s, cf);
                if (v < best) {   /* strict: ties keep the lower configuration */
                    second = best;
                    best = v;
                    arg = cf;
                } else if (v < second) {
                    second = v;
                }
            }
            Vn[s] = best;
            policy[k * S + s] = (uint8_t)arg;
            if (gap) gap[k * S + s] = best < INFINITY ? second - best : INFINITY;
        }
        double *tmp = V;
        V = Vn;
        Vn = tmp;
    }
    memcpy(value0, V, (size_t)S * sizeof *V);
    free(V);
    free(Vn);
}

/* ---- the comparisons ---------------------------------------------------------------------- */

static int64_t total_ties = 0, total_none = 0;

static void check_against_brute(check_rng *r, int n, const int64_t *shape, int dyadic, int symmetric)
{
    ddp_case c;
    case_build(r, &c, n, shape, dyadic, symmetric);
    const int64_t S = c.S, K = 6;
    const int32_t step_table[6] = { 0, 1, 1, 0, 1, 0 };
    double *terminal = malloc((size_t)S * sizeof(double)), *v0 = malloc((size_t)S * sizeof(double));
    double *vb = malloc((size_t)S * sizeof(double)), *v2 = malloc((size_t)S * sizeof(double));
    double *vf = malloc((size_t)S * sizeof(double)), *gap = malloc((size_t)(K * S) * sizeof(double));
    uint8_t *pol = malloc((size_t)(K * S)), *polb = malloc((size_t)(K * S)), *pol2 = malloc((size_t)(K * S));
    int64_t ninf = 0;
    for (int64_t s = 0; s < S; ++s) {
        terminal[s] = check_rng_int(r, 10) == 0 ? INFINITY : val(r, dyadic, 64);
        ninf += !(terminal[s] < INFINITY);
    }
    if (symmetric)
        for (int64_t i = 0; i < shape[0]; ++i)
            for (int64_t j = 0; j < i; ++j) terminal[i * c.stride[0] + j] = terminal[j * c.stride[0] + i];
    bc_err err;
    bc_err_clear(&err);
    CHECK_EQ_INT(bc_ddp_backward(&c.pb, K, step_table, NULL, terminal, v0, pol, 1, NULL, &err), BC_OK);
    brute_backward(&c, K, step_table, NULL, terminal, vb, polb, gap);
    int64_t nties = 0, nnone = 0;
    for (int64_t s = 0; s < S; ++s) {
        CHECK(!isnan(v0[s]));
        if (dyadic) CHECK_EQ_DBL(v0[s], vb[s]);
        else if (vb[s] < INFINITY) CHECK_CLOSE(v0[s], vb[s], 1e-12 * (1.0 + fabs(vb[s])));
        else CHECK(v0[s] == INFINITY);
    }
    for (int64_t k = 0; k < K; ++k)
        for (int64_t s = 0; s < S; ++s) {
            const int64_t q = k * S + s;
            nnone += polb[q] == BC_DDP_NONE;
            nties += gap[q] == 0.0;
            if (dyadic || gap[q] > 1e-9) CHECK_MSG(pol[q] == polb[q], "n %d step %lld state %lld: %d vs %d", n,
                                                   (long long)k, (long long)s, pol[q], polb[q]);
        }
    if (dyadic) total_ties += nties;   /* exact ties for the best, where the tie rule decides */
    total_none += nnone;
    /* a cancel that stops before the first step: BC_EINTR, value0 = V_K = terminal, t_reached = K */
    bc_cancel stop;
    bc_cancel_init(&stop, poll_stop, NULL);
    stop.next = 0.0;
    CHECK_EQ_INT(bc_ddp_backward(&c.pb, K, step_table, NULL, terminal, v2, pol2, 1, &stop, &err), BC_EINTR);
    CHECK_EQ_DBL(err.t_reached, (double)K);
    CHECK(memcmp(v2, terminal, (size_t)S * sizeof *v2) == 0);
    bc_err_clear(&err);
    /* threads: the same numbers */
    CHECK_EQ_INT(bc_ddp_backward(&c.pb, K, step_table, NULL, terminal, v2, pol2, 2, NULL, &err), BC_OK);
    CHECK(memcmp(v0, v2, (size_t)S * sizeof *v0) == 0);
    CHECK(memcmp(pol, pol2, (size_t)(K * S)) == 0);
    /* a forced schedule: only that configuration where forced >= 0, an upper bound of the optimum */
    int32_t forced[6];
    for (int64_t k = 0; k < K; ++k) forced[k] = k % 3 == 1 ? -1 : (int32_t)check_rng_int(r, 1 << n);
    forced[0] = 0;
    CHECK_EQ_INT(bc_ddp_backward(&c.pb, K, step_table, forced, terminal, vf, pol2, 1, NULL, &err), BC_OK);
    brute_backward(&c, K, step_table, forced, terminal, vb, polb, NULL);
    for (int64_t s = 0; s < S; ++s) {
        if (dyadic) CHECK_EQ_DBL(vf[s], vb[s]);
        else if (vb[s] < INFINITY) CHECK_CLOSE(vf[s], vb[s], 1e-12 * (1.0 + fabs(vb[s])));
        else CHECK(vf[s] == INFINITY);
        if (v0[s] < INFINITY) CHECK(vf[s] >= v0[s] - 1e-12 * (1.0 + fabs(v0[s])));
        else CHECK(vf[s] == INFINITY);
    }
    for (int64_t k = 0; k < K; ++k)
        for (int64_t s = 0; s < S; ++s) {
            const uint8_t p = pol2[k * S + s];
            if (forced[k] >= 0) CHECK(p == forced[k] || p == BC_DDP_NONE);
            if (dyadic) CHECK_EQ_INT(p, polb[k * S + s]);
        }
    free(terminal);
    free(v0);
    free(vb);
    free(v2);
    free(vf);
    free(gap);
    free(pol);
    free(polb);
    free(pol2);
    pool_free(&c.pl);
}

/* One cell, two nodes, one step, every number chosen by hand. */
static void check_by_hand(void)
{
    const double film_rest[2] = { 0.5, 1.0 }, dfilm_on[2] = { 0.25, INFINITY }, zviol[2] = { 0.0, 0.5 };
    const double vviol_rest[2] = { 0.0, 0.25 }, dvviol_on[2] = { 0.5, 0.0 }, on_t[2] = { 1.0, 0.0 };
    const int64_t on_shift[2] = { 0, -1 };   /* node 0 -> cell 0 at t = 1 (node 1); node 1 infeasible */
    bc_ddp_problem pb;
    memset(&pb, 0, sizeof pb);
    bc_ddp_table tb;
    memset(&tb, 0, sizeof tb);
    tb.axis[0] = (bc_ddp_axis){ film_rest, dfilm_on, zviol, vviol_rest, dvviol_on, on_shift, on_t };
    pb.ncell = 1;
    pb.shape[0] = 2;
    pb.alpha_soc = 4.0;
    pb.alpha_voltage = 8.0;
    pb.ntab = 1;
    pb.tables = &tb;
    const int32_t step_table[1] = { 0 };
    double terminal[2] = { 3.0, 1.0 }, v0[2];
    uint8_t pol[2];
    bc_err err;
    bc_err_clear(&err);
    CHECK_EQ_INT(bc_ddp_backward(&pb, 1, step_table, NULL, terminal, v0, pol, 1, NULL, &err), BC_OK);
    /* node 0: rest 0.5 + 3 = 3.5; on: 0.75 + 8 * 0.5^2 + V(node 1) = 0.75 + 2 + 1 = 3.75: rest */
    CHECK_EQ_DBL(v0[0], 3.5);
    CHECK_EQ_INT(pol[0], 0);
    /* node 1: rest 1 + 4 * 0.25 + 8 * 0.0625 + 1 = 3.5; on is infeasible */
    CHECK_EQ_DBL(v0[1], 3.5);
    CHECK_EQ_INT(pol[1], 0);
    /* an infinite terminal value at node 0 with weight 0 (on from node 0 lands on node 1 exactly) */
    terminal[0] = INFINITY;
    CHECK_EQ_INT(bc_ddp_backward(&pb, 1, step_table, NULL, terminal, v0, pol, 1, NULL, &err), BC_OK);
    CHECK_EQ_DBL(v0[0], 3.75);
    CHECK_EQ_INT(pol[0], 1);
    /* everything infeasible at node 0 now: +inf and no configuration */
    terminal[1] = INFINITY;
    CHECK_EQ_INT(bc_ddp_backward(&pb, 1, step_table, NULL, terminal, v0, pol, 1, NULL, &err), BC_OK);
    CHECK(v0[0] == INFINITY && pol[0] == BC_DDP_NONE);
    CHECK(v0[1] == INFINITY && pol[1] == BC_DDP_NONE);
    /* forced "on" at node 1 (infeasible there) */
    terminal[0] = 3.0;
    terminal[1] = 1.0;
    const int32_t forced[1] = { 1 };
    CHECK_EQ_INT(bc_ddp_backward(&pb, 1, step_table, forced, terminal, v0, pol, 1, NULL, &err), BC_OK);
    CHECK_EQ_DBL(v0[0], 3.75);
    CHECK_EQ_INT(pol[0], 1);
    CHECK(v0[1] == INFINITY && pol[1] == BC_DDP_NONE);
}

static void check_bad_input(check_rng *r)
{
    const int64_t shape[2] = { 3, 4 };
    ddp_case c;
    case_build(r, &c, 2, shape, 1, 0);
    const int64_t S = c.S;
    double terminal[12] = { 0 }, v0[12];
    uint8_t pol[3 * 12];
    int32_t steps[3] = { 0, 1, 0 };
    bc_err err;
#define RUN(forced_) (bc_err_clear(&err), bc_ddp_backward(&c.pb, 3, steps, (forced_), terminal, v0, pol, 1, NULL, &err))
    CHECK_EQ_INT(S, 12);
    CHECK_EQ_INT(RUN(NULL), BC_OK);
    c.pb.ncell = 0;
    CHECK_EQ_INT(RUN(NULL), BC_EVALUE);
    c.pb.ncell = BC_DDP_MAXCELLS + 1;
    CHECK_EQ_INT(RUN(NULL), BC_EVALUE);
    c.pb.ncell = 2;
    bc_err_clear(&err);
    CHECK_EQ_INT(bc_ddp_backward(&c.pb, 0, steps, NULL, terminal, v0, pol, 1, NULL, &err), BC_EVALUE);
    c.pb.shape[1] = 1;
    CHECK_EQ_INT(RUN(NULL), BC_EVALUE);
    c.pb.shape[1] = 4;
    steps[1] = 2;
    CHECK_EQ_INT(RUN(NULL), BC_EVALUE);
    steps[1] = -1;
    CHECK_EQ_INT(RUN(NULL), BC_EVALUE);
    steps[1] = 1;
    const int32_t forced_bad[3] = { -1, 4, 0 }, forced_ok[3] = { -1, 3, 0 };
    CHECK_EQ_INT(RUN(forced_bad), BC_EVALUE);
    CHECK_EQ_INT(RUN(forced_ok), BC_OK);
    /* a single-cell next state off its axis: lower node n-1 (no upper node), or a shift across axes */
    bc_ddp_axis *ax = &c.tabs[1].axis[0];
    int64_t *shift = (int64_t *)ax->on_shift;
    double *ont = (double *)ax->on_t;
    const int64_t keep = shift[0];
    shift[0] = 2 * c.stride[0];   /* node 0 -> lower node 2 = n-1 */
    CHECK_EQ_INT(RUN(NULL), BC_EVALUE);
    shift[0] = 1;                 /* not a multiple of the stride */
    CHECK_EQ_INT(RUN(NULL), BC_EVALUE);
    shift[0] = -c.stride[0];      /* below node 0 */
    CHECK_EQ_INT(RUN(NULL), BC_EVALUE);
    shift[0] = keep;
    const double kt = ont[1];
    ont[1] = 1.5;
    CHECK_EQ_INT(RUN(NULL), BC_EVALUE);
    ont[1] = NAN;
    CHECK_EQ_INT(RUN(NULL), BC_EVALUE);
    ont[1] = kt;
    /* a multi-cell next state off the grid */
    int64_t *mb = (int64_t *)c.tabs[0].multi_base;
    const int64_t kb = mb[5];
    mb[5] = -1;
    CHECK_EQ_INT(RUN(NULL), BC_EVALUE);
    mb[5] = S - 1;   /* its upper corner would be past the end */
    CHECK_EQ_INT(RUN(NULL), BC_EVALUE);
    mb[5] = kb;
    CHECK_EQ_INT(RUN(NULL), BC_OK);
    CHECK(err.msg[0] == '\0');
#undef RUN
    pool_free(&c.pl);
}

int main(void)
{
    check_rng r = { 4242 };
    check_by_hand();
    const int64_t s1[1] = { 7 }, s2[2] = { 5, 4 }, s2sym[2] = { 4, 4 }, s3[3] = { 4, 3, 5 };
    const int64_t s6[6] = { 2, 2, 3, 2, 2, 2 };
    for (int rep = 0; rep < 4; ++rep) {
        check_against_brute(&r, 1, s1, 1, 0);
        check_against_brute(&r, 2, s2, 1, 0);
        check_against_brute(&r, 2, s2sym, 1, 1);
        check_against_brute(&r, 1, s1, 0, 0);
        check_against_brute(&r, 2, s2, 0, 0);
        check_against_brute(&r, 2, s2sym, 0, 1);
        check_against_brute(&r, 3, s3, 0, 0);
    }
    check_against_brute(&r, 3, s3, 1, 0);
    check_against_brute(&r, 6, s6, 0, 0);
    CHECK_MSG(total_ties > 20, "%lld ties", (long long)total_ties);   /* the tie rule was exercised ... */
    CHECK(total_none > 0);     /* ... and states where nothing is feasible */
    check_bad_input(&r);
    return check_report("test_ddp");
}
