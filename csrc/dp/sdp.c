/*
 * sdp.c -- the sweeps of modified policy iteration for the shortest-path SDP (see sdp.h).
 *
 * Equations (Moura 2011, eqs. 3.20-3.21; Bertsekas, Dynamic Programming and Optimal Control II, ch. 2):
 *     Q(s, k)  = g[k] + sum_a' P[r(s), a'] * Jlin_a'(base[k], t[k]),   r(s) = iv(s)*na + ia(s)
 *     (T J)(s) = min_k Q(s, k),   (T_mu J)(s) = Q(s, mu(s)),   J(vehicle-off) = 0.
 *
 * Index map: state s = ((iw*nv + iv)*ns + isoc)*na + ia; the cost-to-go J is an array
 * (nw, nv, ns, na) in C order, so J[g*na + a'] with the 3-D grid index g = (iw*nv + iv)*ns + isoc.
 * A cell's corners are base + {0, 1}*SW + {0, 1}*SV + {0, 1} with SW = nv*ns, SV = ns.
 *
 * Boundary conditions: next states are clamped to the grid on each axis (t = 0 or 1 at an edge);
 * the off state contributes nothing (its cost-to-go is 0), so rows of P may sum to less than one.
 *
 * Improvement contracts the chain one vehicle speed at a time, Hb[ia, g] = sum_a' P[iv, ia, a'] J[g, a']
 * (na x nw*nv*ns values, in L2 while the states of that speed use it), so each pair then costs one
 * trilinear interpolation of Hb[ia(s), .] instead of na of them.  Evaluation lists, once per
 * policy, the distinct contracted values E[r, g] its states read (~70,000 for ~950,000 corner
 * reads on the PHEV grid); each sweep computes those (dot products over a', vectorised on a
 * zero-padded J) and blends eight per state.
 */
#include "dp/sdp_impl.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/compiler.h"
#include "core/parallel.h"
#include "interp/interp.h"

/*
 * The sweeps are built three times on x86-64 Linux with GCC: for x86-64-v4 (AVX-512), x86-64-v3
 * (AVX2 + FMA) and the baseline, picked at load time (ifunc), so the build flags stay portable.
 * Multiply-adds may be fused (fp-contract=fast; ISO C mode turns that off by default): the clones
 * then round differently in the last bit (~1e-16 relative), each deterministically.
 */
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__)
#define SDP_HOT_FMA __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default"), \
                                   optimize("fp-contract=fast")))
#else
#define SDP_HOT_FMA
#endif

#define SDP_PREFETCH 192   /* pairs ahead: the pair arrays stream from memory */

/* ---- policy improvement ------------------------------------------------------------------ */

/*
 * Improvement works one vehicle speed iv at a time: the states (., iv, ., .) use only the chain's
 * rows r = iv*na + ia, so each worker contracts those na rows into a block
 *     Hb[ia, g] = sum_a' P[iv, ia, a'] J[g, a']      (na x G values, ~1.3 MB on the default grid)
 * that stays in L2 while the states of that speed read it; each pair then costs one trilinear
 * interpolation of Hb[ia(s), .].  The speeds are dealt to the workers from both ends (0, nv-1, 1,
 * ...) so that each contiguous share mixes slow and fast speeds (their pair counts differ).
 */
typedef struct {
    const bc_sdp_problem *pb;
    const double *g;
    const double *Jt;   /* J transposed to (na, G) */
    double *Jnew;
    int64_t *pos;
    int32_t *ctrl;      /* NULL, or the control id of pos (-1 without controls) */
} improve_job;

static inline int64_t sdp_speed_of_task(int64_t j, int64_t nv) { return j % 2 == 0 ? j / 2 : nv - 1 - j / 2; }

/*
 * Hb[ia, g] for g in the grid, through the transposed Jt[a', g]: the inner loop runs along g
 * (independent sums, so it vectorises without reassociating the sum over a'), in blocks of g that
 * keep the block of Hb in L1.
 */
