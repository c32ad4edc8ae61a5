/*
 * test_sdp_eval.c -- policy evaluation in the shortest-path SDP kernels (csrc/dp/sdp.h, sdp.c,
 * sdp_setup.c), against a hand-solved chain, a dense solve and brute-force value iteration
 * (sdp_fixture.h).  test_sdp.c checks locate, improve, reachability and malformed input.
 *
 * Facts checked:
 *  - bc_sdp_evaluate: on a two-state chain J0 = 1 + J0/2 + J1/4, J1 = 2 + J0/8 + J1/2 it converges to
 *    (32/7, 36/7), and one sweep is one Jacobi step; on the whole problem it converges to the
 *    solution of the linear system (I - P_mu) J = g_mu solved here by Gaussian elimination;
 *  - policy iteration (improve + evaluate) ends at the fixed point of the Bellman operator that
 *    brute-force value iteration reaches;
 *  - bc_sdp_evaluate rejects a non-finite stage cost on the policy (BC_ESOLVER), a policy pair
 *    outside its row and a pair for a state without pairs (BC_EVALUE).
 */
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "sdp_fixture.h"

/* ---- evaluate ------------------------------------------------------------------------------ */

/* Two states (0,0,0,a) for a = 0, 1 with one pair each back to the node (0,0,0); the rest empty. */
static int poll_stop(void *ctx)
{
    (void)ctx;
    return 1;
}

static void check_two_state_chain(void)
{
    sdp_case c;
    memset(&c, 0, sizeof c);
    case_wire(&c);
    c.pb.empty_cost = 1000.0;
    for (int64_t s = 0; s <= NSTATE; ++s) c.indptr[s] = s < 1 ? 0 : (s < 2 ? 1 : 2);
    c.nnz = 2;
    for (int k = 0; k < 2; ++k) {
        c.controls[k] = 0;
        c.next[3 * k] = grid_w[0];
        c.next[3 * k + 1] = grid_v[0];
        c.next[3 * k + 2] = grid_s[0];
    }
    c.g[0] = 1.0;
    c.g[1] = 2.0;
    /* P[iv = 0]: rows a = 0, 1 */
    const double P0[4] = { 0.5, 0.25, 0.125, 0.5 };
    for (int q = 0; q < 4; ++q) c.P[q] = P0[q];
    for (int q = 4; q < NV * NA * NA; ++q) c.P[q] = 0.25;
    for (int row = 0; row < NV * NA; ++row) c.p_off[row] = 1.0 - c.P[row * NA] - c.P[row * NA + 1];
    c.nclamped_expected = 0;
    if (case_locate(&c, 1) != BC_OK) return;
    bc_err err;
    bc_err_clear(&err);
    CHECK_EQ_INT(bc_sdp_check(&c.pb, c.nnz, BC_SDP_CHECK_FULL, &err), BC_OK);
    int64_t pos[NSTATE];
    for (int64_t s = 0; s < NSTATE; ++s) pos[s] = s < 2 ? s : -1;
    double J[NSTATE] = { 0 };
    int iters = 0;
    double resid = 0.0;
    /* one sweep from 0: J = g (and the penalty on the empty states) */
    CHECK_EQ_INT(bc_sdp_evaluate(&c.pb, c.g, pos, J, 1, 0.0, &iters, &resid, 1, NULL, &err), BC_OK);
    CHECK_EQ_INT(iters, 1);
    CHECK_EQ_DBL(J[0], 1.0);
    CHECK_EQ_DBL(J[1], 2.0);
    for (int64_t s = 2; s < NSTATE; ++s) CHECK_EQ_DBL(J[s], 1000.0);
    /* a second sweep: J0 = 1 + 0.5 + 0.5, J1 = 2 + 0.125 + 1 */
    CHECK_EQ_INT(bc_sdp_evaluate(&c.pb, c.g, pos, J, 1, 0.0, &iters, &resid, 1, NULL, &err), BC_OK);
    CHECK_EQ_DBL(J[0], 2.0);
    CHECK_EQ_DBL(J[1], 3.125);
    /* a cancel whose poll says stop: BC_EINTR before the first sweep, J the last iterate (untouched) */
    bc_cancel stop;
    bc_cancel_init(&stop, poll_stop, NULL);
    stop.next = 0.0;
    CHECK_EQ_INT(bc_sdp_evaluate(&c.pb, c.g, pos, J, 100, 0.0, &iters, &resid, 1, &stop, &err), BC_EINTR);
    CHECK_EQ_INT(iters, 0);
    CHECK_EQ_DBL(J[0], 2.0);
    CHECK_EQ_DBL(J[1], 3.125);
    bc_err_clear(&err);
    /* to convergence: (I - P) J = g, J = (32/7, 36/7).  The stopping rule is relative to
     * max |J| over all states (here the penalty 1000), and the sweep contracts by rho = 3/4 (the
     * largest row sum of P), so the error is at most rho / (1 - rho) * resid * 1000. */
    for (int run = 0; run < 3; ++run) {
        const double tol = run == 2 ? 0.0 : 1e-15;   /* 0: sweep to the floating-point fixed point */
        memset(J, 0, sizeof J);
        CHECK_EQ_INT(bc_sdp_evaluate(&c.pb, c.g, pos, J, run == 2 ? 400 : 100000, tol, &iters, &resid, 1 + run % 2, NULL, &err),
                     BC_OK);
        CHECK(iters > 10);
        if (run < 2) CHECK(resid <= tol && iters < 100000);
        const double bound = 3.0 * resid * 1000.0 + 4e-15;
        CHECK_CLOSE(J[0], 32.0 / 7.0, bound);
        CHECK_CLOSE(J[1], 36.0 / 7.0, bound);
        if (run == 2) CHECK(bound < 1e-13);
        for (int64_t s = 2; s < NSTATE; ++s) CHECK_EQ_DBL(J[s], 1000.0);
    }
    /* improve from the fixed point: the only pairs, the same J (Bellman equation) */
    double Jnew[NSTATE];
    int64_t pnew[NSTATE];
    CHECK_EQ_INT(bc_sdp_improve(&c.pb, c.g, J, Jnew, pnew, NULL, 1, &err), BC_OK);
    CHECK_CLOSE(Jnew[0], J[0], 1e-14);
    CHECK_CLOSE(Jnew[1], J[1], 1e-14);
    /* a non-finite stage cost on the policy's pair: BC_ESOLVER */
    c.g[1] = INFINITY;
    bc_err_clear(&err);
    CHECK_EQ_INT(bc_sdp_evaluate(&c.pb, c.g, pos, J, 10, 1e-12, &iters, &resid, 1, NULL, &err), BC_ESOLVER);
    c.g[1] = 2.0;
    /* a policy pair outside its row */
    pos[1] = 0;
    bc_err_clear(&err);
    CHECK_EQ_INT(bc_sdp_evaluate(&c.pb, c.g, pos, J, 10, 1e-12, &iters, &resid, 1, NULL, &err), BC_EVALUE);
    pos[1] = 1;
    pos[5] = 0;   /* a pair for an empty state */
    bc_err_clear(&err);
    CHECK_EQ_INT(bc_sdp_evaluate(&c.pb, c.g, pos, J, 10, 1e-12, &iters, &resid, 1, NULL, &err), BC_EVALUE);
}

