/*
 * condense.c -- static condensation of the particle shells (see condense.h for the algebra).
 */
#include <stdlib.h>
#include <string.h>

#include "core/compiler.h"
#include "dfn/bdf/condense.h"

#define CMAXC 8  /* distinct R columns one particle's shells may touch */

void bc_dfn_cplan_free(bc_dfn_cplan *p)
{
    void *arr[] = { p->red, p->rinv, p->p0, p->pn, p->grp, p->bstart, p->glen, p->gcmp, p->colptr, p->rowval,
                    p->rr_full, p->rr_red, p->qlo, p->qdi, p->qup, p->ncol, p->colr, p->prent_ptr, p->prent_shell, p->prent_slot,
                    p->prent_q, p->rpent_ptr, p->rpent_row, p->rpent_shell, p->rpent_q, p->rpent_fill };
    for (size_t k = 0; k < sizeof arr / sizeof arr[0]; ++k) free(arr[k]);
    memset(p, 0, sizeof *p);
}

void bc_dfn_cnum_free(bc_dfn_cnum *num)
{
    free(num->tl);
    free(num->td);
    free(num->tu);
    free(num->cv);
    free(num->rpval);
    free(num->val);
    free(num->w);
    free(num->gshared);
    memset(num, 0, sizeof *num);
}

int bc_dfn_cnum_alloc(const bc_dfn_cplan *p, bc_dfn_cnum *num)
{
    memset(num, 0, sizeof *num);
    const size_t n = (size_t)p->n;
    num->tl = (double *)calloc(n, sizeof(double));
    num->td = (double *)calloc(n, sizeof(double));
    num->tu = (double *)calloc(n, sizeof(double));
    num->cv = (double *)calloc((size_t)(p->npart > 0 ? p->npart : 1) * (size_t)p->maxc, sizeof(double));
    num->rpval = (double *)calloc((size_t)(p->rpent_ptr[p->npart] > 0 ? p->rpent_ptr[p->npart] : 1), sizeof(double));
    num->val = (double *)calloc((size_t)(p->nnz > 0 ? p->nnz : 1), sizeof(double));
    num->w = (double *)calloc(n, sizeof(double));
    num->gshared = (int *)calloc((size_t)(p->ngrp > 0 ? p->ngrp : 1), sizeof(int));
    if (!num->tl || !num->td || !num->tu || !num->cv || !num->rpval || !num->val || !num->w || !num->gshared) {
        bc_dfn_cnum_free(num);
        return -1;
    }
    return 0;
}

typedef struct { int64_t col, row; } pair_t;

static int cmp_pair(const void *a, const void *b)
{
    const pair_t *x = (const pair_t *)a, *y = (const pair_t *)b;
    if (x->col != y->col) return x->col < y->col ? -1 : 1;
    return (x->row > y->row) - (x->row < y->row);
}

/* Reduced CSC position of (row, col), or -1. */
static int64_t rpos(const bc_dfn_cplan *p, int64_t row, int64_t col)
{
    sunindextype lo = p->colptr[col], hi = p->colptr[col + 1];
    while (lo < hi) {
        sunindextype mid = lo + (hi - lo) / 2;
        if (p->rowval[mid] < row) lo = mid + 1;
        else hi = mid;
    }
    return (lo < p->colptr[col + 1] && p->rowval[lo] == row) ? (int64_t)lo : -1;
}