#define SDP_GBLOCK 512
SDP_HOT_FMA static void contract_speed(const bc_sdp_problem *pb, const double *Jt, int64_t iv, double *Hb)
{
    const int64_t G = bc_sdp_ngrid3(pb), na = pb->na;
    for (int64_t g0 = 0; g0 < G; g0 += SDP_GBLOCK) {
        const int64_t g1 = g0 + SDP_GBLOCK < G ? g0 + SDP_GBLOCK : G;
        for (int64_t ia = 0; ia < na; ++ia) {
            const double *p = pb->P + (iv * na + ia) * na;
            double *restrict h = Hb + ia * G;
            for (int64_t q = g0; q < g1; ++q) h[q] = 0.0;
            for (int64_t a = 0; a < na; ++a) {
                const double pa = p[a];
                if (pa == 0.0) continue;
                const double *restrict jt = Jt + a * G;
                for (int64_t q = g0; q < g1; ++q) h[q] += pa * jt[q];
            }
        }
    }
}

SDP_HOT_FMA static int improve_range(void *ctx, int64_t begin, int64_t end)
{
    const improve_job *job = (const improve_job *)ctx;
    const bc_sdp_problem *pb = job->pb;
    const int64_t G = bc_sdp_ngrid3(pb), sw = sdp_stride_w(pb), sv = sdp_stride_v(pb), nnz = bc_sdp_nnz(pb);
    const int64_t na = pb->na, ns = pb->ns, nv = pb->nv;
    const uint32_t hi = (uint32_t)(G - 1 - sw - sv - 1);   /* the largest valid cell (all corners inside) */
    double *Hb = malloc((size_t)(na * G) * sizeof *Hb);
    if (Hb == NULL) return BC_ENOMEM;
    int status = BC_OK;
    for (int64_t j = begin; j < end && status != BC_EVALUE; ++j) {
        const int64_t iv = sdp_speed_of_task(j, nv);
        contract_speed(pb, job->Jt, iv, Hb);
        for (int64_t iw = 0; iw < pb->nw && status != BC_EVALUE; ++iw) {
            const int64_t s0 = (iw * nv + iv) * ns * na;
            for (int64_t s = s0; s < s0 + ns * na; ++s) {
                const double *h = Hb + (s % na) * G;
                double best = INFINITY;
                int64_t kbest = -1;
                int32_t cbest = INT32_MAX;
                for (int64_t k = pb->indptr[s]; k < pb->indptr[s + 1]; ++k) {
                    /* no per-pair finiteness test: g and J are finite on entry, so a non-finite q can
                     * only be an overflow, and that shows in Jnew (checked once after the sweep) */
                    const int64_t kp = k + SDP_PREFETCH < nnz ? k + SDP_PREFETCH : k;   /* stay inside */
                    __builtin_prefetch(pb->t + 3 * kp);
                    __builtin_prefetch(job->g + kp);
                    __builtin_prefetch(pb->base + kp);
                    const int32_t b = pb->base[k];
                    if ((uint32_t)b > hi) {   /* the one check of the cells: before the read */
                        status = BC_EVALUE;
                        break;
                    }
                    const double q = job->g[k] + sdp_blend8(h + b, 1, sv, sw, pb->t[3 * k], pb->t[3 * k + 1],
                                                                pb->t[3 * k + 2]);
                    if (q < best) {
                        best = q;
                        kbest = k;
                        cbest = pb->controls[k];
                    } else if (q == best && pb->controls[k] < cbest) {   /* controls are read on ties only */
                        kbest = k;
                        cbest = pb->controls[k];
                    }
                }
                if (status == BC_EVALUE) break;
                job->Jnew[s] = kbest >= 0 ? best : (pb->indptr[s + 1] == pb->indptr[s] ? pb->empty_cost : NAN);
                job->pos[s] = kbest;
                if (job->ctrl != NULL) job->ctrl[s] = kbest >= 0 ? cbest : -1;
                if (!isfinite(job->Jnew[s])) status = BC_ESOLVER;
            }
        }
    }
    free(Hb);
    return status;
}

/* Empty states that copy a live state's cost-to-go (fill_src), after a sweep wrote the live ones. */
static void sdp_fill(const bc_sdp_problem *pb, double *J)
{
    if (pb->fill_src == NULL) return;
    const int64_t S = bc_sdp_nstates(pb);
    for (int64_t s = 0; s < S; ++s)
        if (pb->fill_src[s] >= 0) J[s] = J[pb->fill_src[s]];
}

