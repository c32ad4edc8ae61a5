/*
 * test_sdp.c -- the shortest-path SDP kernels (csrc/dp/sdp.h, sdp.c, sdp_setup.c) against a
 * brute-force Bellman backup written from the equations of sdp.h (sdp_fixture.h): locate,
 * improve, reachability and malformed input.  test_sdp_eval.c checks policy evaluation.
 *
 * Facts checked:
 *  - bc_sdp_locate: cells and weights of next states on the (omega_e, v, soc) grid (on nodes,
 *    between nodes, outside: clamped and counted); a NaN coordinate is BC_EVALUE;
 *  - bc_sdp_improve = the Bellman operator (eq. 3.21): Jnew(s) = min_k g[k] + sum_a' P[iv, ia, a']
 *    Jlin(next_k, a'), exactly on a problem with dyadic numbers and next states on grid nodes
 *    (all sums exact), to 1e-12 on a problem with real numbers and next states between nodes;
 *    the argmin is the lowest control id among ties; empty rows give empty_cost and -1; the
 *    results do not depend on the thread count nor on the order of the pairs in a row; fill_src
 *    copies the cost-to-go of the named live state;
 *  - bc_sdp_reachable agrees with its definition (a fixed-point search written here);
 *  - bc_sdp_check rejects a malformed indptr (not starting at 0, decreasing, not ending at nnz),
 *    cells off the grid and weights outside [0, 1] with BC_EVALUE, at the documented levels;
 *    improve and evaluate reject a cell off the grid.
 */
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "sdp_fixture.h"

/* ---- locate -------------------------------------------------------------------------------- */

static void check_locate(check_rng *r)
{
    sdp_case c;
    case_build(r, &c, 0);
    if (case_locate(&c, 1) != BC_OK) return;
    int32_t base2[NSTATE * MAXPAIR];
    double t2[3 * NSTATE * MAXPAIR];
    bc_err err;
    bc_err_clear(&err);
    int64_t ncl = 0;
    CHECK_EQ_INT(bc_sdp_locate(&c.pb, c.nnz, c.next, base2, t2, &ncl, 2, &err), BC_OK);
    CHECK(memcmp(base2, c.base, (size_t)c.nnz * sizeof *base2) == 0);
    CHECK(memcmp(t2, c.t, (size_t)(3 * c.nnz) * sizeof *t2) == 0);
    for (int64_t k = 0; k < c.nnz; ++k) {
        int64_t i[3];
        double t[3];
        cell1(grid_w, NW, c.next[3 * k], &i[0], &t[0]);
        cell1(grid_v, NV, c.next[3 * k + 1], &i[1], &t[1]);
        cell1(grid_s, NS, c.next[3 * k + 2], &i[2], &t[2]);
        CHECK_EQ_INT(c.base[k], (i[0] * NV + i[1]) * NS + i[2]);
        for (int d = 0; d < 3; ++d) CHECK_CLOSE(c.t[3 * k + d], t[d], 1e-14);
    }
    CHECK_EQ_INT(bc_sdp_check(&c.pb, c.nnz, BC_SDP_CHECK_FULL, &err), BC_OK);
    /* NaN */
    c.next[3 * 7 + 1] = NAN;
    bc_err_clear(&err);
    CHECK_EQ_INT(bc_sdp_locate(&c.pb, c.nnz, c.next, base2, t2, &ncl, 1, &err), BC_EVALUE);
    CHECK(strstr(err.msg, "pair 7") != NULL);
}

/* ---- improve ------------------------------------------------------------------------------- */

