/*
 * phev/controller.c -- the controller of controller.h.
 */
#include "phev/controller.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define BC_NAME(id, name) name,
const char *const bc_phev_mode_names[BC_PHEV_NMODE] = { BC_PHEV_MODES(BC_NAME) };
const char *const bc_phev_candidate_names[BC_PHEV_NCAND] = { BC_PHEV_CANDIDATES(BC_NAME) };
const char *const bc_phev_source_names[BC_PHEV_NSOURCE] = { BC_PHEV_SOURCES(BC_NAME) };
#undef BC_NAME

int bc_phev_ctrl_init(bc_phev_ctrl *c, const bc_ps_model *ps, const bc_ps_feas *feas, const bc_sdp_problem *pb,
                      const double *grid_a, const int32_t *policy, const double *J, const double *u, int64_t nu,
                      const bc_phev_cost *cost, uint32_t reject, int mode, int candidates, bc_err *err)
{
    memset(c, 0, sizeof *c);
    if (mode < 0 || mode >= BC_PHEV_NMODE) return bc_fail(err, BC_EVALUE, "mode: unknown code %d", mode);
    if (candidates < 0 || candidates >= BC_PHEV_NCAND)
        return bc_fail(err, BC_EVALUE, "candidates: unknown code %d", candidates);
    if (nu < 1) return bc_fail(err, BC_EVALUE, "control_values: no controls");
    if (pb->na < 2) return bc_fail(err, BC_EVALUE, "the acceleration axis needs at least 2 nodes, got %lld",
                                   (long long)pb->na);
    int st = bc_phev_cost_check(cost, err);
    if (st != BC_OK) return st;
    const int64_t S = bc_sdp_nstates(pb), nnz = bc_sdp_nnz(pb);
    for (int64_t s = 0; s < S; ++s)
        if (policy[s] < -1 || policy[s] >= nu)
            return bc_fail(err, BC_EVALUE, "policy: id %d at state %lld is not a control", policy[s], (long long)s);
    for (int64_t k = 0; k < nnz; ++k)
        if (pb->controls[k] < 0 || pb->controls[k] >= nu)
            return bc_fail(err, BC_EVALUE, "the problem's pair %lld has control id %d, outside the %lld controls",
                           (long long)k, pb->controls[k], (long long)nu);
    for (int64_t j = 0; j < 2 * nu; ++j)
        if (!isfinite(u[j])) return bc_fail(err, BC_EVALUE, "controls: not finite at control %lld", (long long)(j / 2));
    for (int64_t s = 0; s < S; ++s)
        if (!isfinite(J[s])) return bc_fail(err, BC_EVALUE, "J: the cost-to-go is not finite at state %lld", (long long)s);
    c->model = *ps;
    if (feas != NULL) {
        c->feas = *feas;
        c->model.feas = &c->feas;
    } else {
        c->model.feas = NULL;
    }
    c->pb = pb;
    c->grid_a = grid_a;
    c->policy = policy;
    c->u = u;
    c->nu = nu;
    c->cost = *cost;
    c->reject = reject;
    c->mode = mode;
    c->candidates = candidates;
    const int64_t sh3[3] = { pb->nw, pb->nv, pb->ns }, sh4[4] = { pb->nw, pb->nv, pb->ns, pb->na };
    const double *g3[3] = { pb->grid_w, pb->grid_v, pb->grid_s }, *g4[4] = { pb->grid_w, pb->grid_v, pb->grid_s, grid_a };
    if ((st = bc_interp_init(&c->it3, 3, sh3, g3, NULL, 1, BC_INTERP_CLAMP, err)) != BC_OK) return st;
    if ((st = bc_interp_init(&c->it4, 4, sh4, g4, NULL, 1, BC_INTERP_CLAMP, err)) != BC_OK) return st;
    const int64_t n = pb->nv * pb->na * bc_sdp_ngrid3(pb);
    c->H = malloc((size_t)n * sizeof *c->H);
    if (c->H == NULL) return bc_fail(err, BC_ENOMEM, "controller: no memory for the %lld-value field", (long long)n);
    st = bc_sdp_expected_field(pb, J, c->H, err);
    if (st != BC_OK) {
        bc_phev_ctrl_free(c);
        return st;
    }
    /* each state's offline set as a bit set: the cell's union is then a few word ORs per corner */
    c->words = (nu + 63) / 64;
    c->bits = calloc((size_t)(S * c->words), sizeof *c->bits);
    if (c->bits == NULL) {
        bc_phev_ctrl_free(c);
        return bc_fail(err, BC_ENOMEM, "controller: no memory for the %lld states' control sets", (long long)S);
    }
    for (int64_t s = 0; s < S; ++s)
        for (int64_t p = pb->indptr[s]; p < pb->indptr[s + 1]; ++p)
            c->bits[s * c->words + pb->controls[p] / 64] |= UINT64_C(1) << (pb->controls[p] % 64);
    return BC_OK;
}

