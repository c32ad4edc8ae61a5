/*
 * dfn/sim/ida.c -- one SUNDIALS IDA session (see ida.h).
 */
#include <math.h>
#include <string.h>

#include <sunlinsol/sunlinsol_band.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_band.h>
#include <sunmatrix/sunmatrix_dense.h>
#include <sunmatrix/sunmatrix_sparse.h>
#ifdef BC_HAVE_KLU
#include <sunlinsol/sunlinsol_klu.h>
#endif

#include "core/sundials.h"
#include "dfn/sim/ida.h"

void bc_ida_close(bc_ida *s)
{
    if (s->mem) IDAFree(&s->mem);
    if (s->LS) SUNLinSolFree(s->LS);
    if (s->A) SUNMatDestroy(s->A);
    N_Vector *v[] = { &s->yy, &s->yp, &s->id, &s->atolv, &s->ysave, &s->ypsave };
    for (size_t k = 0; k < sizeof v / sizeof v[0]; ++k)
        if (*v[k]) N_VDestroy(*v[k]);
    memset(s, 0, sizeof *s);
}

static int open_linear_solver(bc_ida *s, SUNContext ctx, const bc_ida_spec *sp, bc_err *err)
{
    const sunindextype n = (sunindextype)sp->n;
    if (sp->ls == BC_IDA_BAND) {
        s->A = SUNBandMatrix(n, (sunindextype)sp->mu, (sunindextype)sp->ml, ctx);
        s->LS = s->A ? SUNLinSol_Band(s->yy, s->A, ctx) : NULL;
    } else if (sp->ls == BC_IDA_DENSE) {
        s->A = SUNDenseMatrix(n, n, ctx);
        s->LS = s->A ? SUNLinSol_Dense(s->yy, s->A, ctx) : NULL;
    } else if (sp->ls == BC_IDA_KLU) {
#ifdef BC_HAVE_KLU
        if (sp->jac == NULL) return bc_fail(err, BC_EINTERNAL, "IDA with KLU needs a Jacobian function");
        s->A = SUNSparseMatrix(n, n, (sunindextype)sp->nnz, CSC_MAT, ctx);
        s->LS = s->A ? SUNLinSol_KLU(s->yy, s->A, ctx) : NULL;
#else
        return bc_fail(err, BC_EVALUE, "this build of battctl has no KLU solver");
#endif
    } else {
        return bc_fail(err, BC_EVALUE, "unknown IDA linear solver %d", sp->ls);
    }
    if (s->A == NULL || s->LS == NULL) return bc_fail(err, BC_ENOMEM, "cannot allocate the linear solver");
    int flag;
    if ((flag = IDASetLinearSolver(s->mem, s->LS, s->A)) != IDA_SUCCESS)
        return bc_ida_fail(err, BC_EINTERNAL, "IDASetLinearSolver", flag, &s->sink);
    if (sp->ls == BC_IDA_KLU && (flag = IDASetJacFn(s->mem, sp->jac)) != IDA_SUCCESS)
        return bc_ida_fail(err, BC_EINTERNAL, "IDASetJacFn", flag, &s->sink);
    return BC_OK;
}

