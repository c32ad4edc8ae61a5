/*
 * condense.h -- static condensation of the particle shells out of the DFN iteration matrix.
 *
 * Unknowns split into S (the solid-concentration shells, 2/3 to 4/5 of all unknowns) and R (the
 * rest).  Each particle's shells couple only to each other (a tridiagonal block A_PP: spherical
 * diffusion) and, through the surface flux and the surface concentration, to a few R unknowns of
 * their node (A_PR: outer shell row x {J, phi1, phi2, delta}; A_RP: kinetic row x outer shell).  So
 *
 *   [A_SS A_SR] [dS]   [b_S]        S_R = A_RR - sum_P A_RP A_PP^-1 A_PR   (Schur complement)
 *   [A_RS A_RR] [dR] = [b_R]   ==>  S_R dR = b_R - sum_P A_RP A_PP^-1 b_P,
 *                                   dP = A_PP^-1 (b_P - A_PR dR)  per particle,
 *
 * with one Thomas solve per particle and KLU only on the R block (its pattern, plus the Schur
 * fill, fixed at set-up).  A_PR lives in the outer shell's row only (the surface flux: A_PR =
 * e_N c^T) and A_RP in its column only (the surface concentration; with the surface extrapolated
 * from two shells, DFNOptions.surface, in the column below it too), so the reduced right-hand side
 * needs only the last entry of A_PP^-1 b_P, which the forward Thomas sweep already gives (and the
 * one below, one back-sweep step from it); the back sweep runs once, in the expansion, on b_P -
 * e_N (c^T dR), whose forward sweep differs from that of b_P in the last entry only.  The Schur
 * fill needs (A_PP^-1 e_N)_N = 1 / the last pivot (and (A_PP^-1 e_N)_{N-1} = -u'_{N-1} / it).
 * The sweeps run over all particles of an electrode at once (the sweep of one particle is a chain
 * of dependent operations; interleaved, the chains overlap).  Where an electrode's particles have
 * equal blocks (constant diffusivity: checked on the values at each condensation) the block is
 * factored once and the sweeps read one set of coefficients.  The structure is checked on the
 * actual pattern when the plan is built; where it does not hold the caller keeps the full matrix.
 */
#ifndef BC_DFN_CONDENSE_H
#define BC_DFN_CONDENSE_H

#include <stdint.h>

#include <sundials/sundials_types.h>

#include "core/status.h"
#include "dfn/model/model.h"
#include "dfn/model/jac_sparse.h"

/* The symbolic part: partition, reduced pattern and the maps (shared by all matrices). */
typedef struct bc_dfn_cplan {
    int64_t n, nr;                 /* full size, reduced size */
    int64_t *red;                  /* full index -> reduced index, -1 for shells */
    int64_t *rinv;                 /* reduced index -> full index */
    int npart;
    int64_t *p0;                   /* first shell (full index) of particle k */
    int *pn;                       /* shells of particle k */
    int ngrp;                      /* runs of consecutive particles of one electrode with equal pn */
    int *grp;                      /* particles grp[g] .. grp[g+1]-1 form run g (ngrp + 1 entries) */
    int64_t *bstart;               /* per particle: CSC position where its shells' columns start */
    int64_t *glen;                 /* per run: values in its particles' shell columns but the outer one */
    int *gcmp;                     /* per run: the blocks' row patterns agree (values comparable as ranges) */
    /* reduced CSC pattern */
    sunindextype *colptr, *rowval;
    int64_t nnz;
    int64_t nrr, *rr_full, *rr_red;  /* the R x R entries: full and reduced CSC positions */
    /* A_PP: full CSC positions of sub/diag/super entries of shell i of particle k (-1: none) */
    int64_t *qlo, *qdi, *qup;      /* indexed by full shell index */
    /* A_PR: per particle, its distinct R columns (reduced index) and the entries (shell, column slot, q) */
    int *ncol;                     /* per particle */
    int64_t *colr;                 /* [k * maxc + m] reduced column */
    int maxc;
    int64_t *prent_ptr;            /* per particle: entries prent[prent_ptr[k] .. prent_ptr[k+1]) */
    int64_t *prent_shell, *prent_slot, *prent_q;
    /* A_RP: per particle entries (reduced row, shell, q) and, per entry and slot, the reduced position
     * of the Schur fill (row, colr[slot]) */
    int64_t *rpent_ptr;
    int64_t *rpent_row, *rpent_shell, *rpent_q, *rpent_fill;  /* fill: [e * maxc + m] */
} bc_dfn_cplan;

/* The numeric part of one matrix: Thomas factors, the A_PR rows, A_RP values, reduced values. */
typedef struct bc_dfn_cnum {
    double *tl, *td, *tu;          /* per full shell index: Thomas sub, inverse pivot, modified super */
    double *cv;                    /* per particle: maxc slots, the A_PR row (colr order) */
    double *rpval;                 /* A_RP values per entry */
    double *val;                   /* reduced CSC values (before equilibration) */
    double *w;                     /* work, length n */
    int *gshared;                  /* per run of particles: all have the same block (one set of sweep coefficients) */
} bc_dfn_cnum;

/* Build the plan from the full pattern; BC_OK with plan->npart = 0 means "structure not as
 * expected: do not condense". */
int bc_dfn_cplan_build(const bc_dfn_model *m, const bc_dfn_csc *csc, bc_dfn_cplan *plan, bc_err *err);
void bc_dfn_cplan_free(bc_dfn_cplan *plan);
int bc_dfn_cnum_alloc(const bc_dfn_cplan *plan, bc_dfn_cnum *num);
void bc_dfn_cnum_free(bc_dfn_cnum *num);

/* From the full CSC values: factor the particle blocks and form the reduced values num->val.
 * Returns 0, or 1 when a particle block is singular. */
int bc_dfn_condense(const bc_dfn_cplan *plan, const double *fullval, bc_dfn_cnum *num);

/* Right-hand side of the reduced system from the full b (length n): writes bR (length nr) and
 * keeps the forward Thomas sweep of b_P in num->w for bc_dfn_expand. */
void bc_dfn_condense_rhs(const bc_dfn_cplan *plan, bc_dfn_cnum *num, const double *b, double *bR);

/* Full solution x (length n) from the reduced solution xR (length nr). */
void bc_dfn_expand(const bc_dfn_cplan *plan, const bc_dfn_cnum *num, const double *xR, double *x);

#endif /* BC_DFN_CONDENSE_H */
