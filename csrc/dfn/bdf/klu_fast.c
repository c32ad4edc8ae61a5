/*
 * klu_fast.c -- solves with KLU's factors read in place (see klu_fast.h).
 */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "core/compiler.h"
#include "dfn/bdf/klu_fast.h"

#ifdef BC_HAVE_KLU
#include <sunlinsol/sunlinsol_klu.h>
#endif

int bc_klu_fast_alloc(bc_klu_fast *f, int64_t n)
{
    memset(f, 0, sizeof *f);
    f->n = n;
    const size_t m = (size_t)(n > 0 ? n : 1);
    f->rud = (double *)malloc(m * sizeof(double));
    f->x = (double *)malloc(m * sizeof(double));
    f->lrp = (int32_t *)malloc((m + 1) * sizeof(int32_t));
    f->urp = (int32_t *)malloc((m + 1) * sizeof(int32_t));
    f->next = (int32_t *)malloc((m + 1) * sizeof(int32_t));
    f->sig = (sunindextype *)malloc(2 * m * sizeof(sunindextype));
    if (!f->rud || !f->x || !f->lrp || !f->urp || !f->next || !f->sig) {
        bc_klu_fast_free(f);
        return -1;
    }
    return 0;
}

static void free_rows(bc_klu_fast *f)
{
    free(f->lci);
    free(f->uci);
    free(f->lv);
    free(f->uv);
    free(f->lmap);
    free(f->umap);
    f->lci = f->uci = f->lmap = f->umap = NULL;
    f->lv = f->uv = NULL;
    f->cap = 0;
    f->sig_ok = 0;
}

void bc_klu_fast_free(bc_klu_fast *f)
{
    free_rows(f);
    free(f->rud);
    free(f->x);
    free(f->lrp);
    free(f->urp);
    free(f->next);
    free(f->sig);
    memset(f, 0, sizeof *f);
}

/* A packed column: its len indices (as many doubles as they fill), then its len values. */
static inline void column(const double *LU, sunindextype ip, sunindextype len, const sunindextype **idx,
                          const double **val)
{
    const double *xp = LU + ip;
    *idx = (const sunindextype *)xp;
    *val = xp + (len * (sunindextype)sizeof(sunindextype) + (sunindextype)sizeof(double) - 1) /
                    (sunindextype)sizeof(double);
}

#ifdef BC_HAVE_KLU
/* The row pattern rp/ci of one strict triangle (len/ip per column); the columns are visited in
 * ascending order (L) or descending (U), which is the order of each row's terms.  For the e-th entry
 * in that visiting order, map[2e] receives its position in the rows and map[2e + 1] its row; the
 * values follow by refresh_rows. */
static void to_rows(bc_klu_fast *f, const double *LU, const sunindextype *ip, const sunindextype *len,
                    int descending, int32_t *rp, int32_t *ci, int32_t *map)
{
    const int64_t n = f->n;
    int32_t *next = f->next;
    for (int64_t i = 0; i <= n; ++i) next[i] = 0;
    for (int64_t j = 0; j < n; ++j) {
        const sunindextype *idx;
        const double *val;
        column(LU, ip[j], len[j], &idx, &val);
        for (sunindextype p = 0; p < len[j]; ++p) next[idx[p] + 1] += 1;
    }
    rp[0] = 0;
    for (int64_t i = 0; i < n; ++i) rp[i + 1] = rp[i] + next[i + 1];
    for (int64_t i = 0; i < n; ++i) next[i] = rp[i];
    int64_t e = 0;
    for (int64_t jj = 0; jj < n; ++jj) {
        const int64_t j = descending ? n - 1 - jj : jj;
        const sunindextype *idx;
        const double *val;
        column(LU, ip[j], len[j], &idx, &val);
        for (sunindextype p = 0; p < len[j]; ++p) {
            const int32_t q = next[idx[p]]++;
            ci[q] = (int32_t)j;
            map[2 * e] = q;
            map[2 * e + 1] = (int32_t)idx[p];
            ++e;
        }
    }
}

/* The values of a triangle into the rows to_rows built for the same column lengths; 0 done, 1 an
 * entry's row is not the one the map was built for (the caller rebuilds). */
static int refresh_rows(const bc_klu_fast *f, const double *LU, const sunindextype *ip, const sunindextype *len,
                        int descending, const int32_t *map, double *v)
{
    const int64_t n = f->n;
    int64_t e = 0;
    for (int64_t jj = 0; jj < n; ++jj) {
        const int64_t j = descending ? n - 1 - jj : jj;
        const sunindextype *idx;
        const double *val;
        column(LU, ip[j], len[j], &idx, &val);
        for (sunindextype p = 0; p < len[j]; ++p, ++e) {
            if (idx[p] != map[2 * e + 1]) return 1;
            v[map[2 * e]] = val[p];
        }
    }
    return 0;
}
#endif

