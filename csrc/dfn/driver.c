/*
 * driver.c -- the DFN simulator (see dfn_sim.h for the contract) and its SUNDIALS IDA driver.
 * A simulator created with BC_DFN_INT_BDF hands its runs to bdf.c; a run the BDF fails is repeated
 * by IDA, created then (ida_fallback).
 *
 * Linear solver: SUNDIALS band LU with IDA's difference-quotient Jacobian; the half-bandwidths
 * come from the dependency pattern of residual.c (bc_dfn_bandwidths), computed at set-up.
 * Absolute tolerances are atol times a typical magnitude per component (bc_dfn_scales), so that
 * concentrations (~1e4 mol/m^3), potentials (~1 V) and film thickness (~1e-9 m) are all weighed.
 * Limits are IDA root functions crossing zero downwards.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <nvector/nvector_serial.h>
#include <sunlinsol/sunlinsol_band.h>
#include <sunmatrix/sunmatrix_band.h>
#include <sunmatrix/sunmatrix_sparse.h>
#ifdef BC_HAVE_KLU
#include <sunlinsol/sunlinsol_klu.h>
#endif

#include "dfn_sim_impl.h"
#include "ida_advance.h"



static int dfn_res(double t, N_Vector yy, N_Vector yp, N_Vector rr, void *user)
{
    (void)t;
    bc_dfn_sim *s = (bc_dfn_sim *)user;
    return bc_dfn_residual(&s->m, N_VGetArrayPointer(yy), N_VGetArrayPointer(yp), s->mode, s->value,
                           N_VGetArrayPointer(rr));
}

#ifdef BC_HAVE_KLU
/* Coloured difference-quotient (or analytic) Jacobian into the fixed CSC pattern (KLU path). */
static int dfn_jac(double t, double cj, N_Vector yy, N_Vector yp, N_Vector rr, SUNMatrix J, void *user,
                   N_Vector t1, N_Vector t2, N_Vector t3)
{
    (void)t;
    bc_dfn_sim *s = (bc_dfn_sim *)user;
    sunindextype *colptr = SUNSparseMatrix_IndexPointers(J), *rowval = SUNSparseMatrix_IndexValues(J);
    memcpy(colptr, s->csc.colptr, ((size_t)s->csc.n + 1) * sizeof *colptr);
    memcpy(rowval, s->csc.rowval, (size_t)s->csc.nnz * sizeof *rowval);
    const double *y = N_VGetArrayPointer(yy), *av = N_VGetArrayPointer(s->atolv);
    if (s->ida_analytic) {
        (void)yp; (void)rr; (void)t1; (void)t2; (void)t3;
        int rc = bc_dfn_jac_analytic(&s->m, &s->csc, s->mode, s->value, cj, y, SUNSparseMatrix_Data(J));
        return rc == 0 ? 0 : (rc == 1 ? 1 : -1);  /* IDA: > 0 recoverable (not finite), < 0 fatal */
    }
    const double sq = 1.4901161193847656e-08;
    for (int64_t k = 0; k < s->m.n; ++k) s->incfloor[k] = fmax(s->rtol * fabs(y[k]) + av[k], sq * s->scale[k]);
    return bc_dfn_jac_fd(&s->m, &s->csc, s->mode, s->value, cj, y, N_VGetArrayPointer(yp), N_VGetArrayPointer(rr),
                         s->incfloor, N_VGetArrayPointer(t1), N_VGetArrayPointer(t2), N_VGetArrayPointer(t3),
                         SUNSparseMatrix_Data(J));
}
#endif

void bc_dfn_limit_values(const bc_dfn_sim *s, const double *y, double *g)
{
    bc_dfn_limits_of(s, bc_dfn_voltage(&s->m, y), bc_dfn_soc(&s->m, y), y[bc_dfn_i_I(&s->m)], g);
}

void bc_dfn_limits_of(const bc_dfn_sim *s, double V, double soc, double I, double *g)
{
    const double *L = s->limits;
    g[0] = isnan(L[0]) ? 1.0 : V - L[0];
    g[1] = isnan(L[1]) ? 1.0 : L[1] - V;
    g[2] = isnan(L[2]) ? 1.0 : soc - L[2];
    g[3] = isnan(L[3]) ? 1.0 : L[3] - soc;
    g[4] = isnan(L[4]) ? 1.0 : fabs(I) - L[4];
}