int bc_sdp_improve(const bc_sdp_problem *pb, const double *g, const double *J, double *Jnew, int64_t *pos,
                   int32_t *ctrl, int nthreads, bc_err *err)
{
    const int64_t S = bc_sdp_nstates(pb), G = bc_sdp_ngrid3(pb);
    double *Jt = malloc((size_t)(G * pb->na) * sizeof *Jt);
    if (Jt == NULL)
        return bc_fail(err, BC_ENOMEM, "sdp: no memory for the %lld x %lld contracted table", (long long)pb->na,
                       (long long)G);
    for (int64_t q = 0; q < G; ++q)
        for (int64_t a = 0; a < pb->na; ++a) Jt[a * G + q] = J[q * pb->na + a];
    improve_job job = { pb, g, Jt, Jnew, pos, ctrl };
    int st = bc_parallel_for(nthreads, pb->nv, 1, improve_range, &job);
    if (st == BC_OK) sdp_fill(pb, Jnew);
    if (st == BC_EVALUE) {   /* name the first pair without a cell (a serial scan, on this path only) */
        const int64_t nnz = bc_sdp_nnz(pb), hi = G - 1 - sdp_stride_w(pb) - sdp_stride_v(pb) - 1;
        int64_t k = 0;
        while (k < nnz && pb->base[k] >= 0 && pb->base[k] <= hi) ++k;
        bc_fail(err, BC_EVALUE, "base: pair %lld has no cell on the grid", (long long)k);
    } else if (st == BC_ESOLVER) {
        for (int64_t s = 0; s < S; ++s)
            if (!isfinite(Jnew[s])) {
                bc_fail(err, BC_ESOLVER, "policy improvement: non-finite cost-to-go at state %lld "
                        "(the iteration diverged: improper policies with negative cost?)", (long long)s);
                break;
            }
        bc_fail(err, BC_ESOLVER, "policy improvement: non-finite Q value");
    } else if (st == BC_ENOMEM) {
        bc_fail(err, st, "sdp: no memory for the %lld x %lld contracted table", (long long)pb->na, (long long)G);
    } else if (st != BC_OK) {
        bc_fail(err, st, "sdp: policy improvement failed");
    }
    free(Jt);
    return st;
}


int bc_sdp_expected_field(const bc_sdp_problem *pb, const double *J, double *H, bc_err *err)
{
    const int64_t G = bc_sdp_ngrid3(pb), na = pb->na;
    double *Jt = malloc((size_t)(G * na) * sizeof *Jt);
    if (Jt == NULL)
        return bc_fail(err, BC_ENOMEM, "sdp: no memory for the %lld x %lld transposed table", (long long)na,
                       (long long)G);
    for (int64_t q = 0; q < G; ++q)
        for (int64_t a = 0; a < na; ++a) Jt[a * G + q] = J[q * na + a];
    for (int64_t iv = 0; iv < pb->nv; ++iv) contract_speed(pb, Jt, iv, H + iv * na * G);
    free(Jt);
    return BC_OK;
}

SDP_HOT_FMA void bc_sdp_slice(const bc_sdp_problem *pb, const double *H, int nrow, const int64_t *rows, const double *w,
                              int64_t iv, double tv, double *S)
{
    const int64_t G = bc_sdp_ngrid3(pb), ns = pb->ns, sw = sdp_stride_w(pb), sv = sdp_stride_v(pb);
    for (int64_t q = 0; q < pb->nw * ns; ++q) S[q] = 0.0;
    for (int k = 0; k < nrow; ++k) {
        const double *h = H + rows[k] * G + iv * sv, wk = w[k];
        for (int64_t iw = 0; iw < pb->nw; ++iw) {
            const double *h0 = h + iw * sw, *h1 = h0 + sv;
            double *s = S + iw * ns;
            for (int64_t is = 0; is < ns; ++is) s[is] += wk * sdp_lerp(h0[is], h1[is], tv);
        }
    }
}

SDP_HOT_FMA double bc_sdp_slice_at(const bc_sdp_problem *pb, const double *S, int64_t iw, int64_t is, double tw,
                                   double ts)
{
    const double *c = S + iw * pb->ns + is, *d = c + pb->ns;
    return sdp_lerp(sdp_lerp(c[0], c[1], ts), sdp_lerp(d[0], d[1], ts), tw);
}


