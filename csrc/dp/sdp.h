/*
 * sdp.h -- shortest-path stochastic dynamic programming on a 4-D state grid (Moura 2011, Sec. 3.1.3).
 *
 * The state x = (omega_e, v, soc, a) lives on a tensor grid; the flat state index is C order,
 *     s = ((iw*nv + iv)*ns + isoc)*na + ia.
 * Admissible controls are in CSR form: the pairs k in [indptr[s], indptr[s+1]) of state s carry
 * the control id controls[k], the stage cost g[k] and the continuous next state
 * next_state[k] = (omega_e', v', soc').  The next acceleration a' is a grid node, drawn from the
 * Markov chain P[iv, ia, a'] = p(a' | v, a); with probability p_off[iv, ia] = 1 - sum_a' P the
 * system enters the absorbing vehicle-off state, whose cost-to-go is zero.
 *
 * Bellman operator (no discounting, stochastic shortest path):
 *     Q(s, k) = g[k] + sum_a' P[iv(s), ia(s), a'] * Jlin(omega_e', v', soc', a')
 *     (T J)(s) = min_{k in U(s)} Q(s, k)                                  (eq. 3.21)
 *     (T_mu J)(s) = Q(s, mu(s))                                            (eq. 3.20)
 * where Jlin is the trilinear interpolant of J over the (omega_e, v, soc) axes at each a' node.
 * Next states outside the grid are clamped to it on each axis (the producer marks such controls
 * inadmissible anyway).  Ties in the minimum go to the lowest control id, so results do not depend
 * on the order of pairs in a row nor on the number of threads.
 *
 * A state without admissible controls (an empty CSR row) is terminal with the fixed cost-to-go
 * empty_cost (a large penalty, as the "infeasible" cost of Sundstrom & Guzzella's DPM, IEEE CCA 2009);
 * its policy entry is -1.  Alternatively (fill_src), an empty state copies after every sweep the
 * cost-to-go of a nearby live state: it is then only an interpolation node of the feasible region's J.
 * The Python class allows empty states only when the caller chooses one of these treatments.
 *
 * Locations: a pair's cell is stored as `base` (flat index over (omega_e, v, soc) of the cell's
 * lower corner) and three weights t in [0, 1]; they are computed once (bc_sdp_locate) because
 * they do not change between iterations.
 */
#ifndef BC_SDP_H
#define BC_SDP_H

#include <stdint.h>

#include "core/cancel.h"
#include "core/status.h"

typedef struct bc_sdp_problem {
    int64_t nw, nv, ns, na;        /* axis lengths (nw, nv, ns >= 2; na >= 1) */
    const double *grid_w;          /* omega_e axis [rad/s], nw, strictly increasing */
    const double *grid_v;          /* v axis [m/s], nv */
    const double *grid_s;          /* soc axis [-], ns */
    const int64_t *indptr;         /* nstates + 1 */
    const int32_t *controls;       /* nnz control ids (tie-breaking) */
    const int32_t *base;           /* nnz cell lower corners (bc_sdp_locate) */
    const double *t;               /* nnz x 3 weights (bc_sdp_locate) */
    const double *P;               /* nv x na x na transition probabilities */
    const double *p_off;           /* nv x na probability of vehicle-off */
    double empty_cost;             /* cost-to-go of a state without admissible controls (a terminal penalty) */
    const int64_t *fill_src;       /* NULL, or per state: -1, or the live state whose J an empty state copies */
} bc_sdp_problem;

static inline int64_t bc_sdp_nstates(const bc_sdp_problem *pb) { return pb->nw * pb->nv * pb->ns * pb->na; }
static inline int64_t bc_sdp_ngrid3(const bc_sdp_problem *pb) { return pb->nw * pb->nv * pb->ns; }
static inline int64_t bc_sdp_nnz(const bc_sdp_problem *pb) { return pb->indptr[bc_sdp_nstates(pb)]; }

/*
 * Cell and weights of nnz next states (nnz x 3) on the (omega_e, v, soc) grid, clamping each
 * coordinate to its axis; *nclamped counts the pairs with a coordinate outside its axis.
 * NaN coordinates are an error (BC_EVALUE naming the pair).
 */
