/*
 * dfn/parallel/parallel.c -- N DFN cells in parallel behind relay switches: one coupled DAE on
 * SUNDIALS IDA (the full-model validation of thesis Chapter 4, Section 4.4; see parallel.h for the
 * contract), a client of the IDA session of dfn/sim/ida.h.
 *
 * Unknowns: y = [y_1, ..., y_N, V], y_j the state of cell j (layout of dfn/model/model.h, its current
 * I_j last) and V the shared terminal voltage of the connected cells [V].
 *
 * Equations (s_j = 1 when cell j's switch is closed, the pack current i0 > 0 discharges):
 *   cell j, every row but its current row : the DFN residual of residual.c (unchanged);
 *   cell j, current row, s_j = 1          : V_j(y_j) - V = 0          (common terminal voltage)
 *   cell j, current row, s_j = 0          : I_j = 0                   (open switch, no current)
 *   last row, some switch closed          : sum_j I_j - i0 = 0         (Kirchhoff at the bus)
 *   last row, every switch open           : V - V_hold = 0, i0 must be 0 (V is not defined; it
 *                                            is held at its value when the switches opened)
 * so the current split i_j is solved exactly at every instant (not per control step), in the
 * sense of eqs. 2.31-2.32 but with each cell's full electrochemistry behind its terminal.
 *
 * Index map: cell j occupies [j n, (j + 1) n), V sits at N n (n = model->n).
 *
 * Jacobian (KLU path): block diagonal from each cell's coloured difference quotients
 * (jac_sparse.c, with the cell's own input mode: voltage V or current 0), plus the coupling
 * entries, which are exact: d(current row of j)/dV = -s_j, d(last row)/dI_j = 1 when a switch is
 * closed, d(last row)/dV = 1 when none is.  Without KLU: dense LU with IDA's difference quotients
 * (the bus row and column couple every cell, so the band is as wide as the matrix).
 *
 * Boundary conditions: each cell's own (residual.c); nothing else couples the cells.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <sunmatrix/sunmatrix_sparse.h>

#include "core/sundials.h"
#include "dfn/model/jac_sparse.h"
#include "dfn/parallel/parallel.h"
#include "dfn/sim/ida.h"

#define BC_NAME(id, name) name,
const char *const bc_par_output_names[BC_PAR_OUT_CELLS] = { BC_PAR_OUTPUTS(BC_NAME) };
const char *const bc_par_cell_output_names[BC_PAR_NCELLOUT] = { BC_PAR_CELL_OUTPUTS(BC_NAME) };
const char *const bc_par_limit_names[BC_PAR_NLIM] = { BC_PAR_LIMITS(BC_NAME) };
#undef BC_NAME

struct bc_dfn_parallel {
    bc_dfn_model m;
    int ncell;
    int64_t nc, ntot;       /* cell state size, pack state size */
    SUNContext ctx;
    bc_ida ida;
    double *y, *yp;         /* the pack state and its derivative (ntot each) */
    double *id, *atol;      /* ntot each */
    double *scale;          /* cell fd increment scales (nc) */
    double *work;           /* 3 nc work vectors + floor (nc) + cell Jacobian values (csc.nnz) */
    double rtol;
    bc_dfn_csc csc;         /* one cell's pattern and colouring */
    sunindextype *colptr, *rowval;  /* the pack pattern */
    int64_t nnz;
    double t, i0, v_hold;
    int *sw;                /* current switch configuration (ncell) */
    int any_closed;
    int need_ic;
    double limits[BC_PAR_NLIM];
    bc_cancel *cancel;      /* polled between segments (NULL: never cancelled) */
};

static inline int64_t pack_i_V(const bc_dfn_parallel *s) { return s->ntot - 1; }
static inline double *cell_ptr(const bc_dfn_parallel *s, double *y, int j) { return y + (int64_t)j * s->nc; }

int bc_dfn_parallel_residual(const bc_dfn_model *m, int ncell, const int *sw, double i0, double v_hold,
                             const double *y, const double *yp, double *res)
{
    const int64_t nc = m->n, iI = bc_dfn_i_I(m), iV = (int64_t)ncell * nc;
    const double V = y[iV];
    double sum = 0.0;
    int any = 0;
    for (int j = 0; j < ncell; ++j) {
        const double *yj = y + j * nc;
        int st = sw[j] ? bc_dfn_residual(m, yj, yp + j * nc, BC_DFN_VOLTAGE, V, res + j * nc)
                       : bc_dfn_residual(m, yj, yp + j * nc, BC_DFN_CURRENT, 0.0, res + j * nc);
        if (st != 0) return st;
        sum += yj[iI];
        any |= sw[j] != 0;
    }
    res[iV] = any ? sum - i0 : V - v_hold;
    return 0;
}

