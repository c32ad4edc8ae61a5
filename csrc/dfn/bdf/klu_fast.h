/*
 * klu_fast.h -- solves with KLU's factors read in place, for the BDF's condensed iteration matrix.
 *
 * KLU's own solve divides by U's diagonal once per row, and those divisions are a chain of
 * dependent operations: on the DFN's condensed system (221 unknowns, one BTF block) the U solve
 * took twice the L solve.  Here the inverse diagonal is formed once per factorisation and the two
 * triangular solves multiply instead; the row and column equilibration factors of bdf_linear.c are
 * applied in the permutation passes.
 *
 * The solves run by rows: each factorisation's L and U are copied into row-major form, so that an
 * unknown is a sum of finished ones kept in a register, where KLU's column sweep stored every update
 * and loaded it back for the next column (on a nearly banded matrix its elimination tree is a path,
 * and that store-and-reload was the solve's chain).  While each column's length and entry rows stay
 * those of the last factorisation (a refactorisation keeps them; both are checked), only the values
 * are copied, through a map.  Each row sums its terms in the order in which
 * the column sweep applied them (L: ascending columns; U: descending), so the result is the same
 * double as klu_solve's loops with the multiplication.
 *
 * The factors are read in KLU's documented-in-source layout (klu_internal.h: each column of L and U
 * packed in Numeric->LUbx as its row indices, then its values; unchanged since KLU 1.0).  It is
 * used only for one BTF block without KLU's own scaling, and only after a solve on the first
 * factorisation agreed with klu_solve (bdf_linear.c); otherwise SUNDIALS' KLU solve is used.
 */
#ifndef BC_DFN_KLU_FAST_H
#define BC_DFN_KLU_FAST_H

#include <stdint.h>

#include <sundials/sundials_linearsolver.h>
#include <sundials/sundials_types.h>

typedef struct bc_klu_fast {
    int state;          /* 0 not yet checked against klu_solve, 1 checked, -1 not usable */
    int ready;          /* the current factorisation is loaded */
    int64_t n;
    double *rud, *x;    /* inverse of U's diagonal; permuted work vector */
    const sunindextype *P, *Q;
    int32_t *lrp, *urp; /* row starts (n + 1) of the strict L and U parts; next: a work row */
    int32_t *lci, *uci; /* their column indices, then values (capacity cap each) */
    double *lv, *uv;
    int32_t *next;
    int32_t *lmap, *umap; /* per packed entry (column order): its row position and its row (2 cap) */
    int64_t cap;
    sunindextype *sig;  /* the column lengths the rows were built for: Llen, Ulen (2n) */
    int sig_ok;
} bc_klu_fast;

/* 0 ok, -1 out of memory. */
int bc_klu_fast_alloc(bc_klu_fast *f, int64_t n);
void bc_klu_fast_free(bc_klu_fast *f);

/* After each successful SUNLinSolSetup of the KLU solver LS: load its factors (f->ready) if they
 * have the supported shape (one block, no KLU scaling, order n) and the row copy could be allocated. */
void bc_klu_fast_load(bc_klu_fast *f, SUNLinearSolver LS);

/* x = cs .* (A^-1 (rs .* b)) from the loaded factors; b and x of length n, not aliased. */
void bc_klu_fast_solve(const bc_klu_fast *f, const double *b, const double *rs, const double *cs, double *x);

#endif /* BC_DFN_KLU_FAST_H */