int bc_sdp_locate(const bc_sdp_problem *pb, int64_t nnz, const double *next_state, int32_t *base, double *t,
                  int64_t *nclamped, int nthreads, bc_err *err);

/*
 * Check indptr (starts at 0, non-decreasing, ends at nnz: BC_SDP_CHECK_CSR), also that every corner
 * read of every cell stays inside the grid (BC_SDP_CHECK_CELLS), also every weight t in [0, 1]
 * (BC_SDP_CHECK_FULL, once at set-up).  bc_sdp_improve and bc_sdp_evaluate check the cells they
 * read themselves, so their callers need only BC_SDP_CHECK_CSR (O(states), not O(pairs) per call).
 */
enum { BC_SDP_CHECK_CSR = 0, BC_SDP_CHECK_CELLS = 1, BC_SDP_CHECK_FULL = 2 };
int bc_sdp_check(const bc_sdp_problem *pb, int64_t nnz, int level, bc_err *err);

/*
 * reach[s] = 1 when vehicle-off can be reached from s with positive probability under some policy
 * (a backward search from the states with p_off > 0 through every admissible pair's corners of
 * positive weight and every a' of positive probability); 0 otherwise.  Every state reachable is
 * exactly the condition for a proper policy to exist.  *nunreach counts the zeros.
 */
int bc_sdp_reachable(const bc_sdp_problem *pb, uint8_t *reach, int64_t *nunreach, bc_err *err);

/*
 * Policy improvement (eq. 3.21): Jnew = T J and pos[s] = the pair attaining the minimum (-1 and
 * empty_cost for a state without admissible controls); ctrl (NULL or nstates) receives the control
 * id of pos[s] (-1 without controls), which the kernel has at hand (the tie-breaking reads it).
 * J and Jnew have nstates entries; a NaN or inf Q is an error (BC_ESOLVER).
 */
int bc_sdp_improve(const bc_sdp_problem *pb, const double *g, const double *J, double *Jnew, int64_t *pos,
                   int32_t *ctrl, int nthreads, bc_err *err);

/*
 * Truncated policy evaluation (eq. 3.20): J <- T_mu J repeated until
 * ||J_{n+1} - J_n||_inf / ||J_{n+1}||_inf <= tol or max_iter sweeps.  J is updated in place
 * (Jacobi sweeps through a workspace); *iters and *resid report the sweeps done and the last
 * relative change.  A non-finite J is BC_ESOLVER (J then holds the last finite iterate); a cancel
 * (core/cancel.h, polled between sweeps; NULL: never) is BC_EINTR with J the last iterate.
 */
int bc_sdp_evaluate(const bc_sdp_problem *pb, const double *g, const int64_t *pos, double *J, int max_iter,
                    double tol, int *iters, double *resid, int nthreads, bc_cancel *cancel, bc_err *err);

/*
 * The expected cost-to-go field before interpolation, for every chain row r = iv*na + ia:
 *     H[r*G + q] = sum_a' P[iv, ia, a'] J[q*na + a']      (G = nw*nv*ns, H has nv*na*G entries)
 * with the very arithmetic of bc_sdp_improve, so that g + bc_sdp_field_at(H + r*G, ...) at a pair's
 * cell is bit for bit the Q the improvement computed (the off-grid controller of phev/ reads it).
 */
int bc_sdp_expected_field(const bc_sdp_problem *pb, const double *J, double *H, bc_err *err);
/*
 * The closed loop's per-step slice of H: for the fixed next speed v' (cell iv, weight tv) and chain rows
 * rows[k] with weights w[k],
 *     S[iw*ns + is] = sum_k w[k] (H_r(iw, iv, is) + tv (H_r(iw, iv+1, is) - H_r(iw, iv, is)))
 * (nw*ns values), then bc_sdp_slice_at blends S in soc and omega_e: for one row of weight 1 the value is
 * bit for bit what bc_sdp_improve adds to g at that cell (sdp_impl.h blends along v first).
 */
void bc_sdp_slice(const bc_sdp_problem *pb, const double *H, int nrow, const int64_t *rows, const double *w, int64_t iv,
                  double tv, double *S);
double bc_sdp_slice_at(const bc_sdp_problem *pb, const double *S, int64_t iw, int64_t is, double tw, double ts);

#endif /* BC_SDP_H */