void bc_phev_ctrl_free(bc_phev_ctrl *c)
{
    free(c->H);
    free(c->bits);
    c->H = NULL;
    c->bits = NULL;
}

int bc_phev_work_init(bc_phev_work *w, const bc_phev_ctrl *c, bc_err *err)
{
    w->mark = malloc((size_t)c->words * sizeof *w->mark);
    w->ids = malloc((size_t)c->nu * sizeof *w->ids);
    w->slice = malloc((size_t)(c->pb->nw * c->pb->ns) * sizeof *w->slice);
    if (w->mark == NULL || w->ids == NULL || w->slice == NULL) {
        bc_phev_work_free(w);
        return bc_fail(err, BC_ENOMEM, "controller: no memory for its scratch");
    }
    return BC_OK;
}

void bc_phev_work_free(bc_phev_work *w)
{
    free(w->mark);
    free(w->ids);
    free(w->slice);
    w->mark = NULL;
    w->ids = NULL;
    w->slice = NULL;
}

/* The chain rows around (v, a) and their bilinear weights (zero weights left out). */
typedef struct {
    int n;
    int64_t row[4];
    double w[4];
} va_rows;

static void locate_va(const bc_phev_ctrl *c, double v, double a, va_rows *r)
{
    int64_t iv, ia;
    double tv, ta;
    bc_interp_locate(&c->it4, 1, v, &iv, &tv);
    bc_interp_locate(&c->it4, 3, a, &ia, &ta);
    const int64_t na = c->pb->na;
    r->n = 0;
    for (int bv = 0; bv < 2; ++bv)
        for (int ba = 0; ba < 2; ++ba) {
            const double w = (bv ? tv : 1.0 - tv) * (ba ? ta : 1.0 - ta);
            if (w == 0.0) continue;
            r->row[r->n] = (iv + bv) * na + ia + ba;
            r->w[r->n++] = w;
        }
}

/* The step's slice of the expected cost-to-go field at the next speed v1 (shared by every candidate). */
static void step_slice(const bc_phev_ctrl *c, const va_rows *r, double v1, double *S)
{
    int64_t iv;
    double tv;
    bc_interp_locate(&c->it3, 1, v1, &iv, &tv);
    bc_sdp_slice(c->pb, c->H, r->n, r->row, r->w, iv, tv, S);
}

static inline double expected_cost(const bc_phev_ctrl *c, const double *S, const double *next)
{
    int64_t iw, is;
    double tw, ts;
    bc_interp_locate(&c->it3, 0, next[0], &iw, &tw);
    bc_interp_locate(&c->it3, 2, next[2], &is, &ts);
    return bc_sdp_slice_at(c->pb, S, iw, is, tw, ts);
}

static inline double pair_cost(const bc_phev_ctrl *c, const bc_ps_state *sp, const bc_ps_out *o)
{
    return bc_phev_stage_cost(&c->cost, sp->soc, o->next[2], o->fuel * c->model.p.dt, sp->pq.voc, o->icell);
}

/* The grid cell of x on the four axes (lower corner indices and weights). */
static void locate4(const bc_phev_ctrl *c, const double *x, int64_t *i, double *t)
{
    for (int d = 0; d < 4; ++d) bc_interp_locate(&c->it4, d, x[d], &i[d], &t[d]);
}

static inline int64_t state_index(const bc_sdp_problem *pb, const int64_t *i)
{
    return ((i[0] * pb->nv + i[1]) * pb->ns + i[2]) * pb->na + i[3];
}