/* ---- truncated policy evaluation ---------------------------------------------------------- */

/*
 * A sweep for the policy mu is, per state s with a pair,
 *     Jnext(s) = g_mu(s) + sum_c w_c(s) * E[r(s), cell(s) + off_c],   E[r, q] = sum_a' P[r, a'] J[q, a']
 * (the twin's order: the chain first, then the trilinear weights).  The states of a policy read
 * only a few of the R x G values E: on the 20^3 x 21 PHEV grid about 70,000 distinct (r, q) for
 * 950,000 corner reads.  So each call lists the distinct entries once (per speed, with a marker
 * table of na x G), and each sweep computes those entries -- one dot product of length na, on a
 * zero-padded copy of J whose rows hold J[q, a'] for a' < na then zeros up to nap (a multiple of
 * SDP_LANES), so that it is nap/SDP_LANES vector multiply-adds -- then blends eight of them per
 * state.  States without controls are constants (the penalty) or copies (fill_src).
 */
#define SDP_LANES 8

#if defined(__GNUC__)
typedef double sdp_vec __attribute__((vector_size(SDP_LANES * sizeof(double))));
#define SDP_HAVE_VEC 1
/* sum of the lanes in a fixed order (deterministic) */
#define SDP_HSUM(e) ((((e)[0] + (e)[4]) + ((e)[2] + (e)[6])) + (((e)[1] + (e)[5]) + ((e)[3] + (e)[7])))
#endif

typedef struct {
    double t[3];    /* the pair's weights along omega_e, v, soc */
    double g;       /* stage cost of the policy's pair */
    int32_t e[8];   /* the entry E[r(s), cell + off_c] of corner c = (omega_e bit << 2) | (v bit << 1) | soc bit */
    int32_t dst;    /* the state's padded index (s / na) * nap + s % na */
    int32_t unused;
} sdp_item;   /* 72 bytes: the weights are recomputed per sweep (cheaper than streaming 40 more bytes) */

typedef struct {
    int32_t jrow;   /* offset of the row J[q, .] in the padded J: q * nap */
    int32_t prow;   /* offset of the row P[r, .] in the padded P: r * nap */
} sdp_entry;

#define SDP_EVAL_BLOCK 2048   /* items (or entries) per block: the unit of the convergence reduction */

typedef struct {
    const sdp_item *items;
    int64_t nitems;
    const sdp_entry *entries;
    int64_t nentries;
    const double *Pp;       /* (nv * na, nap), zero-padded */
    int64_t nap;
    double *E;              /* nentries */
    const double *cur;
    double *nxt;
    double *bdiff, *bmax;   /* per block of items: max |nxt - cur|, max |nxt| */
    uint8_t *bbad;          /* per block of items: a non-finite value */
} eval_job;

/* padded index of state s */
static inline int64_t sdp_pad_index(int64_t s, int64_t na, int64_t nap) { return (s / na) * nap + s % na; }

/* E for the entries of one block; nq = nap / SDP_LANES, a constant when inlined from entries_range */
static inline __attribute__((always_inline)) void entries_block(const eval_job *job, int64_t b, const int64_t nq)
{
    const int64_t i0 = b * SDP_EVAL_BLOCK;
    const int64_t i1 = i0 + SDP_EVAL_BLOCK < job->nentries ? i0 + SDP_EVAL_BLOCK : job->nentries;
    for (int64_t i = i0; i < i1; ++i) {
        const double *j = job->cur + job->entries[i].jrow, *p = job->Pp + job->entries[i].prow;
#ifdef SDP_HAVE_VEC
        sdp_vec acc = { 0.0 };
        BC_UNROLL
        for (int64_t q = 0; q < nq; ++q) acc += ((const sdp_vec *)j)[q] * ((const sdp_vec *)p)[q];
        job->E[i] = SDP_HSUM(acc);
#else
        double acc = 0.0;
        for (int64_t a = 0; a < nq * SDP_LANES; ++a) acc += j[a] * p[a];
        job->E[i] = acc;
#endif
    }
}