static int pack_res(double t, N_Vector yy, N_Vector yp, N_Vector rr, void *user)
{
    (void)t;
    bc_dfn_parallel *s = (bc_dfn_parallel *)user;
    return bc_dfn_parallel_residual(&s->m, s->ncell, s->sw, s->i0, s->v_hold, N_VGetArrayPointer(yy),
                                    N_VGetArrayPointer(yp), N_VGetArrayPointer(rr));
}

#ifdef BC_HAVE_KLU
static int pack_jac(double t, double cj, N_Vector yy, N_Vector yp, N_Vector rr, SUNMatrix J, void *user,
                    N_Vector t1, N_Vector t2, N_Vector t3)
{
    (void)t; (void)t1; (void)t2; (void)t3;
    bc_dfn_parallel *s = (bc_dfn_parallel *)user;
    const int64_t nc = s->nc, iI = bc_dfn_i_I(&s->m), iV = pack_i_V(s);
    sunindextype *colptr = SUNSparseMatrix_IndexPointers(J), *rowval = SUNSparseMatrix_IndexValues(J);
    memcpy(colptr, s->colptr, ((size_t)s->ntot + 1) * sizeof *colptr);
    memcpy(rowval, s->rowval, (size_t)s->nnz * sizeof *rowval);
    double *data = SUNSparseMatrix_Data(J);
    double *y = N_VGetArrayPointer(yy), *ypv = N_VGetArrayPointer(yp), *r = N_VGetArrayPointer(rr);
    const double *av = s->atol;
    double *yw = s->work, *ypw = s->work + nc, *rw = s->work + 2 * nc, *floor = s->work + 3 * nc;
    double *cval = s->work + 4 * nc;
    const double sq = 1.4901161193847656e-08;
    for (int j = 0; j < s->ncell; ++j) {
        double *yj = cell_ptr(s, y, j);
        for (int64_t k = 0; k < nc; ++k)
            floor[k] = fmax(s->rtol * fabs(yj[k]) + av[j * nc + k], sq * s->scale[k]);
        int st = bc_dfn_jac_fd(&s->m, &s->csc, s->sw[j] ? BC_DFN_VOLTAGE : BC_DFN_CURRENT, s->sw[j] ? y[iV] : 0.0,
                               cj, yj, cell_ptr(s, ypv, j), cell_ptr(s, r, j), floor, yw, ypw, rw, cval);
        if (st != 0) return st;
        for (int64_t c = 0; c < nc; ++c) {
            sunindextype dst = s->colptr[j * nc + c];
            sunindextype len = s->csc.colptr[c + 1] - s->csc.colptr[c];
            memcpy(data + dst, cval + s->csc.colptr[c], (size_t)len * sizeof(double));
            if (c == iI) data[dst + len] = s->any_closed ? 1.0 : 0.0;  /* the bus row */
        }
    }
    sunindextype dst = s->colptr[iV];
    for (int j = 0; j < s->ncell; ++j) data[dst + j] = s->sw[j] ? -1.0 : 0.0;
    data[dst + s->ncell] = s->any_closed ? 0.0 : 1.0;
    return 0;
}

/* The pack pattern: each cell's block, its current column also in the bus row, and V's column. */
static int build_pattern(bc_dfn_parallel *s, bc_err *err)
{
    const int64_t nc = s->nc, iI = bc_dfn_i_I(&s->m), iV = pack_i_V(s);
    s->nnz = (int64_t)s->ncell * (s->csc.nnz + 1) + s->ncell + 1;
    s->colptr = (sunindextype *)malloc(((size_t)s->ntot + 1) * sizeof *s->colptr);
    s->rowval = (sunindextype *)malloc((size_t)s->nnz * sizeof *s->rowval);
    if (!s->colptr || !s->rowval) return bc_fail(err, BC_ENOMEM, "cannot allocate the pack Jacobian pattern");
    int64_t q = 0;
    for (int j = 0; j < s->ncell; ++j)
        for (int64_t c = 0; c < nc; ++c) {
            s->colptr[j * nc + c] = (sunindextype)q;
            for (sunindextype k = s->csc.colptr[c]; k < s->csc.colptr[c + 1]; ++k)
                s->rowval[q++] = (sunindextype)(j * nc) + s->csc.rowval[k];
            if (c == iI) s->rowval[q++] = (sunindextype)iV;
        }
    s->colptr[iV] = (sunindextype)q;
    for (int j = 0; j < s->ncell; ++j) s->rowval[q++] = (sunindextype)(j * nc + iI);
    s->rowval[q++] = (sunindextype)iV;
    s->colptr[s->ntot] = (sunindextype)q;
    if (q != s->nnz) return bc_fail(err, BC_EINTERNAL, "pack pattern: %lld entries, expected %lld", (long long)q,
                                    (long long)s->nnz);
    return BC_OK;
}
#endif