/* Candidate ids in increasing order: the union of the offline sets of the cell's 16 corners, or all. */
static int64_t candidate_list(const bc_phev_ctrl *c, bc_phev_work *w, const double *x, int all)
{
    if (all) {
        for (int64_t j = 0; j < c->nu; ++j) w->ids[j] = (int32_t)j;
        return c->nu;
    }
    const bc_sdp_problem *pb = c->pb;
    const int64_t nw = c->words;
    int64_t i[4], k[4];
    double t[4];
    locate4(c, x, i, t);
    uint64_t *acc = w->mark;
    for (int64_t q = 0; q < nw; ++q) acc[q] = 0;
    for (int corner = 0; corner < 16; ++corner) {
        for (int d = 0; d < 4; ++d) k[d] = i[d] + ((corner >> (3 - d)) & 1);
        const uint64_t *b = c->bits + state_index(pb, k) * nw;
        for (int64_t q = 0; q < nw; ++q) acc[q] |= b[q];
    }
    int64_t n = 0;
    for (int64_t q = 0; q < nw; ++q)
        for (uint64_t m = acc[q]; m != 0; m &= m - 1) w->ids[n++] = (int32_t)(q * 64 + __builtin_ctzll(m));
    return n;
}

/*
 * argmin of Q over the candidates admissible at the prepared state under `reject`; 0 if none is.
 * soc_weight > 0 adds soc_weight x (how far SOC' leaves the window) to Q: with the SOC window relaxed,
 * the least violation wins and Q breaks ties.
 */
static int bellman(const bc_phev_ctrl *c, const bc_phev_work *w, int64_t n, const bc_ps_state *sp,
                   const double *S, uint32_t reject, double soc_weight, bc_phev_choice *ch)
{
    double best = INFINITY, bg = NAN;
    int32_t bid = -1, prev = -1;
    bc_ps_out o;
    int evaluated = 0;
    for (int64_t j = 0; j < n; ++j) {
        const int32_t id = w->ids[j];
        const double *u = c->u + 2 * id;
        /* with the engine off, or commanded off, T_MG1 does not act: the same outcome as the previous
         * candidate of equal T_e, which won any tie already (lower id) */
        if (prev >= 0 && u[0] == c->u[2 * prev] && (!sp->on || !(u[0] > 0.0))) continue;
        prev = id;
        bc_ps_eval(&c->model, sp, u, &o, 0);
        ++evaluated;
        if (!bc_ps_admissible(&c->model, sp, &o, reject)) continue;
        const double g = pair_cost(c, sp, &o);
        double q = g + expected_cost(c, S, o.next);
        if (soc_weight > 0.0) {
            const double hi = o.next[2] - c->model.p.soc_max, lo = c->model.p.soc_min - o.next[2];
            q += soc_weight * (hi > 0.0 ? hi : (lo > 0.0 ? lo : 0.0));
        }
        if (q < best) {   /* increasing ids: the first minimum is the lowest id */
            best = q;
            bid = id;
            bg = g;
        }
    }
    ch->ncand += evaluated;
    if (bid < 0) return 0;
    ch->id = bid;
    ch->u[0] = c->u[2 * bid];
    ch->u[1] = c->u[2 * bid + 1];
    ch->g = bg;
    ch->q = best;
    bc_ps_eval(&c->model, sp, ch->u, &ch->out, 1);
    return 1;
}

/*
 * The last relaxation: the trace asks an acceleration a > 0 that no control can give (the battery's
 * power, with the engine off or starting, is the usual limit).  The vehicle takes, for this step, the
 * largest acceleration a' in [0, a) at which a control satisfies all but M/G2's torque limit and the
 * SOC window (bisection to a / 2^10), and the traction it did not get is added to the unmet column at
 * M/G2 (t2_req_ext(a) - t2_req_ext(a')).  The loop then resumes the trace.  0 if even a' = 0 fails.
 */
static int accel_limited(const bc_phev_ctrl *c, const bc_phev_work *w, int64_t n, const double *x, const double *S,
                         uint32_t relax, bc_phev_choice *ch)
{
    if (!(x[3] > 0.0)) return 0;
    double xa[4] = { x[0], x[1], x[2], 0.0 }, lo = 0.0, hi = x[3], t2_lo = 0.0;
    bc_ps_state sp;
    bc_ps_prepare(&c->model, xa, &sp, 1);
    if (sp.bad || !bellman(c, w, n, &sp, S, relax, 1e9, ch)) return 0;
    bc_phev_choice keep = *ch;
    t2_lo = sp.t2_req_ext;
    for (int it = 0; it < 10; ++it) {
        xa[3] = 0.5 * (lo + hi);
        bc_ps_prepare(&c->model, xa, &sp, 1);
        if (!sp.bad && bellman(c, w, n, &sp, S, relax, 1e9, ch)) {
            lo = xa[3];
            t2_lo = sp.t2_req_ext;
            keep = *ch;
        } else {
            hi = xa[3];
        }
    }
    keep.ncand = ch->ncand;
    *ch = keep;
    ch->out.detail[BC_PS_D_TB] += ch->sp.t2_req_ext - t2_lo;
    return 1;
}