int bc_dfn_cplan_build(const bc_dfn_model *m, const bc_dfn_csc *csc, bc_dfn_cplan *p, bc_err *err)
{
    memset(p, 0, sizeof *p);
    const int64_t n = m->n;
    int64_t *part = NULL, *prcount = NULL, *rpcount = NULL;
    pair_t *pairs = NULL;
    p->n = n;
    p->npart = m->nn + m->np;
    p->maxc = CMAXC;
    p->red = (int64_t *)malloc((size_t)n * sizeof(int64_t));
    part = (int64_t *)malloc((size_t)n * sizeof(int64_t));
    p->p0 = (int64_t *)malloc((size_t)p->npart * sizeof(int64_t));
    p->pn = (int *)malloc((size_t)p->npart * sizeof(int));
    p->qlo = (int64_t *)malloc((size_t)n * sizeof(int64_t));
    p->qdi = (int64_t *)malloc((size_t)n * sizeof(int64_t));
    p->qup = (int64_t *)malloc((size_t)n * sizeof(int64_t));
    p->ncol = (int *)calloc((size_t)p->npart, sizeof(int));
    p->colr = (int64_t *)malloc((size_t)p->npart * CMAXC * sizeof(int64_t));
    p->prent_ptr = (int64_t *)calloc((size_t)p->npart + 1, sizeof(int64_t));
    p->rpent_ptr = (int64_t *)calloc((size_t)p->npart + 1, sizeof(int64_t));
    prcount = (int64_t *)calloc((size_t)p->npart + 1, sizeof(int64_t));
    rpcount = (int64_t *)calloc((size_t)p->npart + 1, sizeof(int64_t));
    p->grp = (int *)malloc(((size_t)p->npart + 1) * sizeof(int));
    if (!p->red || !part || !p->p0 || !p->pn || !p->qlo || !p->qdi || !p->qup || !p->ncol || !p->colr ||
        !p->prent_ptr || !p->rpent_ptr || !prcount || !rpcount || !p->grp)
        goto nomem;
    for (int64_t i = 0; i < n; ++i) {
        part[i] = -1;
        p->qlo[i] = p->qdi[i] = p->qup[i] = -1;
    }
    int k = 0;
    for (int ix = 0; ix < m->nx; ++ix) {
        int r = bc_dfn_region(m, ix);
        if (r == 1) continue;
        int nrk = r == 0 ? m->nr_n : m->nr_p;
        p->p0[k] = bc_dfn_i_cs(m, ix, 0);
        p->pn[k] = nrk;
        for (int i = 0; i < nrk; ++i) part[p->p0[k] + i] = k;
        ++k;
    }
    int64_t nr = 0;
    for (int64_t i = 0; i < n; ++i) p->red[i] = part[i] < 0 ? nr++ : -1;
    p->nr = nr;
    p->rinv = (int64_t *)malloc((size_t)(nr ? nr : 1) * sizeof(int64_t));
    if (!p->rinv) goto nomem;
    for (int64_t i = 0; i < n; ++i)
        if (p->red[i] >= 0) p->rinv[p->red[i]] = i;
    /* pass 1: classify the entries, count couplings per particle */
    int ok = 1;
    int64_t nrr = 0;
    for (int64_t j = 0; j < n && ok; ++j)
        for (sunindextype q = csc->colptr[j]; q < csc->colptr[j + 1]; ++q) {
            int64_t r = csc->rowval[q];
            if (part[r] < 0 && part[j] < 0) {
                ++nrr;
            } else if (part[r] >= 0 && part[j] >= 0) {
                if (part[r] != part[j] || r - j > 1 || j - r > 1) ok = 0;  /* not tridiagonal per particle */
                else if (j == r - 1) p->qlo[r] = q;
                else if (j == r) p->qdi[r] = q;
                else p->qup[r] = q;
            } else if (part[r] >= 0) {
                int pk = (int)part[r], slot = -1;
                /* A_PR only in the outer shell's row (the surface flux) */
                if (r != p->p0[pk] + p->pn[pk] - 1) { ok = 0; break; }
                for (int s2 = 0; s2 < p->ncol[pk]; ++s2)
                    if (p->colr[pk * CMAXC + s2] == p->red[j]) slot = s2;
                if (slot < 0) {
                    if (p->ncol[pk] == CMAXC) { ok = 0; break; }
                    p->colr[pk * CMAXC + p->ncol[pk]++] = p->red[j];
                }
                prcount[pk + 1] += 1;
            } else {
                /* A_RP only in the outer shell's column (the surface concentration), or in the one
                 * below it (a surface extrapolated from the two outer shells) */
                const int64_t N = p->p0[part[j]] + p->pn[part[j]] - 1;
                if (j != N && !(j == N - 1 && p->pn[part[j]] > 1)) { ok = 0; break; }
                rpcount[part[j] + 1] += 1;
            }
        }
    for (int64_t i = 0; i < n && ok; ++i)
        if (part[i] >= 0 && p->qdi[i] < 0) ok = 0;
    if (!ok) {  /* the structure is not the one condensation assumes: the caller keeps the full matrix */
        free(part);
        free(prcount);
        free(rpcount);
        bc_dfn_cplan_free(p);
        return BC_OK;
    }
    p->ngrp = 0;
    for (int pk = 0; pk < p->npart; ++pk)
        if (pk == 0 || p->pn[pk] != p->pn[pk - 1] || pk == m->nn) p->grp[p->ngrp++] = pk;  /* and per electrode */
    p->grp[p->ngrp] = p->npart;
    /* per particle, the CSC values of its shells' columns but the outer one (only block entries:
     * A_RP sits in the outer shell's column; where the surface is extrapolated its entry in the
     * column below is in the range too, and only makes the comparison stricter) as one range from
     * bstart; a run's blocks can be compared as ranges (of glen values) where their row patterns
     * agree (gcmp) */
    p->bstart = (int64_t *)malloc((size_t)(p->npart > 0 ? p->npart : 1) * sizeof(int64_t));
    p->glen = (int64_t *)malloc((size_t)(p->ngrp > 0 ? p->ngrp : 1) * sizeof(int64_t));
    p->gcmp = (int *)malloc((size_t)(p->ngrp > 0 ? p->ngrp : 1) * sizeof(int));
    if (!p->bstart || !p->glen || !p->gcmp) goto nomem;
    for (int g = 0; g < p->ngrp; ++g) {
        const int k0 = p->grp[g], nk = p->pn[k0];
        const int64_t a0 = p->p0[k0];
        p->glen[g] = csc->colptr[a0 + nk - 1] - csc->colptr[a0];
        p->gcmp[g] = 1;
        for (int pk = k0; pk < p->grp[g + 1]; ++pk) {
            const int64_t a = p->p0[pk];
            p->bstart[pk] = csc->colptr[a];
            if (csc->colptr[a + nk - 1] - csc->colptr[a] != p->glen[g]) p->gcmp[g] = 0;
            for (int64_t e = 0; e < p->glen[g] && p->gcmp[g]; ++e)
                if (csc->rowval[p->bstart[pk] + e] - a != csc->rowval[csc->colptr[a0] + e] - a0) p->gcmp[g] = 0;
        }
    }
    for (int pk = 0; pk < p->npart; ++pk) {
        p->prent_ptr[pk + 1] = p->prent_ptr[pk] + prcount[pk + 1];
        p->rpent_ptr[pk + 1] = p->rpent_ptr[pk] + rpcount[pk + 1];
    }
    const int64_t npr = p->prent_ptr[p->npart], nrp = p->rpent_ptr[p->npart];
    p->prent_shell = (int64_t *)malloc((size_t)(npr ? npr : 1) * sizeof(int64_t));
    p->prent_slot = (int64_t *)malloc((size_t)(npr ? npr : 1) * sizeof(int64_t));
    p->prent_q = (int64_t *)malloc((size_t)(npr ? npr : 1) * sizeof(int64_t));
    p->rpent_row = (int64_t *)malloc((size_t)(nrp ? nrp : 1) * sizeof(int64_t));
    p->rpent_shell = (int64_t *)malloc((size_t)(nrp ? nrp : 1) * sizeof(int64_t));
    p->rpent_q = (int64_t *)malloc((size_t)(nrp ? nrp : 1) * sizeof(int64_t));
    p->rpent_fill = (int64_t *)malloc((size_t)(nrp ? nrp : 1) * CMAXC * sizeof(int64_t));
    const int64_t npairs = nrr + nrp * CMAXC;
    pairs = (pair_t *)malloc((size_t)(npairs ? npairs : 1) * sizeof(pair_t));
    if (!p->prent_shell || !p->prent_slot || !p->prent_q || !p->rpent_row || !p->rpent_shell || !p->rpent_q ||
        !p->rpent_fill || !pairs)
        goto nomem;
    /* pass 2: fill the coupling lists and the reduced pattern (R x R entries and the Schur fill) */
    for (int pk = 0; pk < p->npart; ++pk) prcount[pk] = rpcount[pk] = 0;
    int64_t np_ = 0;
    for (int64_t j = 0; j < n; ++j)
        for (sunindextype q = csc->colptr[j]; q < csc->colptr[j + 1]; ++q) {
            int64_t r = csc->rowval[q];
            if (part[r] < 0 && part[j] < 0) {
                pairs[np_++] = (pair_t){ p->red[j], p->red[r] };
            } else if (part[r] >= 0 && part[j] < 0) {
                int pk = (int)part[r];
                int64_t e = p->prent_ptr[pk] + prcount[pk]++;
                int slot = 0;
                while (p->colr[pk * CMAXC + slot] != p->red[j]) ++slot;
                p->prent_shell[e] = r;
                p->prent_slot[e] = slot;
                p->prent_q[e] = q;
            } else if (part[r] < 0 && part[j] >= 0) {
                int pk = (int)part[j];
                int64_t e = p->rpent_ptr[pk] + rpcount[pk]++;
                p->rpent_row[e] = p->red[r];
                p->rpent_shell[e] = j;
                p->rpent_q[e] = q;
                for (int s2 = 0; s2 < p->ncol[pk]; ++s2) pairs[np_++] = (pair_t){ p->colr[pk * CMAXC + s2], p->red[r] };
            }
        }
    qsort(pairs, (size_t)np_, sizeof(pair_t), cmp_pair);
    int64_t u = 0;
    for (int64_t i = 0; i < np_; ++i)
        if (u == 0 || pairs[i].col != pairs[u - 1].col || pairs[i].row != pairs[u - 1].row) pairs[u++] = pairs[i];
    p->nnz = u;
    p->colptr = (sunindextype *)calloc((size_t)nr + 1, sizeof(sunindextype));
    p->rowval = (sunindextype *)malloc((size_t)(u ? u : 1) * sizeof(sunindextype));
    if (!p->colptr || !p->rowval) goto nomem;
    for (int64_t i = 0; i < u; ++i) {
        p->rowval[i] = (sunindextype)pairs[i].row;
        p->colptr[pairs[i].col + 1] += 1;
    }
    for (int64_t c = 0; c < nr; ++c) p->colptr[c + 1] += p->colptr[c];
    p->nrr = nrr;
    p->rr_full = (int64_t *)malloc((size_t)(nrr ? nrr : 1) * sizeof(int64_t));
    p->rr_red = (int64_t *)malloc((size_t)(nrr ? nrr : 1) * sizeof(int64_t));
    if (!p->rr_full || !p->rr_red) goto nomem;
    for (int64_t j = 0, e = 0; j < n; ++j)
        for (sunindextype q = csc->colptr[j]; q < csc->colptr[j + 1]; ++q) {
            int64_t r = csc->rowval[q];
            if (part[r] < 0 && part[j] < 0) {
                p->rr_full[e] = q;
                p->rr_red[e++] = rpos(p, p->red[r], p->red[j]);
            }
        }
    for (int pk = 0; pk < p->npart; ++pk)
        for (int64_t e = p->rpent_ptr[pk]; e < p->rpent_ptr[pk + 1]; ++e)
            for (int s2 = 0; s2 < p->ncol[pk]; ++s2)
                p->rpent_fill[e * CMAXC + s2] = rpos(p, p->rpent_row[e], p->colr[pk * CMAXC + s2]);
    free(pairs);
    free(part);
    free(prcount);
    free(rpcount);
    return BC_OK;
nomem:
    free(pairs);
    free(part);
    free(prcount);
    free(rpcount);
    bc_dfn_cplan_free(p);
    return bc_fail(err, BC_ENOMEM, "cannot allocate the condensation plan");
}