static void check_improve_case(check_rng *r, int dyadic)
{
    sdp_case c;
    case_build(r, &c, dyadic);
    if (case_locate(&c, 1) != BC_OK) return;
    double J[NSTATE], Jnew[NSTATE], Jb[NSTATE], Jnew2[NSTATE];
    int64_t pos[NSTATE], posb[NSTATE], pos2[NSTATE];
    int32_t ctrl[NSTATE], ctrlb[NSTATE], ctrl2[NSTATE];
    bc_err err;
    for (int trial = 0; trial < 20; ++trial) {
        random_J(r, dyadic, J);
        bc_err_clear(&err);
        CHECK_EQ_INT(bc_sdp_improve(&c.pb, c.g, J, Jnew, pos, ctrl, 1, &err), BC_OK);
        brute_improve(&c, J, Jb, ctrlb, posb);
        for (int64_t s = 0; s < NSTATE; ++s) {
            if (dyadic) CHECK_EQ_DBL(Jnew[s], Jb[s]);
            else CHECK_CLOSE(Jnew[s], Jb[s], 1e-12 * (1.0 + fabs(Jb[s])));
            CHECK_EQ_INT(ctrl[s], ctrlb[s]);
            CHECK_EQ_INT(pos[s], posb[s]);
            if (pos[s] >= 0) CHECK_EQ_INT(c.controls[pos[s]], ctrl[s]);
        }
        CHECK_EQ_INT(ctrl[5], 1);   /* the exact tie: the lower id, listed second */
        CHECK_EQ_INT(pos[5], c.indptr[5] + 1);
        CHECK(pos[9] == -1 && ctrl[9] == -1 && Jnew[9] == c.pb.empty_cost);
        /* NULL ctrl and two threads: the same numbers */
        CHECK_EQ_INT(bc_sdp_improve(&c.pb, c.g, J, Jnew2, pos2, NULL, 2, &err), BC_OK);
        CHECK(memcmp(Jnew, Jnew2, sizeof Jnew) == 0);
        CHECK(memcmp(pos, pos2, sizeof pos) == 0);
    }
    /* reversed pairs in every row: the same cost-to-go and control ids */
    sdp_case rv = c;
    case_wire(&rv);
    for (int64_t s = 0; s < NSTATE; ++s) {
        const int64_t lo = c.indptr[s], hi = c.indptr[s + 1];
        for (int64_t k = lo; k < hi; ++k) {
            const int64_t kr = lo + hi - 1 - k;
            rv.controls[kr] = c.controls[k];
            rv.base[kr] = c.base[k];
            rv.g[kr] = c.g[k];
            for (int d = 0; d < 3; ++d) {
                rv.t[3 * kr + d] = c.t[3 * k + d];
                rv.next[3 * kr + d] = c.next[3 * k + d];
            }
        }
    }
    random_J(r, dyadic, J);
    CHECK_EQ_INT(bc_sdp_improve(&c.pb, c.g, J, Jnew, pos, ctrl, 1, &err), BC_OK);
    CHECK_EQ_INT(bc_sdp_improve(&rv.pb, rv.g, J, Jnew2, pos2, ctrl2, 1, &err), BC_OK);
    for (int64_t s = 0; s < NSTATE; ++s) {
        CHECK_EQ_DBL(Jnew2[s], Jnew[s]);
        CHECK_EQ_INT(ctrl2[s], ctrl[s]);
        if (pos[s] >= 0) CHECK_EQ_INT(pos2[s], c.indptr[s] + c.indptr[s + 1] - 1 - pos[s]);
    }
    /* fill_src: the empty states copy a live state's cost-to-go */
    for (int64_t s = 0; s < NSTATE; ++s) c.fill_src[s] = -1;
    c.fill_src[9] = 4;
    c.fill_src[22] = 31;
    c.pb.fill_src = c.fill_src;
    CHECK_EQ_INT(bc_sdp_improve(&c.pb, c.g, J, Jnew, pos, ctrl, 1, &err), BC_OK);
    brute_improve(&c, J, Jb, ctrlb, posb);
    CHECK_EQ_DBL(Jnew[9], Jnew[4]);
    CHECK_EQ_DBL(Jnew[22], Jnew[31]);
    CHECK(pos[9] == -1 && pos[22] == -1 && ctrl[9] == -1);
    for (int64_t s = 0; s < NSTATE; ++s) {
        if (dyadic) CHECK_EQ_DBL(Jnew[s], Jb[s]);
        else CHECK_CLOSE(Jnew[s], Jb[s], 1e-12 * (1.0 + fabs(Jb[s])));
    }
}

/* ---- reachability -------------------------------------------------------------------------- */