/* Try one control (values u, id or -1): admissible at the state? Fills the choice if so. */
static int try_control(const bc_phev_ctrl *c, const bc_ps_state *sp, const double *u, int32_t id, int source,
                       bc_phev_choice *ch)
{
    ch->ncand += 1;
    bc_ps_eval(&c->model, sp, u, &ch->out, 1);
    if (!bc_ps_admissible(&c->model, sp, &ch->out, c->reject)) return 0;
    ch->id = id;
    ch->u[0] = u[0];
    ch->u[1] = u[1];
    ch->source = source;
    ch->g = pair_cost(c, sp, &ch->out);
    ch->q = NAN;
    return 1;
}

/* Nearest mode: the nearest grid state's control, then the cell's corners nearest first. */
static int nearest(const bc_phev_ctrl *c, const double *x, const int64_t *i, const double *t, const bc_ps_state *sp,
                   bc_phev_choice *ch)
{
    const bc_sdp_problem *pb = c->pb;
    const double *axes[4] = { pb->grid_w, pb->grid_v, pb->grid_s, c->grid_a };
    int64_t k[4];
    for (int d = 0; d < 4; ++d) {   /* the nearer node; halfway goes to the lower one */
        const double *g = axes[d];
        k[d] = fabs(x[d] - g[i[d]]) <= fabs(g[i[d] + 1] - x[d]) ? i[d] : i[d] + 1;
    }
    const int32_t id0 = c->policy[state_index(pb, k)];
    if (id0 >= 0 && try_control(c, sp, c->u + 2 * id0, id0, BC_PHEV_S_POLICY, ch)) return 1;
    /* the corners by distance in cell units (stable: ties keep the corner order) */
    double dist[16];
    int order[16];
    for (int corner = 0; corner < 16; ++corner) {
        double d2 = 0.0;
        for (int d = 0; d < 4; ++d) {
            const double e = (double)((corner >> (3 - d)) & 1) - t[d];
            d2 += e * e;
        }
        dist[corner] = d2;
        int j = corner;
        while (j > 0 && dist[order[j - 1]] > d2) {
            order[j] = order[j - 1];
            --j;
        }
        order[j] = corner;
    }
    int32_t tried[17];
    int ntried = 0;
    tried[ntried++] = id0;
    for (int q = 0; q < 16; ++q) {
        for (int d = 0; d < 4; ++d) k[d] = i[d] + ((order[q] >> (3 - d)) & 1);
        const int32_t id = c->policy[state_index(pb, k)];
        if (id < 0) continue;
        int seen = 0;
        for (int j = 0; j < ntried; ++j) seen |= tried[j] == id;
        if (seen) continue;
        tried[ntried++] = id;
        if (try_control(c, sp, c->u + 2 * id, id, BC_PHEV_S_CORNER, ch)) return 1;
    }
    return 0;
}

/* Linear mode: the corners' control values blended multilinearly (corners without a control left out). */
static int linear(const bc_phev_ctrl *c, const int64_t *i, const double *t, const bc_ps_state *sp, bc_phev_choice *ch)
{
    const bc_sdp_problem *pb = c->pb;
    double u[2] = { 0.0, 0.0 }, wsum = 0.0;
    int64_t k[4];
    for (int corner = 0; corner < 16; ++corner) {
        double w = 1.0;
        for (int d = 0; d < 4; ++d) {
            const int b = (corner >> (3 - d)) & 1;
            k[d] = i[d] + b;
            w *= b ? t[d] : 1.0 - t[d];
        }
        if (w == 0.0) continue;
        const int32_t id = c->policy[state_index(pb, k)];
        if (id < 0) continue;
        u[0] += w * c->u[2 * id];
        u[1] += w * c->u[2 * id + 1];
        wsum += w;
    }
    if (!(wsum > 0.0)) return 0;
    u[0] /= wsum;
    u[1] /= wsum;
    return try_control(c, sp, u, -1, BC_PHEV_S_POLICY, ch);
}