BC_HOT_CLONES
int bc_dfn_condense(const bc_dfn_cplan *p, const double *fv, bc_dfn_cnum *num)
{
    const int C = p->maxc;
    double *restrict val = num->val;
    const int64_t *restrict rr_red = p->rr_red, *restrict rr_full = p->rr_full;
    memset(val, 0, (size_t)p->nnz * sizeof(double));
    for (int64_t e = 0; e < p->nrr; ++e) val[rr_red[e]] += fv[rr_full[e]];
    /* factor the tridiagonal blocks (td = 1 / pivot, tu = modified super-diagonal).  Where all
     * particles of a run have the same block (constant diffusivity: the usual case) it is factored
     * once and copied, and the sweeps read one set of coefficients (num->gshared); otherwise shell
     * by shell over the run's particles at once (each particle's pivots are a chain of dependent
     * divisions; interleaved, the chains overlap) */
    const int64_t *p0 = p->p0, *qlo = p->qlo, *qdi = p->qdi, *qup = p->qup;
    double *restrict tl = num->tl, *restrict td = num->td, *restrict tu = num->tu;
    for (int g = 0; g < p->ngrp; ++g) {
        const int k0 = p->grp[g], k1 = p->grp[g + 1], nk = p->pn[k0];
        /* equal blocks: the shells' columns but the outer one as a range, then the block's two
         * entries in the outer shell's column (which also holds A_RP): (N-1, N) and (N, N) */
        int shared = p->gcmp[g];
        const int64_t N0 = p0[k0] + nk - 1;
        const double up0 = nk > 1 && qup[N0 - 1] >= 0 ? fv[qup[N0 - 1]] : 0.0, di0 = fv[qdi[N0]];
        for (int k = k0 + 1; k < k1 && shared; ++k) {
            const int64_t N = p0[k] + nk - 1;
            shared = memcmp(fv + p->bstart[k], fv + p->bstart[k0], (size_t)p->glen[g] * sizeof(double)) == 0 &&
                     (nk > 1 && qup[N - 1] >= 0 ? fv[qup[N - 1]] : 0.0) == up0 && fv[qdi[N]] == di0;
        }
        num->gshared[g] = shared;
        const int kend = shared ? k0 + 1 : k1;  /* the particles factored */
        for (int k = k0; k < kend; ++k) {
            const int64_t a = p0[k];
            const double piv = fv[qdi[a]];
            if (piv == 0.0) return 1;
            td[a] = 1.0 / piv;
            tl[a] = 0.0;
        }
        for (int i = 1; i < nk; ++i)
            for (int k = k0; k < kend; ++k) {
                const int64_t q = p0[k] + i;
                tu[q - 1] = (qup[q - 1] >= 0 ? fv[qup[q - 1]] : 0.0) * td[q - 1];
                const double lo = qlo[q] >= 0 ? fv[qlo[q]] : 0.0;
                const double piv = fv[qdi[q]] - lo * tu[q - 1];
                if (piv == 0.0) return 1;
                tl[q] = lo;
                td[q] = 1.0 / piv;
            }
        for (int k = k0; k < kend; ++k) tu[p0[k] + nk - 1] = 0.0;
        for (int k = kend; k < k1; ++k) {
            memcpy(tl + p0[k], tl + p0[k0], (size_t)nk * sizeof(double));
            memcpy(td + p0[k], td + p0[k0], (size_t)nk * sizeof(double));
            memcpy(tu + p0[k], tu + p0[k0], (size_t)nk * sizeof(double));
        }
    }
    for (int k = 0; k < p->npart; ++k) {
        const int64_t a = p0[k];
        const int nk = p->pn[k];
        /* A_PR = e_N c^T (N the outer shell): c by column slot; its Schur fill needs z = A_PP^-1 e_N
         * at the shells A_RP reads: z_N = td_N, the last inverse pivot, and z_{N-1} = -tu_{N-1} z_N */
        double *restrict cv = num->cv + (int64_t)k * C;
        memset(cv, 0, (size_t)C * sizeof(double));
        for (int64_t e = p->prent_ptr[k]; e < p->prent_ptr[k + 1]; ++e) cv[p->prent_slot[e]] += fv[p->prent_q[e]];
        const int64_t N = a + nk - 1;
        const double zN = td[N];
        /* Schur fill: S[r, c_m] -= A_RP[r, i] z_i c_m */
        const int nc = p->ncol[k];
        for (int64_t e = p->rpent_ptr[k]; e < p->rpent_ptr[k + 1]; ++e) {
            double v = fv[p->rpent_q[e]];
            num->rpval[e] = v;
            const double vz = v * (p->rpent_shell[e] == N ? zN : -tu[N - 1] * zN);
            const int64_t *fill = p->rpent_fill + e * C;
            for (int s2 = 0; s2 < nc; ++s2) val[fill[s2]] -= vz * cv[s2];
        }
    }
    return 0;
}