static void check_evaluate_and_iterate(check_rng *r, int use_fill)
{
    sdp_case c;
    case_build(r, &c, 0);
    if (case_locate(&c, 1) != BC_OK) return;
    if (use_fill) {
        for (int64_t s = 0; s < NSTATE; ++s) c.fill_src[s] = -1;
        c.fill_src[9] = 10;
        c.fill_src[22] = 3;
        c.pb.fill_src = c.fill_src;
    }
    bc_err err;
    bc_err_clear(&err);
    double J[NSTATE], Jx[NSTATE], Jnew[NSTATE];
    int64_t pos[NSTATE];
    int32_t ctrl[NSTATE], ctrl_prev[NSTATE];
    int iters;
    double resid;
    /* policy evaluation of the greedy policy of a random J = the linear system's solution */
    random_J(r, 0, J);
    CHECK_EQ_INT(bc_sdp_improve(&c.pb, c.g, J, Jnew, pos, ctrl, 1, &err), BC_OK);
    exact_policy_value(&c, pos, Jx);
    for (int nt = 1; nt <= 2; ++nt) {
        memcpy(J, Jnew, sizeof J);
        CHECK_EQ_INT(bc_sdp_evaluate(&c.pb, c.g, pos, J, 100000, 1e-15, &iters, &resid, nt, NULL, &err), BC_OK);
        CHECK(resid <= 1e-15 && iters < 100000);
        for (int64_t s = 0; s < NSTATE; ++s) CHECK_CLOSE(J[s], Jx[s], 1e-11 * (1.0 + fabs(Jx[s])));
    }
    /* policy iteration to its end: a fixed point of T, equal to value iteration's limit */
    memset(ctrl_prev, 0xff, sizeof ctrl_prev);
    int stable = 0;
    for (int it = 0; it < 50 && !stable; ++it) {
        CHECK_EQ_INT(bc_sdp_improve(&c.pb, c.g, J, Jnew, pos, ctrl, 1, &err), BC_OK);
        stable = memcmp(ctrl, ctrl_prev, sizeof ctrl) == 0;
        memcpy(ctrl_prev, ctrl, sizeof ctrl);
        memcpy(J, Jnew, sizeof J);
        CHECK_EQ_INT(bc_sdp_evaluate(&c.pb, c.g, pos, J, 100000, 1e-15, &iters, &resid, 1, NULL, &err), BC_OK);
    }
    CHECK(stable);
    CHECK_EQ_INT(bc_sdp_improve(&c.pb, c.g, J, Jnew, pos, ctrl, 1, &err), BC_OK);
    for (int64_t s = 0; s < NSTATE; ++s) CHECK_CLOSE(Jnew[s], J[s], 1e-11 * (1.0 + fabs(J[s])));
    double V[NSTATE] = { 0 }, Vn[NSTATE];
    int32_t cb[NSTATE];
    int64_t pb[NSTATE];
    for (int it = 0; it < 2000; ++it) {   /* contraction factor <= 7/8: 2000 sweeps reach round-off */
        brute_improve(&c, V, Vn, cb, pb);
        memcpy(V, Vn, sizeof V);
    }
    for (int64_t s = 0; s < NSTATE; ++s) {
        CHECK_CLOSE(J[s], V[s], 1e-10 * (1.0 + fabs(V[s])));
        CHECK_EQ_INT(ctrl[s], cb[s]);
    }
}

int main(void)
{
    /* the state test_sdp.c's generator (seed 777) had reached here before this program was split
     * off: the same cases as before the split */
    check_rng r = { UINT64_C(0xf8d3e5fd2c65244a) };
    check_two_state_chain();
    for (int q = 0; q < 3; ++q) {
        check_evaluate_and_iterate(&r, 0);
        check_evaluate_and_iterate(&r, 1);
    }
    return check_report("test_sdp_eval");
}
