/*
 * ddp.h -- deterministic dynamic programming by full enumeration for N switched
 * parallel cells (thesis Chapter 4, eqs. 4.1-4.10).
 *
 * The state is the vector of cell SOCs z on a tensor grid (N axes, C order); the control is
 * a switch configuration c in {0 .. 2^N - 1} (cell j connected iff bit j of c is set).
 * The kernel runs the backward recursion
 *
 *     V_K(s)  = terminal[s]
 *     V_k(s)  = min_c { g(s, c) + V~_{k+1}(z'(s, c)) },   k = K-1 .. 0,
 *
 * with V~ the multilinear interpolant of V_{k+1} on the grid, for a pack current that is
 * piecewise constant: each step names one of `ntab` tables built by the caller for the
 * distinct currents.  Stage cost (eq. 4.1 with the soft constraints of eq. 4.6):
 *
 *     g(s, c) = sum_j film_j + a_z (sum_j zviol_j)^2 + a_v (sum_j vviol_j)^2.
 *
 * Configurations that connect at most one cell are separable: a connected cell carries the
 * whole pack current and moves alone along its axis, the others rest and stay on their
 * nodes, so every term is a per-axis array indexed by the cell's own node (`bc_ddp_axis`):
 * with F, Z, W the sums over cells of the rest film, SOC violation and rest voltage violation,
 *
 *     g(s, 0)   = F + a_z Z^2 + a_v W^2,
 *     g(s, 2^j) = (F + dfilm_on_j) + a_z Z^2 + a_v (W + dvviol_on_j)^2.
 * Configurations that connect two or more cells share the current through the common
 * terminal voltage, so they come as per-state tables (`multi_*`).  Infeasible choices carry
 * +inf film (or cost) and are skipped; corners with zero weight are skipped so that an
 * infinite value never meets a zero weight.  Ties go to the lowest configuration index.
 * Memory: two value arrays of S doubles plus the policy (K x S bytes, 255 = none feasible).
 */
#ifndef BC_DDP_H
#define BC_DDP_H

#include <stdint.h>

#include "core/cancel.h"
#include "core/status.h"

#define BC_DDP_MAXCELLS 6
#define BC_DDP_NONE 255

/* Per-axis terms of one table; every array has n_j entries (the axis' nodes). */
typedef struct bc_ddp_axis {
    const double *film_rest;   /* film grown at rest over one step */
    const double *dfilm_on;    /* extra film when this cell alone carries the pack current (+inf: infeasible) */
    const double *zviol;       /* SOC limit violation of the node */
    const double *vviol_rest;  /* voltage limit violation at rest (OCV) */
    const double *dvviol_on;   /* change of the voltage violation when carrying the pack current */
    const int64_t *on_shift;   /* flat-index offset from the state to the lower corner of its next state */
    const double *on_t;        /* weight towards the upper node */
} bc_ddp_axis;

typedef struct bc_ddp_table {
    bc_ddp_axis axis[BC_DDP_MAXCELLS];
    const int64_t *multi_base; /* (S, M): flat index of the lower corner of the next state */
    const double *multi_t;     /* (S, M, N): weights (0 on unmoved axes) */
    const double *multi_cost;  /* (S, M): stage cost, +inf if infeasible */
} bc_ddp_table;

typedef struct bc_ddp_problem {
    int ncell;                       /* N, 1 .. BC_DDP_MAXCELLS */
    int64_t shape[BC_DDP_MAXCELLS];  /* nodes per axis (>= 2) */
    double alpha_soc, alpha_voltage; /* a_z, a_v */
    int ntab;
    const bc_ddp_table *tables;      /* ntab tables */
} bc_ddp_problem;

/* Number of configurations connecting two or more of n cells: 2^n - n - 1. */
static inline int bc_ddp_nmulti(int n) { return (1 << n) - n - 1; }

/*
 * Backward recursion over K steps; step_table[k] picks the table of step k.  terminal (S)
 * is V_K; value0 (S) receives V_0; policy (K x S) the optimal configuration of each step.
 * forced (K, may be NULL): where forced[k] >= 0 only that configuration is allowed at step k,
 * which evaluates a fixed schedule on the same grid (its V_0 bounds the optimum from above).
 * cancel (core/cancel.h, polled between steps; NULL: never): BC_EINTR, value0 then holds V_k of the
 * last step k done (err->t_reached = k) and policy the rows k .. K-1.
 */
int bc_ddp_backward(const bc_ddp_problem *pb, int64_t nsteps, const int32_t *step_table, const int32_t *forced,
                    const double *terminal, double *value0, uint8_t *policy, int nthreads, bc_cancel *cancel,
                    bc_err *err);

#endif /* BC_DDP_H */
