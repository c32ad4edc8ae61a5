/*
 * bdf_linear.c -- the iteration matrices of the BDF integrator (see bdf_linear.h).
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

#include "core/compiler.h"
#include "dfn/bdf/linear.h"

void bdf_lin_free(bdf_lin *L)
{
    if (L->LS) SUNLinSolFree(L->LS);
    if (L->A) SUNMatDestroy(L->A);
    if (L->vb) N_VDestroy(L->vb);
    if (L->vx) N_VDestroy(L->vx);
    bc_dfn_cnum_free(&L->num);
    bc_klu_fast_free(&L->kf);
    free(L->rs);
    free(L->cs);
    free(L->qs);
    memset(L, 0, sizeof *L);
}

int bdf_lin_init(bdf_lin *L, const bc_dfn_problem *pb, const bc_dfn_cplan *plan, bc_err *err)
{
    memset(L, 0, sizeof *L);
    L->cond = plan != NULL && plan->npart > 0;
    const int64_t n = L->cond ? plan->nr : pb->m.n;
    const sunindextype *colptr = L->cond ? plan->colptr : pb->csc.colptr;
    const sunindextype *rowval = L->cond ? plan->rowval : pb->csc.rowval;
    const int64_t nnz = L->cond ? plan->nnz : pb->csc.nnz;
    L->vb = N_VNew_Serial((sunindextype)n, pb->ctx);
    L->vx = N_VNew_Serial((sunindextype)n, pb->ctx);
    L->rs = (double *)malloc((size_t)n * sizeof(double));
    L->cs = (double *)malloc((size_t)n * sizeof(double));
    L->qs = (double *)malloc((size_t)(nnz > 0 ? nnz : 1) * sizeof(double));
    int ok = L->vb && L->vx && L->rs && L->cs && L->qs && (!L->cond || bc_dfn_cnum_alloc(plan, &L->num) == 0);
    if (ok && pb->linsol == BC_DFN_LS_BAND) {
        int64_t mu, ml;
        bc_dfn_bandwidths(&pb->m, &mu, &ml);
        L->A = SUNBandMatrix((sunindextype)n, (sunindextype)mu, (sunindextype)ml, pb->ctx);
        L->LS = L->A ? SUNLinSol_Band(L->vb, L->A, pb->ctx) : NULL;
    } else if (ok) {
#ifdef BC_HAVE_KLU
        L->A = SUNSparseMatrix((sunindextype)n, (sunindextype)n, (sunindextype)nnz, CSC_MAT, pb->ctx);
        if (L->A) {  /* the pattern is fixed: set it once */
            memcpy(SUNSparseMatrix_IndexPointers(L->A), colptr, ((size_t)n + 1) * sizeof(sunindextype));
            memcpy(SUNSparseMatrix_IndexValues(L->A), rowval, (size_t)nnz * sizeof(sunindextype));
        }
        L->LS = L->A ? SUNLinSol_KLU(L->vb, L->A, pb->ctx) : NULL;
        if (L->LS && bc_klu_fast_alloc(&L->kf, n) != 0) ok = 0;
        /* no scaling (and no check) inside KLU: the matrix comes equilibrated (bdf_lin_factor) */
        if (L->LS) SUNLinSol_KLUGetCommon(L->LS)->scale = -1;
#else
        (void)colptr; (void)rowval; (void)nnz;
#endif
    }
    if (!ok || L->A == NULL || L->LS == NULL || SUNLinSolInitialize(L->LS) != 0) {
        bdf_lin_free(L);
        return bc_fail(err, BC_ENOMEM, "cannot allocate the BDF linear solver");
    }
    return BC_OK;
}

/* Row, then column equilibration of a CSC matrix in place (rs, cs: the factors applied; qs[q] their
 * product for entry q); with reuse, the products qs of the last call are applied instead. */
BC_HOT_CLONES
static void equilibrate(const sunindextype *colptr, const sunindextype *rowval, int64_t ncol, double *val,
                        double *rs, double *cs, double *qs, int reuse)
{
    const int64_t nnz = colptr[ncol];
    if (reuse) {
        for (int64_t q = 0; q < nnz; ++q) val[q] *= qs[q];
        return;
    }
    for (int64_t i = 0; i < ncol; ++i) rs[i] = 0.0;
    for (int64_t j = 0; j < ncol; ++j)
        for (sunindextype q = colptr[j]; q < colptr[j + 1]; ++q) {
            double a = fabs(val[q]);
            if (a > rs[rowval[q]]) rs[rowval[q]] = a;
        }
    for (int64_t i = 0; i < ncol; ++i) rs[i] = rs[i] > 0.0 ? 1.0 / rs[i] : 1.0;
    for (int64_t j = 0; j < ncol; ++j) {
        double cm = 0.0;
        for (sunindextype q = colptr[j]; q < colptr[j + 1]; ++q) {
            val[q] *= rs[rowval[q]];
            if (fabs(val[q]) > cm) cm = fabs(val[q]);
        }
        cs[j] = cm > 0.0 ? 1.0 / cm : 1.0;
        for (sunindextype q = colptr[j]; q < colptr[j + 1]; ++q) {
            val[q] *= cs[j];
            qs[q] = rs[rowval[q]] * cs[j];
        }
    }
}