static int dfn_root(double t, N_Vector yy, N_Vector yp, double *g, void *user)
{
    (void)t; (void)yp;
    bc_dfn_limit_values((const bc_dfn_sim *)user, N_VGetArrayPointer(yy), g);
    return 0;
}

static int ida_create(bc_dfn_sim *s, bc_err *err);

/* Frees IDA's memory and linear solver (a simulator may have none: the BDF path until a fallback). */
static void ida_destroy(bc_dfn_sim *s)
{
    if (s->mem) IDAFree(&s->mem);
    if (s->LS) SUNLinSolFree(s->LS);
    if (s->A) SUNMatDestroy(s->A);
    s->mem = NULL;
    s->LS = NULL;
    s->A = NULL;
}

void bc_dfn_sim_free(bc_dfn_sim *s)
{
    if (s == NULL) return;
    bc_dfn_bdf_free(s->bdf);
    ida_destroy(s);
    bc_dfn_csc_free(&s->csc);
    free(s->incfloor);
    free(s->yrun);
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

int bc_dfn_sim_new(const bc_dfn_params *p, int nn, int ns, int np, int nr_n, int nr_p, double rtol, double atol,
                   int linsol, int integrator, bc_dfn_sim **out, bc_err *err)
{
    int analytic = linsol == BC_DFN_LS_KLU_ANALYTIC;
    if (analytic) linsol = BC_DFN_LS_KLU;
    *out = NULL;
    if (!(rtol > 0.0) || !(atol > 0.0)) return bc_fail(err, BC_EVALUE, "rtol and atol must be positive");
    if (integrator != BC_DFN_INT_IDA && integrator != BC_DFN_INT_BDF)
        return bc_fail(err, BC_EVALUE, "unknown integrator %d", integrator);
    bc_dfn_sim *s = (bc_dfn_sim *)calloc(1, sizeof *s);
    if (s == NULL) return bc_fail(err, BC_ENOMEM, "cannot allocate the DFN simulator");
    bc_err_clear(&s->sink);
    if (bc_dfn_model_init(&s->m, p, nn, ns, np, nr_n, nr_p, err) != BC_OK) goto fail;
    for (int k = 0; k < BC_DFN_NLIM; ++k) s->limits[k] = NAN;
    const sunindextype n = (sunindextype)s->m.n;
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
    if (!s->yy || !s->yp || !s->id || !s->atolv || !s->ysave || !s->ypsave) {
        bc_fail(err, BC_ENOMEM, "cannot allocate IDA vectors");
        goto fail;
    }
    bc_dfn_diff_id(&s->m, N_VGetArrayPointer(s->id));
    s->scale = (double *)malloc((size_t)n * sizeof(double));
    s->incfloor = (double *)malloc((size_t)n * sizeof(double));
    s->yrun = (double *)malloc((size_t)n * sizeof(double));
    if (s->scale == NULL || s->incfloor == NULL || s->yrun == NULL) {
        bc_fail(err, BC_ENOMEM, "cannot allocate the DFN simulator");
        goto fail;
    }
    bc_dfn_scales(&s->m, N_VGetArrayPointer(s->atolv));
    N_VScale(atol, s->atolv, s->atolv);
    bc_dfn_fd_scales(&s->m, s->scale);
    s->rtol = rtol;
    bc_dfn_rest_state(&s->m, 0.5, NULL, N_VGetArrayPointer(s->yy), N_VGetArrayPointer(s->yp));
    s->need_ic = 1;

    s->integrator = integrator;
    s->linsol = linsol;
    s->analytic = analytic;
    if (integrator == BC_DFN_INT_BDF) {  /* bdf.c owns its matrices and solvers */
        if (bc_dfn_csc_build(&s->m, &s->csc, err) != BC_OK) goto fail;
        if (bc_dfn_bdf_new(s, &s->bdf, err) != BC_OK) goto fail;
    } else {
        s->ida_analytic = analytic;
        if (ida_create(s, err) != BC_OK) goto fail;
    }
    *out = s;
    return BC_OK;
fail:
    bc_dfn_sim_free(s);
    return err->status;
}

/* IDA's memory, tolerances, roots and linear solver for s (its state in s->yy, s->yp). */
static int ida_create(bc_dfn_sim *s, bc_err *err)
{
    int flag;
    const int linsol = s->linsol;
    const sunindextype n = (sunindextype)s->m.n;
    s->mem = IDACreate(s->ctx);
    if (s->mem == NULL) return bc_fail(err, BC_ENOMEM, "IDACreate failed");
    if (bc_sun_capture_errors(s->ctx, s->mem, &s->sink) != 0)
        return bc_fail(err, BC_EINTERNAL, "cannot install the SUNDIALS error handler");
    int64_t mu, ml;
    bc_dfn_bandwidths(&s->m, &mu, &ml);
    if ((flag = IDAInit(s->mem, dfn_res, 0.0, s->yy, s->yp)) != IDA_SUCCESS ||
        (flag = IDASVtolerances(s->mem, s->rtol, s->atolv)) != IDA_SUCCESS ||
        (flag = IDASetUserData(s->mem, s)) != IDA_SUCCESS ||
        (flag = IDASetId(s->mem, s->id)) != IDA_SUCCESS ||
        (flag = IDASetMaxNumSteps(s->mem, 200000)) != IDA_SUCCESS ||
        (flag = IDARootInit(s->mem, BC_DFN_NLIM, dfn_root)) != IDA_SUCCESS)
        return bc_ida_fail(err, BC_EVALUE, "IDA set-up", flag, &s->sink);
    int dirs[BC_DFN_NLIM];
    for (int k = 0; k < BC_DFN_NLIM; ++k) dirs[k] = -1;
    if ((flag = IDASetRootDirection(s->mem, dirs)) != IDA_SUCCESS)
        return bc_ida_fail(err, BC_EINTERNAL, "IDASetRootDirection", flag, &s->sink);
    IDASetNoInactiveRootWarn(s->mem);
    if (linsol == BC_DFN_LS_BAND) {
        s->A = SUNBandMatrix(n, (sunindextype)mu, (sunindextype)ml, s->ctx);
        s->LS = s->A ? SUNLinSol_Band(s->yy, s->A, s->ctx) : NULL;
    } else if (linsol == BC_DFN_LS_KLU) {
#ifdef BC_HAVE_KLU
        if (s->csc.colptr == NULL && bc_dfn_csc_build(&s->m, &s->csc, err) != BC_OK) return err->status;
        s->A = SUNSparseMatrix(n, n, (sunindextype)s->csc.nnz, CSC_MAT, s->ctx);
        s->LS = s->A ? SUNLinSol_KLU(s->yy, s->A, s->ctx) : NULL;
#else
        return bc_fail(err, BC_EVALUE, "this build of battctl has no KLU solver");
#endif
    } else {
        return bc_fail(err, BC_EVALUE, "unknown linear solver %d", linsol);
    }
    if (s->A == NULL || s->LS == NULL)
        return bc_fail(err, BC_ENOMEM, "cannot allocate the linear solver");
    if ((flag = IDASetLinearSolver(s->mem, s->LS, s->A)) != IDA_SUCCESS)
        return bc_ida_fail(err, BC_EINTERNAL, "IDASetLinearSolver", flag, &s->sink);
#ifdef BC_HAVE_KLU
    if (linsol == BC_DFN_LS_KLU && (flag = IDASetJacFn(s->mem, dfn_jac)) != IDA_SUCCESS)
        return bc_ida_fail(err, BC_EINTERNAL, "IDASetJacFn", flag, &s->sink);
#endif
    return BC_OK;
}

const bc_dfn_model *bc_dfn_sim_model(const bc_dfn_sim *s) { return &s->m; }
double bc_dfn_sim_time(const bc_dfn_sim *s) { return s->t; }
double bc_dfn_sim_mean_delta(const bc_dfn_sim *s) { return bc_dfn_mean_delta(&s->m, N_VGetArrayPointer(s->yy)); }

void bc_dfn_sim_get_state(const bc_dfn_sim *s, double *y)
{
    memcpy(y, N_VGetArrayPointer(s->yy), (size_t)s->m.n * sizeof(double));
}

void bc_dfn_sim_set_state(bc_dfn_sim *s, double t, const double *y)
{
    memcpy(N_VGetArrayPointer(s->yy), y, (size_t)s->m.n * sizeof(double));
    N_VConst(0.0, s->yp);
    s->t = t;
    s->need_ic = 1;
}

void bc_dfn_sim_rest(bc_dfn_sim *s, double t, double soc, const double *delta)
{
    bc_dfn_rest_state(&s->m, soc, delta, N_VGetArrayPointer(s->yy), N_VGetArrayPointer(s->yp));
    s->t = t;
    s->need_ic = 1;
}

/* IDA's counters since the last IDAReInit (which resets them). */
static void ida_counters(const bc_dfn_sim *s, long *c)
{
    long v;
    for (int k = 0; k < BC_DFN_NSTAT; ++k) c[k] = 0;
    if (s->mem == NULL) return;  /* BDF path: bdf.c counts into s->stats directly */
    if (IDAGetNumSteps(s->mem, &v) == IDA_SUCCESS) c[0] += v;
    if (IDAGetNumResEvals(s->mem, &v) == IDA_SUCCESS) c[1] += v;
    if (IDAGetNumLinResEvals(s->mem, &v) == IDA_SUCCESS) c[1] += v;
    if (IDAGetNumJacEvals(s->mem, &v) == IDA_SUCCESS) {
        c[2] += v;
        if (s->linsol == BC_DFN_LS_KLU && !s->ida_analytic) c[1] += v * s->csc.ncolor;  /* coloured DQ */
    }
    if (IDAGetNumNonlinSolvIters(s->mem, &v) == IDA_SUCCESS) c[3] += v;
    if (IDAGetNumErrTestFails(s->mem, &v) == IDA_SUCCESS) c[4] += v;
    if (IDAGetNumNonlinSolvConvFails(s->mem, &v) == IDA_SUCCESS) c[6] += v;
}

void bc_dfn_sim_stats(const bc_dfn_sim *s, long *stats)
{
    long c[BC_DFN_NSTAT];
    ida_counters(s, c);
    for (int k = 0; k < BC_DFN_NSTAT; ++k) stats[k] = s->stats[k] + (k == 5 ? 0 : c[k]);
}

static void take_stats(bc_dfn_sim *s)
{
    long c[BC_DFN_NSTAT];
    ida_counters(s, c);
    for (int k = 0; k < BC_DFN_NSTAT; ++k)
        if (k != 5) s->stats[k] += c[k];
}

void bc_dfn_write_row(const bc_dfn_sim *s, double t, const double *y, double *out, double *out_y, int64_t row)
{
    double *o = out + row * BC_DFN_NOUT;
    o[BC_DFN_OUT_T] = t;
    o[BC_DFN_OUT_V] = bc_dfn_voltage(&s->m, y);
    o[BC_DFN_OUT_I] = y[bc_dfn_i_I(&s->m)];
    o[BC_DFN_OUT_SOC] = bc_dfn_soc(&s->m, y);
    o[BC_DFN_OUT_DELTA] = bc_dfn_mean_delta(&s->m, y);
    o[BC_DFN_OUT_LILOST] = bc_dfn_li_lost_mol(&s->m, y);
    if (out_y) memcpy(out_y + row * s->m.n, y, (size_t)s->m.n * sizeof(double));
}

/* The value of the quantity `mode` controls, in the state y (current, voltage or power). */
static double input_value(const bc_dfn_sim *s, int mode)
{
    const double *y = N_VGetArrayPointer(s->yy);
    double I = y[bc_dfn_i_I(&s->m)], V = bc_dfn_voltage(&s->m, y);
    return mode == BC_DFN_VOLTAGE ? V : (mode == BC_DFN_POWER ? V * I : I);
}

/* One IDAReInit + IDACalcIC at s->t under (s->mode, s->value); keeps yy/yp on failure. */
static int calc_ic(bc_dfn_sim *s, double tnext, N_Vector ysave, N_Vector ypsave, int *flag)
{
    take_stats(s);
    N_VScale(1.0, s->yy, ysave);
    N_VScale(1.0, s->yp, ypsave);
    if ((*flag = IDAReInit(s->mem, s->t, s->yy, s->yp)) != IDA_SUCCESS) return -1;
    /* First step after an input change: IDA's default, 1e-3 of the segment, makes short (1-s)
     * segments ramp up from 1 ms; 10 % of the segment (at most 0.1 s, IDA shrinks it if the
     * error test fails) saves a third of the steps on a 1-Hz drive profile at rtol 1e-4. */
    double span = tnext - s->t;
    if (span > 0.0) {
        double h0 = fmax(1e-3 * span, fmin(0.1, 0.1 * span));
        if ((*flag = IDASetInitStep(s->mem, h0)) != IDA_SUCCESS) return -1;
    }
    if ((*flag = IDACalcIC(s->mem, IDA_YA_YDP_INIT, tnext)) != IDA_SUCCESS) {
        N_VScale(1.0, ysave, s->yy);
        N_VScale(1.0, ypsave, s->yp);
        return 1;
    }
    if ((*flag = IDAGetConsistentIC(s->mem, s->yy, s->yp)) != IDA_SUCCESS) return -1;
    return 0;
}

/*
 * Restart IDA at s->t under the current input: consistent algebraic variables and y'.
 * A large jump of the input can defeat IDACalcIC's Newton iteration from the old state; then
 * the input is moved there by continuation (8, then 64 equal sub-steps, each a consistent state).
 */
static int restart(bc_dfn_sim *s, double tnext, bc_err *err)
{
    int flag = 0, st;
    s->stats[5] += 1;
    bc_err_clear(&s->sink);
    N_Vector ysave = s->ysave, ypsave = s->ypsave;
    double target = s->value;
    st = calc_ic(s, tnext, ysave, ypsave, &flag);
    for (int nsub = 8; st == 1 && nsub <= 64; nsub *= 8) {
        double from = input_value(s, s->mode);
        st = 0;
        for (int k = 1; k <= nsub && st == 0; ++k) {
            s->value = from + (target - from) * (double)k / nsub;
            st = calc_ic(s, tnext, ysave, ypsave, &flag);
        }
        s->value = target;
    }
    if (st < 0) {
        bc_ida_fail(err, BC_EINTERNAL, "IDAReInit/IDAGetConsistentIC", flag, &s->sink);
        return err->status;
    }
    if (st > 0) {
        bc_ida_fail(err, BC_ESOLVER, "IDACalcIC (consistent initial conditions)", flag, &s->sink);
        err->t_reached = s->t;
        return err->status;
    }
    const double *y = N_VGetArrayPointer(s->yy);
    for (int64_t k = 0; k < s->m.n; ++k)
        if (!isfinite(y[k])) {
            bc_fail(err, BC_ESOLVER, "IDACalcIC returned a non-finite state (input not reachable?)");
            err->t_reached = s->t;
            return err->status;
        }
    s->need_ic = 0;
    return BC_OK;
}

struct row_ctx {
    const bc_dfn_sim *s;
    double *out, *out_y;
    int64_t *row;
};

static void row_cb(void *ctx, double t)
{
    struct row_ctx *c = (struct row_ctx *)ctx;
    bc_dfn_write_row(c->s, t, N_VGetArrayPointer(c->s->yy), c->out, c->out_y, (*c->row)++);
}

static int ida_run(bc_dfn_sim *s, int64_t nseg, const double *seg_t, const int *seg_mode, const double *seg_val,
                   int64_t nout, const double *t_out, const double *limits, double *out, double *out_y,
                   int64_t *nrow, int *term, bc_err *err)
{
    int64_t row = 0, k_out = 0;
    *nrow = 0;
    *term = BC_DFN_END;
    for (int q = 0; q < BC_DFN_NLIM; ++q) s->limits[q] = limits[q];
    s->t = seg_t[0];
    for (int64_t k = 0; k < nseg; ++k) {
        double tend = seg_t[k + 1];
        if (s->need_ic || seg_mode[k] != s->mode || seg_val[k] != s->value) {
            s->mode = seg_mode[k];
            s->value = seg_val[k];
            if (restart(s, tend, err) != BC_OK) goto done;
        }
        /* a limit already crossed at the segment start ends the run here */
        double g[BC_DFN_NLIM];
        bc_dfn_limit_values(s, N_VGetArrayPointer(s->yy), g);
        for (int q = 0; q < BC_DFN_NLIM; ++q)
            if (g[q] < 0.0) {
                *term = q + 1;
                goto done;
            }
        while (k_out < nout && t_out[k_out] <= s->t) bc_dfn_write_row(s, t_out[k_out++], N_VGetArrayPointer(s->yy), out, out_y, row++);
        if (tend <= s->t) continue;
        struct row_ctx rc = { s, out, out_y, &row };
        double tr = s->t;
        int q, st = bc_ida_advance(s->mem, tend, s->yy, s->yp, t_out, nout, &k_out, BC_DFN_NLIM, row_cb, &rc,
                                   "IDASolve", &s->sink, &tr, &q, err);
        if (st != BC_IDA_END) {
            /* a failure reports the time of the state IDA returns (the final row, written at done:,
             * must carry it, not the last output time) */
            s->t = tr > s->t ? tr : s->t;
            if (st == BC_IDA_ROOT) *term = q + 1;
            else err->t_reached = s->t;
            s->need_ic = 1;
            goto done;
        }
        s->t = tend;
    }
done:
    /* final row at the termination time (or the time reached) unless it is already the last row */
    if (row == 0 || out[(row - 1) * BC_DFN_NOUT + BC_DFN_OUT_T] != s->t) bc_dfn_write_row(s, s->t, N_VGetArrayPointer(s->yy), out, out_y, row++);
    *nrow = row;
    return err->status;
}

/*
 * The BDF's safety net: after a BDF failure the whole run is repeated by IDA (created on first use,
 * with difference quotients) from the state the run started from, with IDACalcIC.  Not from the
 * BDF's last good state: where the BDF fails (an anode surface emptied under a constant-voltage
 * hold at a near-empty cell) that state is already at the edge of the model and IDACalcIC fails
 * there too, while IDA from the run's start stays away from it.  The next run is the BDF's again.
 */
static int ida_fallback(bc_dfn_sim *s, int64_t nseg, const double *seg_t, const int *seg_mode, const double *seg_val,
                        int64_t nout, const double *t_out, const double *limits, double *out, double *out_y,
                        int64_t *nrow, int *term, bc_err *err)
{
    bc_err first = *err;
    bc_err_clear(err);
    int st = BC_OK;
    if (s->mem == NULL) {
        s->ida_analytic = 0;  /* difference quotients: the more robust matrix at the model's edges */
        st = ida_create(s, err);
        if (st != BC_OK) ida_destroy(s);
    }
    if (st == BC_OK) {
        s->stats[7] += 1;
        memcpy(N_VGetArrayPointer(s->yy), s->yrun, (size_t)s->m.n * sizeof(double));
        s->need_ic = 1;
        *nrow = 0;
        *term = BC_DFN_END;
        st = ida_run(s, nseg, seg_t, seg_mode, seg_val, nout, t_out, limits, out, out_y, nrow, term, err);
        s->need_ic = 1;  /* the BDF restarts from IDA's state */
    }
    if (st != BC_OK) {
        bc_err second = *err;
        bc_err_clear(err);
        bc_fail(err, st, "%.250s (IDA, after the BDF failed: %.200s)", second.msg, first.msg);
        err->t_reached = second.t_reached;
    }
    return err->status;
}

int bc_dfn_sim_run(bc_dfn_sim *s, int64_t nseg, const double *seg_t, const int *seg_mode, const double *seg_val,
                   int64_t nout, const double *t_out, const double *limits, double *out, double *out_y,
                   int64_t *nrow, int *term, bc_err *err)
{
    if (s->integrator != BC_DFN_INT_BDF)
        return ida_run(s, nseg, seg_t, seg_mode, seg_val, nout, t_out, limits, out, out_y, nrow, term, err);
    memcpy(s->yrun, N_VGetArrayPointer(s->yy), (size_t)s->m.n * sizeof(double));
    int st = bc_dfn_bdf_run(s, nseg, seg_t, seg_mode, seg_val, nout, t_out, limits, out, out_y, nrow, term, err);
    if (st != BC_ESOLVER) return st;
    return ida_fallback(s, nseg, seg_t, seg_mode, seg_val, nout, t_out, limits, out, out_y, nrow, term, err);
}