static void pack_voltage_limits(const bc_dfn_parallel *s, const double *y, double *g)
{
    double V = y[pack_i_V(s)];
    g[0] = isnan(s->limits[0]) ? 1.0 : V - s->limits[0];
    g[1] = isnan(s->limits[1]) ? 1.0 : s->limits[1] - V;
}

static int pack_root(double t, N_Vector yy, N_Vector yp, double *g, void *user)
{
    (void)t; (void)yp;
    pack_voltage_limits((const bc_dfn_parallel *)user, N_VGetArrayPointer(yy), g);
    return 0;
}

void bc_dfn_parallel_free(bc_dfn_parallel *s)
{
    if (s == NULL) return;
    bc_ida_close(&s->ida);
    free(s->rowval);
    free(s->colptr);
    bc_dfn_csc_free(&s->csc);
    free(s->sw);
    free(s->work);
    free(s->scale);
    free(s->y);
    free(s->yp);
    free(s->id);
    free(s->atol);
    if (s->ctx) SUNContext_Free(&s->ctx);
    free(s);
}

int bc_dfn_parallel_new(const bc_dfn_model *m, int ncell, double rtol, double atol, long max_steps,
                        bc_dfn_parallel **out, bc_err *err)
{
    *out = NULL;
    if (!(rtol > 0.0) || !(atol > 0.0) || !(rtol < 1.0) || !(atol < 1.0))
        return bc_fail(err, BC_EVALUE, "rtol and atol must be in (0, 1), got %g and %g", rtol, atol);
    if (ncell < 1 || ncell > BC_PAR_MAXCELLS)
        return bc_fail(err, BC_EVALUE, "ncell must be 1 to %d, got %d", BC_PAR_MAXCELLS, ncell);
    bc_dfn_parallel *s = (bc_dfn_parallel *)calloc(1, sizeof *s);
    if (s == NULL) return bc_fail(err, BC_ENOMEM, "cannot allocate the parallel cells");
    s->m = *m;
    s->ncell = ncell;
    s->nc = s->m.n;
    s->ntot = (int64_t)ncell * s->nc + 1;
    s->rtol = rtol;
    for (int k = 0; k < BC_PAR_NLIM; ++k) s->limits[k] = NAN;
    const size_t sz = (size_t)s->ntot * sizeof(double);
    s->y = (double *)malloc(sz);
    s->yp = (double *)malloc(sz);
    s->id = (double *)malloc(sz);
    s->atol = (double *)malloc(sz);
    s->sw = (int *)calloc((size_t)ncell, sizeof *s->sw);
    s->scale = (double *)malloc((size_t)s->nc * sizeof(double));
    double *soc = (double *)malloc((size_t)ncell * sizeof(double));
    if (!s->y || !s->yp || !s->id || !s->atol || !s->sw || !s->scale || !soc) {
        free(soc);
        bc_fail(err, BC_ENOMEM, "cannot allocate the parallel cells");
        goto fail;
    }
    if (bc_sun_context_create(&s->ctx) != 0) {
        free(soc);
        bc_fail(err, BC_ENOMEM, "SUNContext_Create failed");
        goto fail;
    }
    for (int j = 0; j < ncell; ++j) {
        bc_dfn_diff_id(&s->m, s->id + j * s->nc);
        bc_dfn_scales(&s->m, s->atol + j * s->nc);
    }
    s->id[s->ntot - 1] = 0.0;
    s->atol[s->ntot - 1] = 1.0;  /* V is weighed in volts */
    for (int64_t k = 0; k < s->ntot; ++k) s->atol[k] *= atol;
    bc_dfn_fd_scales(&s->m, s->scale);
    for (int j = 0; j < ncell; ++j) s->sw[j] = 1;
    s->any_closed = 1;
    for (int j = 0; j < ncell; ++j) soc[j] = 0.5;
    bc_dfn_parallel_rest(s, 0.0, soc, NULL);
    free(soc);

    bc_ida_spec sp;
    memset(&sp, 0, sizeof sp);
    sp.n = s->ntot;
    sp.res = pack_res;
    sp.root = pack_root;
    sp.nroot = BC_PAR_NLIM;
    sp.user = s;
    sp.id = s->id;
    sp.atol = s->atol;
    sp.rtol = rtol;
    sp.max_steps = max_steps > 0 ? max_steps : BC_DFN_MAX_STEPS_DEFAULT;
#ifdef BC_HAVE_KLU
    if (bc_dfn_csc_build(&s->m, &s->csc, err) != BC_OK) goto fail;
    if (build_pattern(s, err) != BC_OK) goto fail;
    s->work = (double *)malloc((size_t)(4 * s->nc + s->csc.nnz) * sizeof(double));
    if (s->work == NULL) {
        bc_fail(err, BC_ENOMEM, "cannot allocate the pack Jacobian work");
        goto fail;
    }
    sp.ls = BC_IDA_KLU;
    sp.nnz = s->nnz;
    sp.jac = pack_jac;
    sp.dq_per_jac = s->csc.ncolor;  /* one coloured sweep covers every cell */
#else
    sp.ls = BC_IDA_DENSE;
#endif
    if (bc_ida_open(&s->ida, s->ctx, &sp, s->y, s->yp, err) != BC_OK) goto fail;
    *out = s;
    return BC_OK;
fail:
    bc_dfn_parallel_free(s);
    return err->status;
}