BC_HOT_CLONES
void bc_dfn_condense_rhs(const bc_dfn_cplan *p, bc_dfn_cnum *num, const double *b, double *bR)
{
    const int64_t *rinv = p->rinv;
    const double *tl = num->tl, *td = num->td;
    double *w = num->w;
    for (int64_t k = 0; k < p->nr; ++k) bR[k] = b[rinv[k]];
    /* the forward sweep of A_PP^-1 b_P, shell by shell over all particles of a run at once (so
     * that the particles' dependency chains overlap); its last entry is already final */
    for (int g = 0; g < p->ngrp; ++g) {
        const int k0 = p->grp[g], k1 = p->grp[g + 1], nk = p->pn[k0];
        const int64_t *p0 = p->p0;
        if (num->gshared[g]) {  /* one set of coefficients for the run */
            const int64_t a0 = p0[k0];
            for (int k = k0; k < k1; ++k) w[p0[k]] = b[p0[k]] * td[a0];
            for (int i = 1; i < nk; ++i) {
                const double li = tl[a0 + i], di = td[a0 + i];
                for (int k = k0; k < k1; ++k) {
                    const int64_t q = p0[k] + i;
                    w[q] = (b[q] - li * w[q - 1]) * di;
                }
            }
            continue;
        }
        for (int k = k0; k < k1; ++k) w[p0[k]] = b[p0[k]] * td[p0[k]];
        for (int i = 1; i < nk; ++i)
            for (int k = k0; k < k1; ++k) {
                const int64_t q = p0[k] + i;
                w[q] = (b[q] - tl[q] * w[q - 1]) * td[q];
            }
    }
    /* A_RP A_PP^-1 b_P: the outer shell's entry is final after the forward sweep, the one below
     * it takes one step of the back sweep */
    const double *tu = num->tu;
    for (int k = 0; k < p->npart; ++k) {
        const int64_t N = p->p0[k] + p->pn[k] - 1;
        for (int64_t e = p->rpent_ptr[k]; e < p->rpent_ptr[k + 1]; ++e) {
            const int64_t i = p->rpent_shell[e];
            bR[p->rpent_row[e]] -= num->rpval[e] * (i == N ? w[N] : w[i] - tu[i] * w[N]);
        }
    }
}