int bc_ida_open(bc_ida *s, SUNContext ctx, const bc_ida_spec *sp, double *y, double *yp, bc_err *err)
{
    memset(s, 0, sizeof *s);
    bc_err_clear(&s->sink);
    s->dq_per_jac = sp->dq_per_jac;
    s->rtol = sp->rtol;
    if (sp->nroot < 0 || sp->nroot > 16) return bc_fail(err, BC_EINTERNAL, "IDA session: at most 16 limits");
    const sunindextype n = (sunindextype)sp->n;
    s->yy = N_VMake_Serial(n, y, ctx);
    s->yp = N_VMake_Serial(n, yp, ctx);
    s->id = N_VNew_Serial(n, ctx);
    s->atolv = N_VNew_Serial(n, ctx);
    s->ysave = N_VNew_Serial(n, ctx);
    s->ypsave = N_VNew_Serial(n, ctx);
    if (!s->yy || !s->yp || !s->id || !s->atolv || !s->ysave || !s->ypsave)
        return bc_fail(err, BC_ENOMEM, "cannot allocate IDA vectors");
    memcpy(N_VGetArrayPointer(s->id), sp->id, (size_t)n * sizeof(double));
    memcpy(N_VGetArrayPointer(s->atolv), sp->atol, (size_t)n * sizeof(double));
    s->mem = IDACreate(ctx);
    if (s->mem == NULL) return bc_fail(err, BC_ENOMEM, "IDACreate failed");
    if (bc_sun_capture_errors(ctx, s->mem, &s->sink) != 0)
        return bc_fail(err, BC_EINTERNAL, "cannot install the SUNDIALS error handler");
    int flag;
    if ((flag = IDAInit(s->mem, sp->res, 0.0, s->yy, s->yp)) != IDA_SUCCESS ||
        (flag = IDASVtolerances(s->mem, sp->rtol, s->atolv)) != IDA_SUCCESS ||
        (flag = IDASetUserData(s->mem, sp->user)) != IDA_SUCCESS ||
        (flag = IDASetId(s->mem, s->id)) != IDA_SUCCESS ||
        (flag = IDASetMaxNumSteps(s->mem, sp->max_steps)) != IDA_SUCCESS)
        return bc_ida_fail(err, BC_EVALUE, "IDA set-up", flag, &s->sink);
    if (sp->nroot > 0) {
        int dirs[16];
        for (int k = 0; k < sp->nroot; ++k) dirs[k] = -1;
        if ((flag = IDARootInit(s->mem, sp->nroot, sp->root)) != IDA_SUCCESS)
            return bc_ida_fail(err, BC_EVALUE, "IDARootInit", flag, &s->sink);
        if ((flag = IDASetRootDirection(s->mem, dirs)) != IDA_SUCCESS)
            return bc_ida_fail(err, BC_EINTERNAL, "IDASetRootDirection", flag, &s->sink);
        IDASetNoInactiveRootWarn(s->mem);
    }
    return open_linear_solver(s, ctx, sp, err);
}

/* IDA's counters since the last IDAReInit (which resets them). */
static void round_counters(const bc_ida *s, bc_dfn_stats *c)
{
    long v;
    memset(c, 0, sizeof *c);
    if (s->mem == NULL) return;
    if (IDAGetNumSteps(s->mem, &v) == IDA_SUCCESS) c->steps += v;
    if (IDAGetNumResEvals(s->mem, &v) == IDA_SUCCESS) c->residual_evals += v;
    if (IDAGetNumLinResEvals(s->mem, &v) == IDA_SUCCESS) c->residual_evals += v;
    if (IDAGetNumJacEvals(s->mem, &v) == IDA_SUCCESS) {
        c->jacobian_evals += v;
        c->residual_evals += v * s->dq_per_jac;
    }
    if (IDAGetNumNonlinSolvIters(s->mem, &v) == IDA_SUCCESS) c->newton_iters += v;
    if (IDAGetNumErrTestFails(s->mem, &v) == IDA_SUCCESS) c->error_test_failures += v;
    if (IDAGetNumNonlinSolvConvFails(s->mem, &v) == IDA_SUCCESS) c->newton_failures += v;
}

void bc_ida_add_stats(const bc_ida *s, bc_dfn_stats *acc)
{
    bc_dfn_stats c;
    round_counters(s, &c);
    bc_dfn_stats_add(acc, &s->acc);
    bc_dfn_stats_add(acc, &c);
}