void bc_dfn_parallel_set_cancel(bc_dfn_parallel *s, bc_cancel *c) { s->cancel = c; }
int bc_dfn_parallel_ncell(const bc_dfn_parallel *s) { return s->ncell; }
int64_t bc_dfn_parallel_size(const bc_dfn_parallel *s) { return s->ntot; }
const bc_dfn_model *bc_dfn_parallel_model(const bc_dfn_parallel *s) { return &s->m; }
double bc_dfn_parallel_time(const bc_dfn_parallel *s) { return s->t; }

void bc_dfn_parallel_get_state(const bc_dfn_parallel *s, double *y)
{
    memcpy(y, s->y, (size_t)s->ntot * sizeof(double));
}

void bc_dfn_parallel_set_state(bc_dfn_parallel *s, double t, const double *y)
{
    memcpy(s->y, y, (size_t)s->ntot * sizeof(double));
    memset(s->yp, 0, (size_t)s->ntot * sizeof(double));
    s->t = t;
    s->need_ic = 1;
}

void bc_dfn_parallel_rest(bc_dfn_parallel *s, double t, const double *soc, const double *delta)
{
    double vsum = 0.0;
    for (int j = 0; j < s->ncell; ++j) {
        bc_dfn_rest_state(&s->m, soc[j], delta ? delta + (int64_t)j * s->m.nn : NULL, cell_ptr(s, s->y, j),
                          cell_ptr(s, s->yp, j));
        vsum += bc_dfn_voltage(&s->m, cell_ptr(s, s->y, j));
    }
    s->y[pack_i_V(s)] = vsum / s->ncell;
    s->yp[pack_i_V(s)] = 0.0;
    s->t = t;
    s->need_ic = 1;
}

void bc_dfn_parallel_stats(const bc_dfn_parallel *s, bc_dfn_stats *st)
{
    memset(st, 0, sizeof *st);
    bc_ida_add_stats(&s->ida, st);
}

static void write_row(const bc_dfn_parallel *s, double t, double *out, int64_t row)
{
    const int N = s->ncell;
    const double *y = s->y;
    double *o = out + row * bc_par_nout(N);
    const int64_t iI = bc_dfn_i_I(&s->m);
    double sum = 0.0;
    o[BC_PAR_OUT_T] = t;
    o[BC_PAR_OUT_V] = y[pack_i_V(s)];
    for (int j = 0; j < N; ++j) {
        const double *yj = y + (int64_t)j * s->nc;
        o[bc_par_col(N, BC_PAR_CELL_I, j)] = yj[iI];
        o[bc_par_col(N, BC_PAR_CELL_SOC, j)] = bc_dfn_soc(&s->m, yj);
        o[bc_par_col(N, BC_PAR_CELL_DELTA, j)] = bc_dfn_mean_delta(&s->m, yj);
        o[bc_par_col(N, BC_PAR_CELL_V, j)] = bc_dfn_voltage(&s->m, yj);
        sum += yj[iI];
    }
    o[BC_PAR_OUT_I] = sum;
}