SDP_HOT_FMA static int entries_range(void *ctx, int64_t begin, int64_t end)
{
    const eval_job *job = (const eval_job *)ctx;
    const int64_t nq = job->nap / SDP_LANES;
    for (int64_t b = begin; b < end; ++b) {
        switch (nq) {   /* up to 32 accelerations: constant trip counts */
        case 1: entries_block(job, b, 1); break;
        case 2: entries_block(job, b, 2); break;
        case 3: entries_block(job, b, 3); break;
        case 4: entries_block(job, b, 4); break;
        default: entries_block(job, b, nq); break;
        }
    }
    return BC_OK;
}

SDP_HOT_FMA static int blend_range(void *ctx, int64_t begin, int64_t end)
{
    const eval_job *job = (const eval_job *)ctx;
    const double *restrict E = job->E, *restrict cur = job->cur;
    double *restrict nxt = job->nxt;
    for (int64_t b = begin; b < end; ++b) {
        const int64_t i0 = b * SDP_EVAL_BLOCK;
        const int64_t i1 = i0 + SDP_EVAL_BLOCK < job->nitems ? i0 + SDP_EVAL_BLOCK : job->nitems;
        double dmax = 0.0, jmax = 0.0;
        int bad = 0;
        for (int64_t i = i0; i < i1; ++i) {
            const sdp_item *it = job->items + i;
            const double *t = it->t;
            const int32_t *e = it->e;
            const double uw = 1.0 - t[0], uv = 1.0 - t[1], us = 1.0 - t[2];
            const double w00 = uw * uv, w01 = uw * t[1], w10 = t[0] * uv, w11 = t[0] * t[1];   /* (omega_e, v) */
            const double lo = (w00 * us * E[e[0]] + w00 * t[2] * E[e[1]]) + (w01 * us * E[e[2]] + w01 * t[2] * E[e[3]]);
            const double hi = (w10 * us * E[e[4]] + w10 * t[2] * E[e[5]]) + (w11 * us * E[e[6]] + w11 * t[2] * E[e[7]]);
            const double v = it->g + (lo + hi);
            nxt[it->dst] = v;
            if (!isfinite(v)) bad = 1;
            const double d = fabs(v - cur[it->dst]), m = fabs(v);
            if (d > dmax) dmax = d;
            if (m > jmax) jmax = m;
        }
        job->bdiff[b] = dmax;
        job->bmax[b] = jmax;
        job->bbad[b] = (uint8_t)bad;
    }
    return BC_OK;
}

/* aligned, zeroed buffer of n doubles (the padding lanes must read as 0) */
static double *sdp_vec_alloc(int64_t n)
{
    const size_t bytes = ((size_t)(n > 0 ? n : 1) * sizeof(double) + 63) / 64 * 64;
    double *x = aligned_alloc(64, bytes);
    if (x != NULL) memset(x, 0, bytes);
    return x;
}

/*
 * Items and entries of the policy pos, one speed iv at a time (the rows r = iv*na + ia of its
 * states): mark[ia * G + q] is the entry of (r, q) or -1, reset after each speed.  Returns -1, or a
 * pair without a cell on the grid (checked before its corners are used).
 */