BC_HOT_CLONES
void bc_dfn_expand(const bc_dfn_cplan *p, const bc_dfn_cnum *num, const double *xR, double *x)
{
    const int C = p->maxc;
    const int64_t *rinv = p->rinv, *p0 = p->p0;
    const double *tu = num->tu, *td = num->td, *w = num->w;
    for (int64_t k = 0; k < p->nr; ++k) x[rinv[k]] = xR[k];
    /* x_P = A_PP^-1 (b_P - e_N c^T x_R): the forward sweep of e_N s changes only the last entry,
     * by -s td_N; then the back sweep, interleaved over the particles as the forward one */
    for (int k = 0; k < p->npart; ++k) {
        const int64_t *cols = p->colr + (int64_t)k * C;
        const double *cv = num->cv + (int64_t)k * C;
        double s = 0.0;  /* c^T x_R */
        for (int s2 = 0; s2 < p->ncol[k]; ++s2) s += cv[s2] * xR[cols[s2]];
        const int64_t qN = p0[k] + p->pn[k] - 1;
        x[qN] = w[qN] - s * td[qN];
    }
    for (int g = 0; g < p->ngrp; ++g) {
        const int k0 = p->grp[g], k1 = p->grp[g + 1], nk = p->pn[k0];
        if (num->gshared[g]) {
            const int64_t a0 = p0[k0];
            for (int i = nk - 2; i >= 0; --i) {
                const double ui = tu[a0 + i];
                for (int k = k0; k < k1; ++k) {
                    const int64_t q = p0[k] + i;
                    x[q] = w[q] - ui * x[q + 1];
                }
            }
            continue;
        }
        for (int i = nk - 2; i >= 0; --i)
            for (int k = k0; k < k1; ++k) {
                const int64_t q = p0[k] + i;
                x[q] = w[q] - tu[q] * x[q + 1];
            }
    }
}
