/*
 * parallel.c -- N DFN cells in parallel behind relay switches: one coupled DAE on SUNDIALS IDA
 * (the full-model validation of thesis Chapter 4, Section 4.4; see parallel.h for the contract).
 *
 * Unknowns: y = [y_1, ..., y_N, V], y_j the state of cell j (layout of dfn_model.h, its current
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
 * closed, d(last row)/dV = 1 when none is.  Without KLU: dense LU with IDA's difference quotients.
 *
 * Boundary conditions: each cell's own (residual.c); nothing else couples the cells.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <nvector/nvector_serial.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>
#include <sunmatrix/sunmatrix_sparse.h>
#ifdef BC_HAVE_KLU
#include <sunlinsol/sunlinsol_klu.h>
#endif

#include "bc_sundials.h"
#include "ida_advance.h"
#include "jac_sparse.h"
#include "parallel.h"

struct bc_dfn_pack {
    bc_dfn_model m;
    int ncell;
    int64_t nc, ntot;       /* cell state size, pack state size */
    SUNContext ctx;
    void *mem;
    N_Vector yy, yp, id, atolv, ysave, ypsave;
    double *scale;          /* cell fd increment scales (nc) */
    double *work;           /* 3 nc work vectors + floor (nc) + cell Jacobian values (csc.nnz) */
    double rtol;
    bc_dfn_csc csc;         /* one cell's pattern and colouring */
    sunindextype *colptr, *rowval;  /* the pack pattern */
    int64_t nnz;
    int sparse;
    SUNMatrix A;
    SUNLinearSolver LS;
    double t, i0, v_hold;
    int *sw;                /* current switch configuration (ncell) */
    int any_closed;
    int need_ic;
    double limits[BC_PACK_NLIM];
    long stats[BC_PACK_NSTAT];
    bc_err sink;
};

static inline int64_t pack_i_V(const bc_dfn_pack *s) { return s->ntot - 1; }
static inline double *cell_ptr(const bc_dfn_pack *s, double *y, int j) { (void)s; return y + (int64_t)j * s->nc; }

int bc_dfn_pack_residual(const bc_dfn_model *m, int ncell, const int *sw, double i0, double v_hold, const double *y,
                         const double *yp, double *res)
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
    bc_dfn_pack *s = (bc_dfn_pack *)user;
    return bc_dfn_pack_residual(&s->m, s->ncell, s->sw, s->i0, s->v_hold, N_VGetArrayPointer(yy),
                                N_VGetArrayPointer(yp), N_VGetArrayPointer(rr));
}