static int64_t sdp_list_entries(const bc_sdp_problem *pb, const double *g, const int64_t *pos, int64_t nap,
                                int32_t *mark, sdp_item *items, sdp_entry *entries, int64_t *nentries)
{
    const int64_t G = bc_sdp_ngrid3(pb), na = pb->na, ns = pb->ns, nv = pb->nv;
    const int64_t sw = sdp_stride_w(pb), sv = sdp_stride_v(pb);
    const int64_t hi = G - 1 - sw - sv - 1;   /* the largest valid cell (all corners inside the grid) */
    const int64_t off[8] = { 0, 1, sv, sv + 1, sw, sw + 1, sw + sv, sw + sv + 1 };   /* corner c = (w, v, soc) bits */
    int64_t ni = 0, ne = 0;
    for (int64_t iv = 0; iv < nv; ++iv) {
        const int64_t e0 = ne;
        for (int64_t iw = 0; iw < pb->nw; ++iw) {
            const int64_t s0 = (iw * nv + iv) * ns * na;
            for (int64_t s = s0; s < s0 + ns * na; ++s) {
                const int64_t k = pos[s];
                if (s + 48 < s0 + ns * na && pos[s + 48] >= 0) {   /* scattered pairs: fetch ahead */
                    __builtin_prefetch(pb->t + 3 * pos[s + 48]);
                    __builtin_prefetch(g + pos[s + 48]);
                    __builtin_prefetch(pb->base + pos[s + 48]);
                }
                if (k < 0) continue;
                const int64_t ia = s % na, base = pb->base[k];
                if (base < 0 || base > hi) return k;
                sdp_item *it = items + ni++;
                for (int d = 0; d < 3; ++d) it->t[d] = pb->t[3 * k + d];
                it->g = g[k];
                it->dst = (int32_t)sdp_pad_index(s, na, nap);
                it->unused = 0;
                for (int c = 0; c < 8; ++c) {
                    const int64_t q = base + off[c];
                    int32_t *m = mark + ia * G + q;
                    if (*m < 0) {
                        *m = (int32_t)ne;
                        entries[ne].jrow = (int32_t)(q * nap);
                        entries[ne].prow = (int32_t)((iv * na + ia) * nap);
                        ++ne;
                    }
                    it->e[c] = *m;
                }
            }
        }
        for (int64_t i = e0; i < ne; ++i)   /* reset this speed's marks */
            mark[(entries[i].prow / nap - iv * na) * G + entries[i].jrow / nap] = -1;
    }
    *nentries = ne;
    return -1;
}