static void check_reachable(check_rng *r)
{
    for (int trial = 0; trial < 30; ++trial) {
        sdp_case c;
        case_build(r, &c, trial % 2);
        /* sparse chain: some rows without exit (p_off = 0), some zero probabilities */
        for (int64_t row = 0; row < NV * NA; ++row) {
            double sum = 0.0;
            for (int64_t a = 0; a < NA; ++a) {
                const double pa = check_rng_int(r, 3) == 0 ? 0.0 : 0.5;
                c.P[row * NA + a] = pa;
                sum += pa;
            }
            c.p_off[row] = check_rng_int(r, 3) == 0 ? 1.0 - sum : 0.0;
        }
        if (case_locate(&c, 1) != BC_OK) return;
        uint8_t reach[NSTATE], want[NSTATE];
        int64_t nun = -1;
        bc_err err;
        bc_err_clear(&err);
        CHECK_EQ_INT(bc_sdp_reachable(&c.pb, reach, &nun, &err), BC_OK);
        /* the definition: least fixed point of reach(s) = p_off > 0 or no pairs or some pair
         * has a corner of positive weight and an a' of positive probability into a reachable state */
        for (int64_t s = 0; s < NSTATE; ++s) {
            const int64_t row = ((s / (NA * NS)) % NV) * NA + s % NA;
            want[s] = c.p_off[row] > 0.0 || c.indptr[s + 1] == c.indptr[s];
        }
        for (int changed = 1; changed;) {
            changed = 0;
            for (int64_t s = 0; s < NSTATE; ++s) {
                if (want[s]) continue;
                const int64_t row = ((s / (NA * NS)) % NV) * NA + s % NA;
                for (int64_t k = c.indptr[s]; k < c.indptr[s + 1] && !want[s]; ++k) {
                    int64_t gidx[8];
                    double w[8];
                    corners(c.next + 3 * k, gidx, w);
                    for (int q = 0; q < 8; ++q)
                        for (int64_t a = 0; a < NA; ++a)
                            if (w[q] > 0.0 && c.P[row * NA + a] > 0.0 && want[gidx[q] * NA + a]) want[s] = 1;
                }
                changed |= want[s];
            }
        }
        int64_t nwant = 0;
        for (int64_t s = 0; s < NSTATE; ++s) {
            CHECK_EQ_INT(reach[s], want[s]);
            nwant += !want[s];
        }
        CHECK_EQ_INT(nun, nwant);
    }
}

/* ---- malformed input ----------------------------------------------------------------------- */