void bc_klu_fast_load(bc_klu_fast *f, SUNLinearSolver LS)
{
    f->ready = 0;
#ifdef BC_HAVE_KLU
    /* f->rud is allocated only for a KLU solver (bdf_linear.c): never read another kind's content */
    if (f->state < 0 || LS == NULL || f->rud == NULL || SUNLinSolGetID(LS) != SUNLINEARSOLVER_KLU) return;
    sun_klu_numeric *N = SUNLinSol_KLUGetNumeric(LS);
    sun_klu_symbolic *S = SUNLinSol_KLUGetSymbolic(LS);
    if (N == NULL || S == NULL || N->nblocks != 1 || N->Rs != NULL || (int64_t)N->n != f->n || N->LUbx == NULL)
        return;
    /* KLU's index arrays have sunindextype's width (sunlinsol_klu.h picks klu_l_* for 64 bits) */
    const sunindextype *Llen = (const sunindextype *)N->Llen, *Ulen = (const sunindextype *)N->Ulen;
    int64_t lnz = 0, unz = 0;
    for (int64_t k = 0; k < f->n; ++k) {
        lnz += Llen[k];
        unz += Ulen[k];
    }
    const int64_t need = lnz > unz ? lnz : unz;
    if (need > INT32_MAX || f->n >= INT32_MAX) return;  /* the row copy's indices are 32-bit */
    if (need > f->cap) {
        free_rows(f);
        const size_t c = (size_t)(need > 0 ? need : 1);
        f->lci = (int32_t *)malloc(c * sizeof(int32_t));
        f->uci = (int32_t *)malloc(c * sizeof(int32_t));
        f->lv = (double *)malloc(c * sizeof(double));
        f->uv = (double *)malloc(c * sizeof(double));
        f->lmap = (int32_t *)malloc(2 * c * sizeof(int32_t));
        f->umap = (int32_t *)malloc(2 * c * sizeof(int32_t));
        if (!f->lci || !f->uci || !f->lv || !f->uv || !f->lmap || !f->umap) {
            free_rows(f);  /* the caller falls back to KLU's own solve */
            return;
        }
        f->cap = need;
    }
    f->P = (const sunindextype *)N->Pnum;
    f->Q = (const sunindextype *)S->Q;
    const double *LU = (const double *)N->LUbx[0];
    const double *ud = (const double *)N->Udiag;
    for (int64_t k = 0; k < f->n; ++k) {
        if (!(ud[k] != 0.0)) return;
        f->rud[k] = 1.0 / ud[k];
    }
    const sunindextype *Lip = (const sunindextype *)N->Lip, *Uip = (const sunindextype *)N->Uip;
    /* the rows live in the permuted index space, so they depend only on each column's length and
     * entry rows: a refactorisation keeps both, and only the values move */
    const size_t row = (size_t)f->n * sizeof(sunindextype);
    int same = f->sig_ok && memcmp(f->sig, Llen, row) == 0 && memcmp(f->sig + f->n, Ulen, row) == 0 &&
               refresh_rows(f, LU, Lip, Llen, 0, f->lmap, f->lv) == 0 &&
               refresh_rows(f, LU, Uip, Ulen, 1, f->umap, f->uv) == 0;
    if (!same) {
        to_rows(f, LU, Lip, Llen, 0, f->lrp, f->lci, f->lmap);
        to_rows(f, LU, Uip, Ulen, 1, f->urp, f->uci, f->umap);
        refresh_rows(f, LU, Lip, Llen, 0, f->lmap, f->lv);  /* the map was just built: rows agree */
        refresh_rows(f, LU, Uip, Ulen, 1, f->umap, f->uv);
        memcpy(f->sig, Llen, row);
        memcpy(f->sig + f->n, Ulen, row);
        f->sig_ok = 1;
    }
    f->ready = 1;
#else
    (void)LS;
#endif
}

BC_HOT_CLONES
void bc_klu_fast_solve(const bc_klu_fast *f, const double *b, const double *rs, const double *cs, double *x)
{
    const int64_t n = f->n;
    double *restrict X = f->x;
    const sunindextype *P = f->P, *Q = f->Q;
    const int32_t *restrict rp = f->lrp, *restrict ci = f->lci;
    const double *restrict v = f->lv;
    /* L (unit diagonal): row i's terms in ascending columns; the last is mostly column i - 1, whose
     * value is still in a register (xprev) */
    double xprev = 0.0;
    for (int64_t i = 0; i < n; ++i) {
        double s = b[P[i]] * rs[P[i]];
        const int32_t p1 = rp[i + 1];
        int32_t p = rp[i];
        if (p < p1) {
            for (; p < p1 - 1; ++p) s -= v[p] * X[ci[p]];
            s -= v[p] * (ci[p] == i - 1 ? xprev : X[ci[p]]);
        }
        X[i] = s;
        xprev = s;
    }
    /* U: row i's terms in descending columns, the last mostly column i + 1; then the diagonal */
    rp = f->urp;
    ci = f->uci;
    v = f->uv;
    for (int64_t i = n - 1; i >= 0; --i) {
        double s = X[i];
        const int32_t p1 = rp[i + 1];
        int32_t p = rp[i];
        if (p < p1) {
            for (; p < p1 - 1; ++p) s -= v[p] * X[ci[p]];
            s -= v[p] * (ci[p] == i + 1 ? xprev : X[ci[p]]);
        }
        s *= f->rud[i];
        X[i] = s;
        xprev = s;
    }
    for (int64_t k = 0; k < n; ++k) x[Q[k]] = X[k] * cs[Q[k]];
}