/* The pack current the present state carries (the continuation's start). */
static double pack_current_now(void *user)
{
    const bc_dfn_parallel *s = (const bc_dfn_parallel *)user;
    double sum = 0.0;
    for (int j = 0; j < s->ncell; ++j) sum += s->y[(int64_t)j * s->nc + bc_dfn_i_I(&s->m)];
    return sum;
}

struct row_ctx {
    bc_dfn_parallel *s;
    double *out;
    int64_t *row;
};

static void row_cb(void *ctx, double t)
{
    struct row_ctx *c = (struct row_ctx *)ctx;
    write_row(c->s, t, c->out, (*c->row)++);
}

int bc_dfn_parallel_run(bc_dfn_parallel *s, int64_t nseg, const double *seg_t, const double *seg_I, const int *seg_sw,
                        int64_t nout, const double *t_out, const double *limits, double *out, int64_t *nrow, int *term,
                        bc_err *err)
{
    int64_t row = 0, k_out = 0;
    const int N = s->ncell, nq = bc_par_nout(N);
    *nrow = 0;
    *term = 0;
    for (int q = 0; q < BC_PAR_NLIM; ++q) s->limits[q] = limits[q];
    if (seg_t[0] != s->t) s->need_ic = 1;
    s->t = seg_t[0];
    for (int64_t k = 0; k < nseg; ++k) {
        double tend = seg_t[k + 1];
        const int *sw = seg_sw + k * N;
        if (bc_cancelled(s->cancel)) {
            bc_fail(err, BC_EINTR, "interrupted at t = %g s (segment %lld of %lld)", s->t, (long long)k, (long long)nseg);
            err->t_reached = s->t;
            goto done;
        }
        int changed = s->need_ic || seg_I[k] != s->i0, any = 0;
        for (int j = 0; j < N; ++j) {
            int c = sw[j] != 0;
            changed |= c != s->sw[j];
            any |= c;
        }
        if (!any && seg_I[k] != 0.0) {
            bc_fail(err, BC_EVALUE, "seg_sw: segment %lld: every switch is open but the pack current is %g A (not 0)",
                    (long long)k, seg_I[k]);
            goto done;
        }
        if (changed) {
            if (!any) s->v_hold = s->y[pack_i_V(s)];
            for (int j = 0; j < N; ++j) s->sw[j] = sw[j] != 0;
            s->any_closed = any;
            s->i0 = seg_I[k];
            /* no continuation with every switch open: the pack current is 0 then */
            if (bc_ida_restart(&s->ida, s->t, tend, any ? &s->i0 : NULL, pack_current_now, s,
                               "IDACalcIC (consistent pack split)", err) != BC_OK)
                goto done;
            s->need_ic = 0;
        }
        double g[BC_PAR_NLIM];
        pack_voltage_limits(s, s->y, g);
        for (int q = 0; q < BC_PAR_NLIM; ++q)
            if (g[q] < 0.0 && any) {
                *term = q + 1;
                goto done;
            }
        while (k_out < nout && t_out[k_out] <= s->t) write_row(s, t_out[k_out++], out, row++);
        if (tend <= s->t) continue;
        struct row_ctx rc = { s, out, &row };
        double tr = s->t;
        int q, st = bc_ida_advance(&s->ida, tend, t_out, nout, &k_out, BC_PAR_NLIM, row_cb, &rc,
                                   "IDASolve (parallel cells)", &tr, &q, err);
        if (st != BC_IDA_END) {
            s->t = tr > s->t ? tr : s->t;  /* a failure: the time of the state IDA returns */
            if (st == BC_IDA_ROOT) *term = q + 1;
            else err->t_reached = s->t;
            s->need_ic = 1;
            goto done;
        }
        s->t = tend;
    }
done:
    if (row == 0 || out[(row - 1) * nq + BC_PAR_OUT_T] != s->t) write_row(s, s->t, out, row++);
    *nrow = row;
    return err->status;
}