static void check_bad_input(check_rng *r)
{
    sdp_case c;
    case_build(r, &c, 1);
    if (case_locate(&c, 1) != BC_OK) return;
    bc_err err;
    for (int level = BC_SDP_CHECK_CSR; level <= BC_SDP_CHECK_FULL; ++level) {
        bc_err_clear(&err);
        CHECK_EQ_INT(bc_sdp_check(&c.pb, c.nnz, level, &err), BC_OK);
    }
    /* indptr not starting at 0 */
    c.indptr[0] = 1;
    bc_err_clear(&err);
    CHECK_EQ_INT(bc_sdp_check(&c.pb, c.nnz, BC_SDP_CHECK_CSR, &err), BC_EVALUE);
    CHECK(err.status == BC_EVALUE && err.msg[0] != '\0');
    c.indptr[0] = 0;
    /* decreasing */
    const int64_t keep = c.indptr[10];
    c.indptr[10] = c.indptr[11] + 1;
    bc_err_clear(&err);
    CHECK_EQ_INT(bc_sdp_check(&c.pb, c.nnz, BC_SDP_CHECK_CSR, &err), BC_EVALUE);
    c.indptr[10] = keep;
    /* not ending at nnz */
    bc_err_clear(&err);
    CHECK_EQ_INT(bc_sdp_check(&c.pb, c.nnz + 1, BC_SDP_CHECK_CSR, &err), BC_EVALUE);
    bc_err_clear(&err);
    CHECK_EQ_INT(bc_sdp_check(&c.pb, c.nnz - 1, BC_SDP_CHECK_CSR, &err), BC_EVALUE);
    /* a grid axis too short */
    c.pb.ns = 1;
    bc_err_clear(&err);
    CHECK_EQ_INT(bc_sdp_check(&c.pb, c.nnz, BC_SDP_CHECK_CSR, &err), BC_EVALUE);
    c.pb.ns = NS;
    /* a cell off the grid: the largest valid lower corner is (NW-2, NV-2, NS-2) */
    const int32_t hi = (int32_t)(((NW - 2) * NV + (NV - 2)) * NS + (NS - 2));
    const int32_t kb = c.base[3];
    c.base[3] = hi;
    bc_err_clear(&err);
    CHECK_EQ_INT(bc_sdp_check(&c.pb, c.nnz, BC_SDP_CHECK_CELLS, &err), BC_OK);
    c.base[3] = hi + 1;
    bc_err_clear(&err);
    CHECK_EQ_INT(bc_sdp_check(&c.pb, c.nnz, BC_SDP_CHECK_CSR, &err), BC_OK);   /* not looked at */
    CHECK_EQ_INT(bc_sdp_check(&c.pb, c.nnz, BC_SDP_CHECK_CELLS, &err), BC_EVALUE);
    double J[NSTATE] = { 0 }, Jnew[NSTATE];
    int64_t pos[NSTATE];
    bc_err_clear(&err);
    CHECK_EQ_INT(bc_sdp_improve(&c.pb, c.g, J, Jnew, pos, NULL, 1, &err), BC_EVALUE);
    CHECK(strstr(err.msg, "pair 3") != NULL);
    c.base[3] = -1;
    bc_err_clear(&err);
    CHECK_EQ_INT(bc_sdp_check(&c.pb, c.nnz, BC_SDP_CHECK_CELLS, &err), BC_EVALUE);
    bc_err_clear(&err);
    CHECK_EQ_INT(bc_sdp_improve(&c.pb, c.g, J, Jnew, pos, NULL, 2, &err), BC_EVALUE);
    /* evaluation of a policy through that pair */
    int64_t s3 = 0;
    while (c.indptr[s3 + 1] <= 3) ++s3;
    for (int64_t s = 0; s < NSTATE; ++s) pos[s] = c.indptr[s + 1] > c.indptr[s] ? c.indptr[s] : -1;
    pos[s3] = 3;
    int iters;
    double resid;
    bc_err_clear(&err);
    CHECK_EQ_INT(bc_sdp_evaluate(&c.pb, c.g, pos, J, 10, 1e-12, &iters, &resid, 1, NULL, &err), BC_EVALUE);
    c.base[3] = kb;
    bc_err_clear(&err);
    CHECK_EQ_INT(bc_sdp_evaluate(&c.pb, c.g, pos, J, 10, 1e-12, &iters, &resid, 1, NULL, &err), BC_OK);
    /* a weight outside [0, 1]: only the full check looks */
    const double kt = c.t[3 * 4 + 2];
    c.t[3 * 4 + 2] = 1.5;
    bc_err_clear(&err);
    CHECK_EQ_INT(bc_sdp_check(&c.pb, c.nnz, BC_SDP_CHECK_CELLS, &err), BC_OK);
    CHECK_EQ_INT(bc_sdp_check(&c.pb, c.nnz, BC_SDP_CHECK_FULL, &err), BC_EVALUE);
    c.t[3 * 4 + 2] = NAN;
    bc_err_clear(&err);
    CHECK_EQ_INT(bc_sdp_check(&c.pb, c.nnz, BC_SDP_CHECK_FULL, &err), BC_EVALUE);
    c.t[3 * 4 + 2] = kt;
    /* every pair of a state with an infinite cost: no finite minimum, BC_ESOLVER */
    for (int64_t k = c.indptr[0]; k < c.indptr[1]; ++k) c.g[k] = INFINITY;
    CHECK(c.indptr[1] > c.indptr[0]);
    bc_err_clear(&err);
    CHECK_EQ_INT(bc_sdp_improve(&c.pb, c.g, J, Jnew, pos, NULL, 1, &err), BC_ESOLVER);
}

int main(void)
{
    check_rng r = { 777 };
    check_locate(&r);
    for (int q = 0; q < 3; ++q) {
        check_improve_case(&r, 1);
        check_improve_case(&r, 0);
    }
    /* the generator state these checks started from before test_sdp_eval.c was split off
     * (its checks drew in between): the same cases as before the split */
    r.s = UINT64_C(0x2a81863d348295e8);
    check_reachable(&r);
    check_bad_input(&r);
    return check_report("test_sdp");
}