#ifdef BC_HAVE_KLU
static int pack_jac(double t, double cj, N_Vector yy, N_Vector yp, N_Vector rr, SUNMatrix J, void *user,
                    N_Vector t1, N_Vector t2, N_Vector t3)
{
    (void)t; (void)t1; (void)t2; (void)t3;
    bc_dfn_pack *s = (bc_dfn_pack *)user;
    const int64_t nc = s->nc, iI = bc_dfn_i_I(&s->m), iV = pack_i_V(s);
    sunindextype *colptr = SUNSparseMatrix_IndexPointers(J), *rowval = SUNSparseMatrix_IndexValues(J);
    memcpy(colptr, s->colptr, ((size_t)s->ntot + 1) * sizeof *colptr);
    memcpy(rowval, s->rowval, (size_t)s->nnz * sizeof *rowval);
    double *data = SUNSparseMatrix_Data(J);
    double *y = N_VGetArrayPointer(yy), *ypv = N_VGetArrayPointer(yp), *r = N_VGetArrayPointer(rr);
    const double *av = N_VGetArrayPointer(s->atolv);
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
static int build_pattern(bc_dfn_pack *s, bc_err *err)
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

static void pack_voltage_limits(const bc_dfn_pack *s, const double *y, double *g)
{
    double V = y[pack_i_V(s)];
    g[0] = isnan(s->limits[0]) ? 1.0 : V - s->limits[0];
    g[1] = isnan(s->limits[1]) ? 1.0 : s->limits[1] - V;
}

static int pack_root(double t, N_Vector yy, N_Vector yp, double *g, void *user)
{
    (void)t; (void)yp;
    pack_voltage_limits((const bc_dfn_pack *)user, N_VGetArrayPointer(yy), g);
    return 0;
}

void bc_dfn_pack_free(bc_dfn_pack *s)
{
    if (s == NULL) return;
    IDAFree(&s->mem);
    if (s->LS) SUNLinSolFree(s->LS);
    if (s->A) SUNMatDestroy(s->A);
    free(s->rowval);
    free(s->colptr);
    bc_dfn_csc_free(&s->csc);
    free(s->sw);
    free(s->work);
    free(s->scale);
    if (s->ypsave) N_VDestroy(s->ypsave);
    if (s->ysave) N_VDestroy(s->ysave);
    if (s->atolv) N_VDestroy(s->atolv);
    if (s->id) N_VDestroy(s->id);
    if (s->yp) N_VDestroy(s->yp);
    if (s->yy) N_VDestroy(s->yy);
    if (s->ctx) SUNContext_Free(&s->ctx);
    free(s);
}

int bc_dfn_pack_new(const bc_dfn_params *p, int nn, int ns, int np, int nr_n, int nr_p, int ncell, double rtol,
                    double atol, bc_dfn_pack **out, bc_err *err)
{
    int flag;
    *out = NULL;
    if (!(rtol > 0.0) || !(atol > 0.0)) return bc_fail(err, BC_EVALUE, "rtol and atol must be positive");
    if (ncell < 1 || ncell > 64) return bc_fail(err, BC_EVALUE, "ncell must be 1 to 64, got %d", ncell);
    bc_dfn_pack *s = (bc_dfn_pack *)calloc(1, sizeof *s);
    if (s == NULL) return bc_fail(err, BC_ENOMEM, "cannot allocate the DFN pack");
    bc_err_clear(&s->sink);
    if (bc_dfn_model_init(&s->m, p, nn, ns, np, nr_n, nr_p, err) != BC_OK) goto fail;
    s->ncell = ncell;
    s->nc = s->m.n;
    s->ntot = (int64_t)ncell * s->nc + 1;
    s->rtol = rtol;
    for (int k = 0; k < BC_PACK_NLIM; ++k) s->limits[k] = NAN;
    const sunindextype n = (sunindextype)s->ntot;
    if (bc_sun_context_create(&s->ctx) != 0) {
        bc_fail(err, BC_ENOMEM, "SUNContext_Create failed");
        goto fail;
    }
    s->yy = N_VNew_Serial(n, s->ctx);
    s->yp = N_VNew_Serial(n, s->ctx);
    s->id = N_VNew_Serial(n, s->ctx);
    s->atolv = N_VNew_Serial(n, s->ctx);
    s->ysave = N_VNew_Serial(n, s->ctx);
    s->ypsave = N_VNew_Serial(n, s->ctx);
    s->sw = (int *)calloc((size_t)ncell, sizeof *s->sw);
    s->scale = (double *)malloc((size_t)s->nc * sizeof(double));
    if (!s->yy || !s->yp || !s->id || !s->atolv || !s->ysave || !s->ypsave || !s->sw || !s->scale) {
        bc_fail(err, BC_ENOMEM, "cannot allocate the pack vectors");
        goto fail;
    }
    double *id = N_VGetArrayPointer(s->id), *av = N_VGetArrayPointer(s->atolv);
    for (int j = 0; j < ncell; ++j) {
        bc_dfn_diff_id(&s->m, id + j * s->nc);
        bc_dfn_scales(&s->m, av + j * s->nc);
    }
    id[s->ntot - 1] = 0.0;
    av[s->ntot - 1] = 1.0;  /* V is weighed in volts */
    N_VScale(atol, s->atolv, s->atolv);
    bc_dfn_fd_scales(&s->m, s->scale);
    for (int j = 0; j < ncell; ++j) s->sw[j] = 1;
    s->any_closed = 1;
    double *soc = (double *)malloc((size_t)ncell * sizeof(double));
    if (soc == NULL) {
        bc_fail(err, BC_ENOMEM, "cannot allocate the pack");
        goto fail;
    }
    for (int j = 0; j < ncell; ++j) soc[j] = 0.5;
    bc_dfn_pack_rest(s, 0.0, soc, NULL);
    free(soc);

    s->mem = IDACreate(s->ctx);
    if (s->mem == NULL) {
        bc_fail(err, BC_ENOMEM, "IDACreate failed");
        goto fail;
    }
    if (bc_sun_capture_errors(s->ctx, s->mem, &s->sink) != 0) {
        bc_fail(err, BC_EINTERNAL, "cannot install the SUNDIALS error handler");
        goto fail;
    }
    if ((flag = IDAInit(s->mem, pack_res, 0.0, s->yy, s->yp)) != IDA_SUCCESS ||
        (flag = IDASVtolerances(s->mem, rtol, s->atolv)) != IDA_SUCCESS ||
        (flag = IDASetUserData(s->mem, s)) != IDA_SUCCESS || (flag = IDASetId(s->mem, s->id)) != IDA_SUCCESS ||
        (flag = IDASetMaxNumSteps(s->mem, 50000)) != IDA_SUCCESS ||
        (flag = IDARootInit(s->mem, BC_PACK_NLIM, pack_root)) != IDA_SUCCESS) {
        bc_ida_fail(err, BC_EVALUE, "IDA set-up", flag, &s->sink);
        goto fail;
    }
    int dirs[BC_PACK_NLIM] = { -1, -1 };
    if ((flag = IDASetRootDirection(s->mem, dirs)) != IDA_SUCCESS) {
        bc_ida_fail(err, BC_EINTERNAL, "IDASetRootDirection", flag, &s->sink);
        goto fail;
    }
    IDASetNoInactiveRootWarn(s->mem);
#ifdef BC_HAVE_KLU
    if (bc_dfn_csc_build(&s->m, &s->csc, err) != BC_OK) goto fail;
    if (build_pattern(s, err) != BC_OK) goto fail;
    s->work = (double *)malloc((size_t)(4 * s->nc + s->csc.nnz) * sizeof(double));
    if (s->work == NULL) {
        bc_fail(err, BC_ENOMEM, "cannot allocate the pack Jacobian work");
        goto fail;
    }
    s->sparse = 1;
    s->A = SUNSparseMatrix(n, n, (sunindextype)s->nnz, CSC_MAT, s->ctx);
    s->LS = s->A ? SUNLinSol_KLU(s->yy, s->A, s->ctx) : NULL;
#else
    s->A = SUNDenseMatrix(n, n, s->ctx);
    s->LS = s->A ? SUNLinSol_Dense(s->yy, s->A, s->ctx) : NULL;
#endif
    if (s->A == NULL || s->LS == NULL) {
        bc_fail(err, BC_ENOMEM, "cannot allocate the linear solver");
        goto fail;
    }
    if ((flag = IDASetLinearSolver(s->mem, s->LS, s->A)) != IDA_SUCCESS) {
        bc_ida_fail(err, BC_EINTERNAL, "IDASetLinearSolver", flag, &s->sink);
        goto fail;
    }
#ifdef BC_HAVE_KLU
    if ((flag = IDASetJacFn(s->mem, pack_jac)) != IDA_SUCCESS) {
        bc_ida_fail(err, BC_EINTERNAL, "IDASetJacFn", flag, &s->sink);
        goto fail;
    }
#endif
    *out = s;
    return BC_OK;
fail:
    bc_dfn_pack_free(s);
    return err->status;
}

int bc_dfn_pack_ncell(const bc_dfn_pack *s) { return s->ncell; }
int64_t bc_dfn_pack_size(const bc_dfn_pack *s) { return s->ntot; }
const bc_dfn_model *bc_dfn_pack_model(const bc_dfn_pack *s) { return &s->m; }
double bc_dfn_pack_time(const bc_dfn_pack *s) { return s->t; }

void bc_dfn_pack_get_state(const bc_dfn_pack *s, double *y)
{
    memcpy(y, N_VGetArrayPointer(s->yy), (size_t)s->ntot * sizeof(double));
}

void bc_dfn_pack_set_state(bc_dfn_pack *s, double t, const double *y)
{
    memcpy(N_VGetArrayPointer(s->yy), y, (size_t)s->ntot * sizeof(double));
    N_VConst(0.0, s->yp);
    s->t = t;
    s->need_ic = 1;
}

void bc_dfn_pack_rest(bc_dfn_pack *s, double t, const double *soc, const double *delta)
{
    double *y = N_VGetArrayPointer(s->yy), *yp = N_VGetArrayPointer(s->yp);
    double vsum = 0.0;
    for (int j = 0; j < s->ncell; ++j) {
        bc_dfn_rest_state(&s->m, soc[j], delta ? delta + (int64_t)j * s->m.nn : NULL, cell_ptr(s, y, j),
                          cell_ptr(s, yp, j));
        vsum += bc_dfn_voltage(&s->m, cell_ptr(s, y, j));
    }
    y[pack_i_V(s)] = vsum / s->ncell;
    yp[pack_i_V(s)] = 0.0;
    s->t = t;
    s->need_ic = 1;
}

static void ida_counters(const bc_dfn_pack *s, long *c)
{
    long v;
    for (int k = 0; k < BC_PACK_NSTAT; ++k) c[k] = 0;
    if (IDAGetNumSteps(s->mem, &v) == IDA_SUCCESS) c[0] += v;
    if (IDAGetNumResEvals(s->mem, &v) == IDA_SUCCESS) c[1] += v;
    if (IDAGetNumLinResEvals(s->mem, &v) == IDA_SUCCESS) c[1] += v;
    if (IDAGetNumJacEvals(s->mem, &v) == IDA_SUCCESS) {
        c[2] += v;
        if (s->sparse) c[1] += v * s->csc.ncolor;  /* one coloured sweep covers every cell */
    }
    if (IDAGetNumNonlinSolvIters(s->mem, &v) == IDA_SUCCESS) c[3] += v;
    if (IDAGetNumErrTestFails(s->mem, &v) == IDA_SUCCESS) c[4] += v;
}

void bc_dfn_pack_stats(const bc_dfn_pack *s, long *stats)
{
    long c[BC_PACK_NSTAT];
    ida_counters(s, c);
    for (int k = 0; k < BC_PACK_NSTAT; ++k) stats[k] = s->stats[k] + (k == 5 ? 0 : c[k]);
}

static void take_stats(bc_dfn_pack *s)
{
    long c[BC_PACK_NSTAT];
    ida_counters(s, c);
    for (int k = 0; k < BC_PACK_NSTAT - 1; ++k) s->stats[k] += c[k];
}

static void write_row(const bc_dfn_pack *s, double t, double *out, int64_t row)
{
    const int nout = bc_pack_nout(s->ncell);
    double *y = N_VGetArrayPointer(s->yy);
    double *o = out + row * nout;
    const int64_t iI = bc_dfn_i_I(&s->m);
    double sum = 0.0;
    o[BC_PACK_OUT_T] = t;
    o[BC_PACK_OUT_V] = y[pack_i_V(s)];
    for (int j = 0; j < s->ncell; ++j) {
        const double *yj = cell_ptr(s, y, j);
        double *oc = o + BC_PACK_OUT_CELLS;
        oc[j] = yj[iI];
        oc[s->ncell + j] = bc_dfn_soc(&s->m, yj);
        oc[2 * s->ncell + j] = bc_dfn_mean_delta(&s->m, yj);
        oc[3 * s->ncell + j] = bc_dfn_voltage(&s->m, yj);
        sum += yj[iI];
    }
    o[BC_PACK_OUT_I] = sum;
}

/* IDAReInit + IDACalcIC at s->t under the present input; restores yy/yp when CalcIC fails (1). */
static int calc_ic(bc_dfn_pack *s, double tnext, int *flag)
{
    take_stats(s);
    N_VScale(1.0, s->yy, s->ysave);
    N_VScale(1.0, s->yp, s->ypsave);
    if ((*flag = IDAReInit(s->mem, s->t, s->yy, s->yp)) != IDA_SUCCESS) return -1;
    double span = tnext - s->t;
    if (span > 0.0) {
        double h0 = fmax(1e-3 * span, fmin(0.1, 0.1 * span));
        if ((*flag = IDASetInitStep(s->mem, h0)) != IDA_SUCCESS) return -1;
    }
    if ((*flag = IDACalcIC(s->mem, IDA_YA_YDP_INIT, tnext)) != IDA_SUCCESS) {
        N_VScale(1.0, s->ysave, s->yy);
        N_VScale(1.0, s->ypsave, s->yp);
        return 1;
    }
    if ((*flag = IDAGetConsistentIC(s->mem, s->yy, s->yp)) != IDA_SUCCESS) return -1;
    return 0;
}

/*
 * Restart under the new pack current and switches.  When IDACalcIC's Newton iteration cannot
 * reach the new split from the old state, the pack current is moved there by continuation from
 * the current the pack carried (8, then 64 equal sub-steps, each a consistent state).
 */
static int restart(bc_dfn_pack *s, double tnext, double from, bc_err *err)
{
    int flag = 0, st;
    s->stats[5] += 1;
    bc_err_clear(&s->sink);
    double target = s->i0;
    st = calc_ic(s, tnext, &flag);
    for (int nsub = 8; st == 1 && nsub <= 64 && s->any_closed; nsub *= 8) {
        st = 0;
        for (int k = 0; k <= nsub && st == 0; ++k) {
            s->i0 = from + (target - from) * (double)k / nsub;
            st = calc_ic(s, tnext, &flag);
        }
        s->i0 = target;
    }
    if (st < 0) {
        bc_ida_fail(err, BC_EINTERNAL, "IDAReInit/IDAGetConsistentIC", flag, &s->sink);
        return err->status;
    }
    if (st > 0) {
        bc_ida_fail(err, BC_ESOLVER, "IDACalcIC (consistent pack split)", flag, &s->sink);
        err->t_reached = s->t;
        return err->status;
    }
    const double *y = N_VGetArrayPointer(s->yy);
    for (int64_t k = 0; k < s->ntot; ++k)
        if (!isfinite(y[k])) {
            bc_fail(err, BC_ESOLVER, "IDACalcIC returned a non-finite pack state (current not reachable?)");
            err->t_reached = s->t;
            return err->status;
        }
    s->need_ic = 0;
    return BC_OK;
}

struct row_ctx {
    bc_dfn_pack *s;
    double *out;
    int64_t *row;
};

static void row_cb(void *ctx, double t)
{
    struct row_ctx *c = (struct row_ctx *)ctx;
    write_row(c->s, t, c->out, (*c->row)++);
}

int bc_dfn_pack_run(bc_dfn_pack *s, int64_t nseg, const double *seg_t, const double *seg_I, const int *seg_sw,
                    int64_t nout, const double *t_out, const double *limits, double *out, int64_t *nrow, int *term,
                    bc_err *err)
{
    int64_t row = 0, k_out = 0;
    const int N = s->ncell, nq = bc_pack_nout(N);
    *nrow = 0;
    *term = 0;
    for (int q = 0; q < BC_PACK_NLIM; ++q) s->limits[q] = limits[q];
    s->t = seg_t[0];
    for (int64_t k = 0; k < nseg; ++k) {
        double tend = seg_t[k + 1];
        const int *sw = seg_sw + k * N;
        int changed = s->need_ic || seg_I[k] != s->i0, any = 0;
        for (int j = 0; j < N; ++j) {
            int c = sw[j] != 0;
            changed |= c != s->sw[j];
            any |= c;
        }
        if (!any && seg_I[k] != 0.0) {
            bc_fail(err, BC_EVALUE, "segment %lld: every switch is open but the pack current is %g A (not 0)",
                    (long long)k, seg_I[k]);
            goto done;
        }
        if (changed) {
            const double *y = N_VGetArrayPointer(s->yy);
            double from = 0.0;
            for (int j = 0; j < N; ++j) from += y[j * s->nc + bc_dfn_i_I(&s->m)];
            if (!any) s->v_hold = y[pack_i_V(s)];
            for (int j = 0; j < N; ++j) s->sw[j] = sw[j] != 0;
            s->any_closed = any;
            s->i0 = seg_I[k];
            if (restart(s, tend, from, err) != BC_OK) goto done;
        }
        double g[BC_PACK_NLIM];
        pack_voltage_limits(s, N_VGetArrayPointer(s->yy), g);
        for (int q = 0; q < BC_PACK_NLIM; ++q)
            if (g[q] < 0.0 && any) {
                *term = q + 1;
                goto done;
            }
        while (k_out < nout && t_out[k_out] <= s->t) write_row(s, t_out[k_out++], out, row++);
        if (tend <= s->t) continue;
        struct row_ctx rc = { s, out, &row };
        double tr = s->t;
        int q, st = bc_ida_advance(s->mem, tend, s->yy, s->yp, t_out, nout, &k_out, BC_PACK_NLIM, row_cb, &rc,
                                   "IDASolve (pack)", &s->sink, &tr, &q, err);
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
    if (row == 0 || out[(row - 1) * nq + BC_PACK_OUT_T] != s->t) write_row(s, s->t, out, row++);
    *nrow = row;
    return err->status;
}