/* One IDAReInit + IDACalcIC at t; keeps yy/yp on a CalcIC failure (1); -1 other IDA error. */
static int calc_ic(bc_ida *s, double t, double tnext, int *flag)
{
    bc_dfn_stats c;
    round_counters(s, &c);
    bc_dfn_stats_add(&s->acc, &c);
    N_VScale(1.0, s->yy, s->ysave);
    N_VScale(1.0, s->yp, s->ypsave);
    if ((*flag = IDAReInit(s->mem, t, s->yy, s->yp)) != IDA_SUCCESS) return -1;
    /* first step after an input change: IDA's default, 1e-3 of the span, makes short (1-s) segments
     * ramp up from 1 ms; 10 % of it, at most 0.1 s (IDA shrinks it if the error test fails), times
     * sqrt(rtol / 1e-6) below rtol 1e-6: the first order-1 step's error grows like h^2, and from 0.1 s
     * IDA's ten error-test retries (x 0.25 each) did not get there at rtol <= 1e-9 */
    double span = tnext - t;
    if (span > 0.0) {
        double h0 = fmax(1e-3 * span, fmin(0.1, 0.1 * span)) * fmin(1.0, sqrt(s->rtol / 1e-6));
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

int bc_ida_restart(bc_ida *s, double t, double tnext, double *input, bc_ida_input_fn now, void *user,
                   const char *what, bc_err *err)
{
    int flag = 0, st;
    s->acc.restarts += 1;
    bc_err_clear(&s->sink);
    st = calc_ic(s, t, tnext, &flag);
    if (input != NULL) {
        const double target = *input;
        for (int nsub = 8; st == 1 && nsub <= 64; nsub *= 8) {
            const double from = now(user);
            st = 0;
            for (int k = 1; k <= nsub && st == 0; ++k) {
                *input = from + (target - from) * (double)k / nsub;
                st = calc_ic(s, t, tnext, &flag);
            }
            *input = target;
        }
    }
    if (st < 0) return bc_ida_fail(err, BC_EINTERNAL, "IDAReInit/IDAGetConsistentIC", flag, &s->sink);
    if (st > 0) {
        bc_ida_fail(err, BC_ESOLVER, what, flag, &s->sink);
        err->t_reached = t;
        return err->status;
    }
    const double *y = N_VGetArrayPointer(s->yy);
    const int64_t n = (int64_t)N_VGetLength_Serial(s->yy);
    for (int64_t k = 0; k < n; ++k)
        if (!isfinite(y[k])) {
            bc_fail(err, BC_ESOLVER, "%s: IDACalcIC returned a non-finite state (input not reachable?)", what);
            err->t_reached = t;
            return err->status;
        }
    return BC_OK;
}

int bc_ida_advance(bc_ida *s, double tend, const double *t_out, int64_t nout, int64_t *k_out, int nroot,
                   bc_ida_row_fn row, void *ctx, const char *what, double *t, int *root, bc_err *err)
{
    int flag;
    if ((flag = IDASetStopTime(s->mem, tend)) != IDA_SUCCESS)
        return bc_ida_fail(err, BC_EINTERNAL, "IDASetStopTime", flag, &s->sink);
    for (;;) {
        double target = (*k_out < nout && t_out[*k_out] < tend) ? t_out[*k_out] : tend;
        double tret = *t;
        flag = IDASolve(s->mem, target, &tret, s->yy, s->yp, IDA_NORMAL);
        if (flag < 0) {
            /* IDA returns the solution of its last successful step, at tret */
            if (tret > *t) *t = tret;
            return bc_ida_fail(err, BC_ESOLVER, what, flag, &s->sink);
        }
        *t = tret;
        if (flag == IDA_ROOT_RETURN) {
            int info[16];
            IDAGetRootInfo(s->mem, info);
            *root = -1;
            for (int q = 0; q < nroot && q < 16; ++q)
                if (info[q] != 0) {
                    *root = q;
                    break;
                }
            return BC_IDA_ROOT;
        }
        while (*k_out < nout && t_out[*k_out] <= tret * (1 + 1e-15)) row(ctx, t_out[(*k_out)++]);
        if (tret >= tend) return BC_IDA_END;
    }
}