/* The in-place solve against SUNDIALS' KLU solve on one right-hand side: a layout of the factors
 * other than the one klu_fast.c reads gives an O(1) difference, round-off ~1e-12. */
static void fast_check(bdf_lin *L)
{
    const int64_t m = L->kf.n;
    double *bb = N_VGetArrayPointer(L->vb), *xx = N_VGetArrayPointer(L->vx);
    double *b0 = (double *)malloc((size_t)(m > 0 ? m : 1) * sizeof(double));
    double *xf = (double *)malloc((size_t)(m > 0 ? m : 1) * sizeof(double));
    L->kf.state = -1;
    if (b0 && xf) {
        for (int64_t i = 0; i < m; ++i) b0[i] = 1.0 + 0.5 * sin(1.7 * (double)i);
        bc_klu_fast_solve(&L->kf, b0, L->rs, L->cs, xf);
        for (int64_t i = 0; i < m; ++i) bb[i] = b0[i] * L->rs[i];
        if (SUNLinSolSolve(L->LS, L->A, L->vx, L->vb, 0.0) == 0) {
            double dmax = 0.0, xmax = 0.0;
            for (int64_t i = 0; i < m; ++i) {
                double xr = xx[i] * L->cs[i];
                dmax = fmax(dmax, fabs(xf[i] - xr));
                xmax = fmax(xmax, fabs(xr));
            }
            if (dmax <= 1e-8 * xmax && xmax > 0.0) L->kf.state = 1;
        }
    }
    free(b0);
    free(xf);
}

int bdf_lin_factor(bdf_lin *L, const bc_dfn_problem *pb, const bc_dfn_cplan *plan, double *val, double c0, int reuse)
{
    reuse = reuse && L->cjJ != 0.0;  /* factors exist */
    L->cjJ = 0.0;
    L->kf.ready = 0;  /* until this factorisation succeeds and is loaded */
    if (L->cond) {
        if (bc_dfn_condense(plan, val, &L->num) != 0) return 1;
        double *rv = SUNSparseMatrix_Data(L->A);
        memcpy(rv, L->num.val, (size_t)plan->nnz * sizeof(double));
        equilibrate(plan->colptr, plan->rowval, plan->nr, rv, L->rs, L->cs, L->qs, reuse);
    } else {
        equilibrate(pb->csc.colptr, pb->csc.rowval, pb->csc.n, val, L->rs, L->cs, L->qs, reuse);
        if (pb->linsol == BC_DFN_LS_BAND) {
            SUNMatZero(L->A);
            for (int64_t j = 0; j < pb->csc.n; ++j) {
                double *col = SUNBandMatrix_Column(L->A, (sunindextype)j);
                for (sunindextype q = pb->csc.colptr[j]; q < pb->csc.colptr[j + 1]; ++q)
                    SM_COLUMN_ELEMENT_B(col, pb->csc.rowval[q], (sunindextype)j) += val[q];
            }
        } else {
            memcpy(SUNSparseMatrix_Data(L->A), val, (size_t)pb->csc.nnz * sizeof(double));
        }
    }
    if (SUNLinSolSetup(L->LS, L->A) != 0) return 1;  /* singular: the caller cuts the step */
    if (pb->linsol != BC_DFN_LS_BAND) bc_klu_fast_load(&L->kf, L->LS);
    if (L->kf.ready && L->kf.state == 0) fast_check(L);
    L->cjJ = c0;
    L->ss = 20.0;
    return 0;
}

int bdf_lin_solve(bdf_lin *L, const bc_dfn_cplan *plan, const double *res, double *del)
{
    double *bb = N_VGetArrayPointer(L->vb), *xx = N_VGetArrayPointer(L->vx);
    const int64_t m = N_VGetLength(L->vb);
    if (L->cond) bc_dfn_condense_rhs(plan, &L->num, res, bb);
    else memcpy(bb, res, (size_t)m * sizeof(double));
    if (L->kf.ready && L->kf.state == 1) {
        bc_klu_fast_solve(&L->kf, bb, L->rs, L->cs, xx);
    } else {
        for (int64_t i = 0; i < m; ++i) bb[i] *= L->rs[i];
        if (SUNLinSolSolve(L->LS, L->A, L->vx, L->vb, 0.0) != 0) return 1;
        for (int64_t i = 0; i < m; ++i) xx[i] *= L->cs[i];
    }
    if (L->cond) bc_dfn_expand(plan, &L->num, xx, del);
    else memcpy(del, xx, (size_t)m * sizeof(double));
    return 0;
}