int bc_sdp_evaluate(const bc_sdp_problem *pb, const double *g, const int64_t *pos, double *J, int max_iter,
                    double tol, int *iters, double *resid, int nthreads, bc_cancel *cancel, bc_err *err)
{
    const int64_t S = bc_sdp_nstates(pb), G = bc_sdp_ngrid3(pb), na = pb->na, R = pb->nv * pb->na;
    const int64_t nap = (na + SDP_LANES - 1) / SDP_LANES * SDP_LANES;
    const int64_t nnz = bc_sdp_nnz(pb);
    *iters = 0;
    *resid = NAN;
    int64_t nlive = 0, nfill = 0;
    for (int64_t s = 0; s < S; ++s) {
        const int64_t k = pos[s];
        if (pb->indptr[s + 1] == pb->indptr[s] ? k != -1 : (k < pb->indptr[s] || k >= pb->indptr[s + 1] || k >= nnz))
            return bc_fail(err, BC_EVALUE, "pos: pair %lld is not admissible at state %lld", (long long)k,
                           (long long)s);
        if (k >= 0) ++nlive;   /* (its cell is checked when the pairs are listed) */
        else if (pb->fill_src != NULL && pb->fill_src[s] >= 0) ++nfill;
    }
    if (G * nap > INT32_MAX || R * nap > INT32_MAX || 8 * nlive > INT32_MAX)
        return bc_fail(err, BC_EVALUE, "sdp: %lld grid points x %lld accelerations (or %lld states) exceed the "
                       "32-bit offsets of policy evaluation", (long long)G, (long long)nap, (long long)nlive);
    const int64_t nconst = S - nlive - nfill, nblock = (nlive + SDP_EVAL_BLOCK - 1) / SDP_EVAL_BLOCK;
    int st = BC_OK;
    sdp_item *items = malloc((size_t)(nlive > 0 ? nlive : 1) * sizeof *items);
    sdp_entry *entries = malloc((size_t)(8 * nlive > 0 ? 8 * nlive : 1) * sizeof *entries);
    int32_t *mark = malloc((size_t)(na * G) * sizeof *mark);
    int64_t *fill = malloc((size_t)(2 * nfill + nconst + 1) * sizeof *fill);   /* (dst, src) pairs, then dst */
    double *Pp = sdp_vec_alloc(R * nap);
    double *buf0 = sdp_vec_alloc(G * nap), *buf1 = sdp_vec_alloc(G * nap);
    double *E = NULL;
    double *bdiff = malloc((size_t)(nblock + 1) * 2 * sizeof *bdiff);
    uint8_t *bbad = malloc((size_t)(nblock + 1));
    if (items == NULL || entries == NULL || mark == NULL || fill == NULL || Pp == NULL || buf0 == NULL
        || buf1 == NULL || bdiff == NULL || bbad == NULL) {
        st = bc_fail(err, BC_ENOMEM, "sdp: no memory for %lld states", (long long)S);
        goto done;
    }
    for (int64_t r = 0; r < R; ++r)
        for (int64_t a = 0; a < na; ++a) Pp[r * nap + a] = pb->P[r * na + a];
    int64_t *cfill = fill + 2 * nfill;
    for (int64_t s = 0, f = 0, c = 0; s < S; ++s) {
        const int64_t dst = sdp_pad_index(s, na, nap);
        buf0[dst] = J[s];
        if (pos[s] >= 0) continue;
        if (pb->fill_src != NULL && pb->fill_src[s] >= 0) {
            fill[2 * f] = dst;
            fill[2 * f + 1] = sdp_pad_index(pb->fill_src[s], na, nap);
            ++f;
        } else {
            cfill[c++] = dst;
        }
    }
    for (int64_t q = 0; q < na * G; ++q) mark[q] = -1;
    int64_t nent = 0;
    const int64_t kbad = sdp_list_entries(pb, g, pos, nap, mark, items, entries, &nent);
    if (kbad >= 0) {
        st = bc_fail(err, BC_EVALUE, "base: pair %lld has no cell on the grid", (long long)kbad);
        goto done;
    }
    E = malloc((size_t)(nent > 0 ? nent : 1) * sizeof *E);
    if (E == NULL) {
        st = bc_fail(err, BC_ENOMEM, "sdp: no memory for %lld states", (long long)S);
        goto done;
    }
    eval_job job = { items, nlive, entries, nent, Pp, nap, E, buf0, buf1, bdiff, bdiff + nblock + 1, bbad };
    const int64_t nblock_e = (nent + SDP_EVAL_BLOCK - 1) / SDP_EVAL_BLOCK;
    double *cur = buf0, *nxt = buf1;   /* Jacobi sweeps, swapping the two buffers */
    for (int it = 0; it < max_iter; ++it) {
        if (bc_cancelled(cancel)) {
            st = bc_fail(err, BC_EINTR, "policy evaluation interrupted after %d sweeps", it);
            break;
        }
        job.cur = cur;
        job.nxt = nxt;
        st = bc_parallel_for(nthreads, nblock_e, 1, entries_range, &job);
        if (st == BC_OK) st = bc_parallel_for(nthreads, nblock, 1, blend_range, &job);
        if (st != BC_OK) {
            bc_fail(err, st, "sdp: policy evaluation failed");
            break;
        }
        double dmax = 0.0, jmax = 0.0;
        int bad = 0;
        for (int64_t b = 0; b < nblock; ++b) {
            bad |= bbad[b];
            if (job.bdiff[b] > dmax) dmax = job.bdiff[b];
            if (job.bmax[b] > jmax) jmax = job.bmax[b];
        }
        for (int64_t c = 0; c < nconst; ++c) nxt[cfill[c]] = pb->empty_cost;
        for (int64_t f = 0; f < nfill; ++f) nxt[fill[2 * f]] = nxt[fill[2 * f + 1]];
        for (int64_t q = 0; q < nfill + nconst; ++q) {
            const int64_t dst = q < nfill ? fill[2 * q] : cfill[q - nfill];
            const double v = nxt[dst], d = fabs(v - cur[dst]), m = fabs(v);
            if (!isfinite(v)) bad = 1;
            if (d > dmax) dmax = d;
            if (m > jmax) jmax = m;
        }
        if (bad) {
            int64_t first = 0;
            while (first < S && isfinite(nxt[sdp_pad_index(first, na, nap)])) ++first;
            st = bc_fail(err, BC_ESOLVER, "policy evaluation: non-finite cost-to-go at state %lld after %d sweeps "
                         "(the policy is improper or the costs overflow)", (long long)first, it);
            break;
        }
        double *tmp = cur;
        cur = nxt;
        nxt = tmp;
        *iters = it + 1;
        *resid = dmax > 0.0 ? dmax / jmax : 0.0;
        if (*resid <= tol) break;
    }
    for (int64_t s = 0; s < S; ++s) J[s] = cur[sdp_pad_index(s, na, nap)];   /* the last finite iterate */
done:
    free(bbad);
    free(bdiff);
    free(E);
    free(buf1);
    free(buf0);
    free(Pp);
    free(fill);
    free(mark);
    free(entries);
    free(items);
    return st;
}