int bc_phev_choose(const bc_phev_ctrl *c, bc_phev_work *w, const double *x, bc_phev_choice *ch, bc_err *err)
{
    ch->id = -1;
    ch->ncand = 0;
    ch->g = ch->q = NAN;
    ch->source = BC_PHEV_S_BELLMAN;
    bc_ps_prepare(&c->model, x, &ch->sp, 1);
    if (ch->sp.bad)
        return bc_fail(err, BC_EVALUE, "x: invalid state (omega_e = %g rad/s, v = %g m/s, SOC = %g, a = %g m/s^2)",
                       x[0], x[1], x[2], x[3]);
    int64_t i[4];
    double t[4];
    locate4(c, x, i, t);
    if (c->mode == BC_PHEV_M_NEAREST && nearest(c, x, i, t, &ch->sp, ch)) return BC_OK;
    if (c->mode == BC_PHEV_M_LINEAR && (linear(c, i, t, &ch->sp, ch) || nearest(c, x, i, t, &ch->sp, ch)))
        return BC_OK;
    va_rows r;
    locate_va(c, x[1], x[3], &r);
    step_slice(c, &r, ch->sp.v1, w->slice);
    const double *S = w->slice;
    const int rescue = c->mode != BC_PHEV_M_BELLMAN;
    int64_t n = candidate_list(c, w, x, c->candidates == BC_PHEV_C_ALL);
    if (bellman(c, w, n, &ch->sp, S, c->reject, 0.0, ch)) {
        ch->source = rescue ? BC_PHEV_S_RESCUE : BC_PHEV_S_BELLMAN;
        return BC_OK;
    }
    n = candidate_list(c, w, x, 1);
    if (c->candidates == BC_PHEV_C_CELL && bellman(c, w, n, &ch->sp, S, c->reject, 0.0, ch)) {
        ch->source = rescue ? BC_PHEV_S_RESCUE : BC_PHEV_S_WIDENED;
        return BC_OK;
    }
    /* nothing satisfies every constraint: the relaxations of the module comment, in order */
    const uint32_t relax1 = c->reject & ~(uint32_t)BC_PS_MG2_TORQUE, relax2 = relax1 & ~(uint32_t)BC_PS_SOC;
    if (bellman(c, w, n, &ch->sp, S, relax1, 0.0, ch)) {
        ch->source = BC_PHEV_S_TRACTION;
        return BC_OK;
    }
    if (bellman(c, w, n, &ch->sp, S, relax2, 1e9, ch)) {
        ch->source = BC_PHEV_S_SOC_BOUND;
        return BC_OK;
    }
    if (accel_limited(c, w, n, x, S, relax2, ch)) {
        ch->source = BC_PHEV_S_ACCEL;
        return BC_OK;
    }
    return bc_fail(err, BC_EVALUE, "no admissible control at omega_e = %.6g rad/s, v = %.6g m/s, SOC = %.6g, "
                   "a = %.6g m/s^2 (not even with M/G2's torque limit and the SOC window relaxed, nor at a lower "
                   "acceleration)", x[0], x[1], x[2], x[3]);
}

int bc_phev_explain(const bc_phev_ctrl *c, const double *x, int64_t n, const int32_t *ids, double *g, double *ej,
                    uint8_t *ok, bc_err *err)
{
    bc_ps_state sp;
    bc_ps_prepare(&c->model, x, &sp, 1);
    if (sp.bad) return bc_fail(err, BC_EVALUE, "x: invalid state");
    va_rows r;
    locate_va(c, x[1], x[3], &r);
    double *S = malloc((size_t)(c->pb->nw * c->pb->ns) * sizeof *S);
    if (S == NULL) return bc_fail(err, BC_ENOMEM, "explain: no memory for the slice");
    step_slice(c, &r, sp.v1, S);
    bc_ps_out o;
    int st = BC_OK;
    for (int64_t j = 0; j < n; ++j) {
        if (ids[j] < 0 || ids[j] >= c->nu) {
            st = bc_fail(err, BC_EVALUE, "ids: %d is not a control", ids[j]);
            break;
        }
        bc_ps_eval(&c->model, &sp, c->u + 2 * ids[j], &o, 0);
        ok[j] = (uint8_t)bc_ps_admissible(&c->model, &sp, &o, c->reject);
        g[j] = ok[j] ? pair_cost(c, &sp, &o) : NAN;
        ej[j] = ok[j] ? expected_cost(c, S, o.next) : NAN;
    }
    free(S);
    return st;
}
