/*
 * test_dfn_model.c -- the DFN residual kernel (csrc/dfn/model/model.h, residual.c, ocp.c):
 * parameters, state layout, rest states, domain and bad input.  The shared fixtures (parameters,
 * meshes, row magnitudes) are in dfn_fixture.h; test_dfn_balance.c checks the rest.
 *
 * Facts checked:
 *  - the X-macro parameter list has the 37 names of battctl.params._types.PACK_ORDER in that
 *    order, and bc_dfn_params_unpack maps packed[k] to field k;
 *  - the state layout accessors hit every index of [0, n) exactly once, n as model.h counts it;
 *  - without the side reaction (i0s = 0) the rested state bc_dfn_rest_state(soc) is an exact
 *    equilibrium under zero current: every residual row is 0 to 1e-12 of the row's magnitude
 *    (the change of the row when one state component moves by its typical size), at several
 *    SOCs and in the three input modes (voltage mode at the OCV); its SOC (bc_dfn_soc) is the
 *    SOC it was built at and its voltage is U_p(theta_p) - U_n(theta_n);
 *  - with the Ramadass SEI set the rested state is not an equilibrium, by exactly the side
 *    reaction: the film row, the outer-shell rows and the anode kinetic rows equal the values of
 *    eqs. 2.17, 2.24-2.27 recomputed here, all other rows are 0, and the film grows faster at a
 *    higher SOC (Moura's Proposition 1);
 *  - the residual status is 1 for ce <= 0 and for a surface concentration outside (0, c_max);
 *  - bc_dfn_model_init rejects empty meshes and out-of-range parameters with BC_EVALUE.
 */
#include <stddef.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "dfn_fixture.h"

/* ---- parameters and layout ---------------------------------------------------------------- */

static void check_params(void)
{
    CHECK_EQ_INT(bc_dfn_param_count(), NPARAM);
    for (int k = 0; k < NPARAM; ++k) {
        const char *nm = bc_dfn_param_name(k);
        CHECK_MSG(nm != NULL && strcmp(nm, pack_names[k]) == 0, "field %d is %s, PACK_ORDER says %s", k,
                  nm ? nm : "(null)", pack_names[k]);
    }
    CHECK(bc_dfn_param_name(-1) == NULL && bc_dfn_param_name(NPARAM) == NULL);
    double packed[NPARAM];
    for (int k = 0; k < NPARAM; ++k) packed[k] = 1.0 + k;
    bc_dfn_params p;
    bc_dfn_params_unpack(packed, &p);
    double fields[NPARAM];
    CHECK_EQ_INT(sizeof p, sizeof fields);
    memcpy(fields, &p, sizeof fields);   /* the struct is NPARAM doubles in X-macro order */
    for (int k = 0; k < NPARAM; ++k) CHECK_EQ_DBL(fields[k], packed[k]);
    CHECK_EQ_DBL(p.L_n, 1.0);
    CHECK_EQ_DBL(p.ce0, 27.0);
    CHECK_EQ_DBL(p.i0s, 32.0);
    CHECK_EQ_DBL(p.R_SEI, 37.0);
}

static void check_layout(void)
{
    const bc_dfn_params p = params_sei();
    for (int q = 0; q < NMESH; ++q) {
        const mesh me = meshes[q];
        bc_dfn_model m;
        if (init_model(&m, &p, me) != BC_OK) continue;
        CHECK_EQ_INT(m.n, (int64_t)me.nn * (me.nr_n + 5) + 2 * me.ns + (int64_t)me.np * (me.nr_p + 4) + 1);
        int *hits = calloc((size_t)m.n, sizeof *hits);
        int bad = 0;
#define HIT(idx) do { int64_t i_ = (idx); if (i_ < 0 || i_ >= m.n) bad = 1; else ++hits[i_]; } while (0)
        for (int ix = 0; ix < m.nx; ++ix) {
            const int r = bc_dfn_region(&m, ix);
            CHECK_EQ_INT(r, ix < me.nn ? 0 : (ix < me.nn + me.ns ? 1 : 2));
            HIT(bc_dfn_i_ce(&m, ix));
            HIT(bc_dfn_i_phi2(&m, ix));
            if (r == 1) continue;
            const int nr = r == 0 ? me.nr_n : me.nr_p;
            for (int i = 0; i < nr; ++i) HIT(bc_dfn_i_cs(&m, ix, i));
            HIT(bc_dfn_i_phi1(&m, ix));
            HIT(bc_dfn_i_J(&m, ix));
            if (r == 0) HIT(bc_dfn_i_delta(&m, ix));
        }
        HIT(bc_dfn_i_I(&m));
#undef HIT
        CHECK(!bad);
        for (int64_t k = 0; k < m.n; ++k) CHECK_MSG(hits[k] == 1, "index %lld named %d times", (long long)k, hits[k]);
        free(hits);
    }
}

/* ---- rest states -------------------------------------------------------------------------- */

static const double socs[] = { 0.0, 0.05, 0.3, 0.5, 0.9, 1.0 };
#define NSOC ((int)(sizeof socs / sizeof socs[0]))

static void check_rest_no_sei(void)
{
    const bc_dfn_params p = params_no_sei();
    for (int q = 0; q < NMESH; ++q) {
        bc_dfn_model m;
        if (init_model(&m, &p, meshes[q]) != BC_OK) continue;
        const int64_t n = m.n;
        double *y = dalloc(n), *yp = dalloc(n), *res = dalloc(n), *mag = dalloc(n), *delta = dalloc(m.nn);
        for (int k = 0; k < NSOC; ++k) {
            const double soc = socs[k];
            for (int film = 0; film < 2; ++film) {
                for (int ix = 0; ix < m.nn; ++ix) delta[ix] = film ? 1e-9 * (1 + ix) : 0.0;
                bc_dfn_rest_state(&m, soc, film ? delta : NULL, y, yp);
                for (int64_t i = 0; i < n; ++i) CHECK_EQ_DBL(yp[i], 0.0);
                for (int ix = 0; ix < m.nn; ++ix) CHECK_EQ_DBL(y[bc_dfn_i_delta(&m, ix)], delta[ix]);
                CHECK_EQ_DBL(y[bc_dfn_i_I(&m)], 0.0);
                const double tn = p.theta_n0 + soc * (p.theta_n100 - p.theta_n0);
                const double tp = p.theta_p0 + soc * (p.theta_p100 - p.theta_p0);
                const double ocv = bc_ocp_pos(tp) - bc_ocp_neg(tn);
                CHECK_CLOSE(bc_dfn_soc(&m, y), soc, 1e-13);
                CHECK_CLOSE(bc_dfn_voltage(&m, y), ocv, 1e-13);
                CHECK_EQ_DBL(bc_dfn_mean_delta(&m, y), film ? 1e-9 * (m.nn + 1) / 2.0 : 0.0);
                for (int mode = 0; mode < BC_DFN_NMODE; ++mode) {
                    /* zero current, zero power, or the open-circuit voltage */
                    const double value = mode == BC_DFN_VOLTAGE ? ocv : 0.0;
                    CHECK_EQ_INT(bc_dfn_residual(&m, y, yp, mode, value, res), 0);
                    row_magnitudes(&m, y, yp, mode, value, mag);
                    for (int64_t i = 0; i < n; ++i) {
                        CHECK_MSG(mag[i] > 0.0, "row %lld depends on nothing", (long long)i);
                        CHECK_MSG(fabs(res[i]) <= 1e-12 * mag[i], "mesh %d soc %g mode %d: row %lld = %.3g (magnitude %.3g)",
                                  q, soc, mode, (long long)i, res[i], mag[i]);
                    }
                }
            }
        }
        free(y);
        free(yp);
        free(res);
        free(mag);
        free(delta);
    }
}

/*
 * With the side reaction on, the rested state has phi1 - phi2 = U_n(theta_n) at J = 0, so
 * (eqs. 2.25-2.27) J_sd = -i0s a_n exp(-F (U_n - U_sref) / (2 R T)) and J_1 = -J_sd > 0; this moves
 * the film row (2.24), the outer shell (surface flux -J_1/(a F)) and the kinetic row (2.17, with
 * the surface concentration extrapolated by J_1 dr / (2 a F D1)).
 */
static void check_rest_sei(void)
{
    const bc_dfn_params p = params_sei();
    for (int q = 0; q < NMESH; ++q) {
        const mesh me = meshes[q];
        bc_dfn_model m;
        if (init_model(&m, &p, me) != BC_OK) continue;
        const int64_t n = m.n;
        double *y = dalloc(n), *yp = dalloc(n), *res = dalloc(n), *mag = dalloc(n);
        uint8_t *expected_nonzero = calloc((size_t)n, 1);
        double prev_growth = 0.0;
        for (int k = 0; k < NSOC; ++k) {
            const double soc = socs[k];
            bc_dfn_rest_state(&m, soc, NULL, y, yp);
            CHECK_CLOSE(bc_dfn_soc(&m, y), soc, 1e-13);
            CHECK_EQ_INT(bc_dfn_residual(&m, y, yp, BC_DFN_CURRENT, 0.0, res), 0);
            row_magnitudes(&m, y, yp, BC_DFN_CURRENT, 0.0, mag);
            const double F = BC_FARADAY, f = F / (BC_RGAS * p.T);
            const double tn = p.theta_n0 + soc * (p.theta_n100 - p.theta_n0), un = bc_ocp_neg(tn);
            const double jsd = -p.i0s * p.a_n * exp(-0.5 * f * (un - p.U_sref));
            const double j1 = -jsd;
            /* outer shell: w_last = 1 - ((nr-1)/nr)^3 of the particle volume, a_geo = 3 eps1 / R:
             * d c_last/dt = -(3 / (R w_last)) J_1 / (a_geo F) = -J_1 / (w_last eps1 F) */
            const double nr = me.nr_n, w_last = 1.0 - pow((nr - 1.0) / nr, 3.0);
            const double shell_row = j1 / (w_last * p.eps1_n * F);
            const double film_row = p.M_P / (p.a_n * p.rho_P * F) * jsd;
            const double csurf = tn * p.cmax_n - j1 * (p.R_n / nr) / (2.0 * (3.0 * p.eps1_n / p.R_n) * F * p.D1_n);
            const double i0 = p.k_n * sqrt(p.ce0 * csurf * (p.cmax_n - csurf));
            const double kin_row = (un - bc_ocp_neg(csurf / p.cmax_n)) - asinh(j1 / (2.0 * p.a_n * i0)) / (p.alpha * f);
            memset(expected_nonzero, 0, (size_t)n);
            for (int ix = 0; ix < m.nn; ++ix) {
                const int64_t id = bc_dfn_i_delta(&m, ix), ish = bc_dfn_i_cs(&m, ix, me.nr_n - 1), iJ = bc_dfn_i_J(&m, ix);
                CHECK_CLOSE(res[id], film_row, 1e-12 * fabs(film_row));
                CHECK_CLOSE(res[ish], shell_row, 1e-12 * fabs(shell_row));
                CHECK_CLOSE(res[iJ], kin_row, 1e-12 * fabs(kin_row) + 1e-15);
                expected_nonzero[id] = expected_nonzero[ish] = expected_nonzero[iJ] = 1;
                CHECK(res[id] < 0.0);   /* d delta/dt = -res > 0: the film grows at rest */
            }
            for (int64_t i = 0; i < n; ++i)
                if (!expected_nonzero[i])
                    CHECK_MSG(fabs(res[i]) <= 1e-12 * mag[i], "soc %g: row %lld = %.3g (magnitude %.3g)", soc,
                              (long long)i, res[i], mag[i]);
            /* Proposition 1: the growth rate increases with the SOC (U_n decreases) */
            const double growth = -res[bc_dfn_i_delta(&m, 0)];
            if (k > 0) CHECK_MSG(growth > prev_growth, "soc %g: growth %.6g after %.6g", soc, growth, prev_growth);
            prev_growth = growth;
        }
        free(y);
        free(yp);
        free(res);
        free(mag);
        free(expected_nonzero);
    }
}

/* ---- domain and bad input ----------------------------------------------------------------- */

static void check_domain(void)
{
    const bc_dfn_params p = params_sei();
    bc_dfn_model m;
    if (init_model(&m, &p, meshes[0]) != BC_OK) return;
    double *y = dalloc(m.n), *yp = dalloc(m.n), *res = dalloc(m.n);
    bc_dfn_rest_state(&m, 0.5, NULL, y, yp);
    CHECK_EQ_INT(bc_dfn_residual(&m, y, yp, BC_DFN_CURRENT, 0.0, res), 0);
    /* no electrolyte, or less than none, in the separator and in an electrode: inside the model
     * (model.h: the coefficients see c_e held at eps, the kinetics row takes its current form) */
    y[bc_dfn_i_ce(&m, m.nn)] = 0.0;
    y[bc_dfn_i_ce(&m, m.nx - 1)] = -1.0;
    CHECK_EQ_INT(bc_dfn_residual(&m, y, yp, BC_DFN_CURRENT, 0.0, res), 0);
    for (int64_t i = 0; i < m.n; ++i) CHECK(isfinite(res[i]));
    /* at rest (J = 0) with i0 = 0 the current-form row is J_1 (scaled): 0 in the cathode */
    CHECK(res[bc_dfn_i_J(&m, m.nx - 1)] == 0.0);
    y[bc_dfn_i_ce(&m, m.nn)] = NAN;   /* not a state */
    CHECK_EQ_INT(bc_dfn_residual(&m, y, yp, BC_DFN_CURRENT, 0.0, res), 1);
    bc_dfn_rest_state(&m, 0.5, NULL, y, yp);
    const int ixc = m.nx - 1;   /* a cathode particle fuller than full: i0 = 0 in the band, J_1 = 0 */
    y[bc_dfn_i_cs(&m, ixc, m.nr_p - 1)] = 1.01 * p.cmax_p;
    CHECK_EQ_INT(bc_dfn_residual(&m, y, yp, BC_DFN_CURRENT, 0.0, res), 0);
    CHECK(res[bc_dfn_i_J(&m, ixc)] == 0.0);
    bc_dfn_rest_state(&m, 0.5, NULL, y, yp);
    y[bc_dfn_i_cs(&m, 0, m.nr_n - 1)] = -1.0;   /* an anode particle emptier than empty */
    CHECK_EQ_INT(bc_dfn_residual(&m, y, yp, BC_DFN_CURRENT, 0.0, res), 0);
    /* J = 0, so the row is -J_1 g = J_sd g: the side reaction's current (negative), scaled */
    CHECK(isfinite(res[bc_dfn_i_J(&m, 0)]) && res[bc_dfn_i_J(&m, 0)] < 0.0);
    free(y);
    free(yp);
    free(res);
}

static int try_model(const bc_dfn_params *p, int nn, int ns, int np, int nr_n, int nr_p)
{
    bc_dfn_model *m = malloc(sizeof *m);
    bc_err err;
    bc_err_clear(&err);
    const int st = bc_dfn_model_init(m, p, nn, ns, np, nr_n, nr_p, &err);
    CHECK_EQ_INT(err.status, st);
    if (st != BC_OK) CHECK(err.msg[0] != '\0');
    free(m);
    return st;
}

static void check_bad_input(void)
{
    const bc_dfn_params good = params_sei();
    CHECK_EQ_INT(try_model(&good, 3, 2, 4, 5, 3), BC_OK);
    CHECK_EQ_INT(try_model(&good, 1, 1, 1, BC_DFN_MAXR, BC_DFN_MAXR), BC_OK);
    CHECK_EQ_INT(try_model(&good, 0, 2, 4, 5, 3), BC_EVALUE);   /* a zero cell count */
    CHECK_EQ_INT(try_model(&good, 3, 0, 4, 5, 3), BC_EVALUE);
    CHECK_EQ_INT(try_model(&good, 3, 2, 0, 5, 3), BC_EVALUE);
    CHECK_EQ_INT(try_model(&good, -1, 2, 4, 5, 3), BC_EVALUE);
    CHECK_EQ_INT(try_model(&good, 3, 2, 4, 0, 3), BC_EVALUE);
    CHECK_EQ_INT(try_model(&good, 3, 2, 4, 5, 0), BC_EVALUE);
    CHECK_EQ_INT(try_model(&good, 3, 2, 4, BC_DFN_MAXR + 1, 3), BC_EVALUE);
    CHECK_EQ_INT(try_model(&good, 3, 2, 4, 5, BC_DFN_MAXR + 1), BC_EVALUE);
    /* every parameter that must be positive, set to 0, -1, NaN and inf in turn */
    const size_t positive[] = {
        offsetof(bc_dfn_params, L_n), offsetof(bc_dfn_params, L_s), offsetof(bc_dfn_params, L_p),
        offsetof(bc_dfn_params, R_n), offsetof(bc_dfn_params, R_p), offsetof(bc_dfn_params, cmax_n),
        offsetof(bc_dfn_params, cmax_p), offsetof(bc_dfn_params, D1_n), offsetof(bc_dfn_params, D1_p),
        offsetof(bc_dfn_params, D2), offsetof(bc_dfn_params, eps1_n), offsetof(bc_dfn_params, eps1_p),
        offsetof(bc_dfn_params, eps2_n), offsetof(bc_dfn_params, eps2_s), offsetof(bc_dfn_params, eps2_p),
        offsetof(bc_dfn_params, sigma_n), offsetof(bc_dfn_params, sigma_p), offsetof(bc_dfn_params, area),
        offsetof(bc_dfn_params, a_n), offsetof(bc_dfn_params, a_p), offsetof(bc_dfn_params, alpha),
        offsetof(bc_dfn_params, k_n), offsetof(bc_dfn_params, k_p), offsetof(bc_dfn_params, T),
        offsetof(bc_dfn_params, ce0), offsetof(bc_dfn_params, M_P), offsetof(bc_dfn_params, rho_P),
        offsetof(bc_dfn_params, kappa_P),
    };
    const double badv[4] = { 0.0, -1.0, NAN, INFINITY };
    for (size_t k = 0; k < sizeof positive / sizeof positive[0]; ++k)
        for (int b = 0; b < 4; ++b) {
            bc_dfn_params p = good;
            memcpy((char *)&p + positive[k], &badv[b], sizeof(double));
            CHECK_MSG(try_model(&p, 3, 2, 4, 5, 3) == BC_EVALUE, "parameter %s = %g accepted",
                      bc_dfn_param_name((int)(positive[k] / sizeof(double))), badv[b]);
        }
    bc_dfn_params p = good;
    p.t_plus = 1.0;
    CHECK_EQ_INT(try_model(&p, 3, 2, 4, 5, 3), BC_EVALUE);
    p.t_plus = -0.01;
    CHECK_EQ_INT(try_model(&p, 3, 2, 4, 5, 3), BC_EVALUE);
    p.t_plus = NAN;
    CHECK_EQ_INT(try_model(&p, 3, 2, 4, 5, 3), BC_EVALUE);
    p.t_plus = 0.0;
    CHECK_EQ_INT(try_model(&p, 3, 2, 4, 5, 3), BC_OK);
    p = good;
    p.i0s = -1e-9;
    CHECK_EQ_INT(try_model(&p, 3, 2, 4, 5, 3), BC_EVALUE);
    p.i0s = 0.0;
    CHECK_EQ_INT(try_model(&p, 3, 2, 4, 5, 3), BC_OK);
    p = good;
    p.R_SEI = -1e-3;
    CHECK_EQ_INT(try_model(&p, 3, 2, 4, 5, 3), BC_EVALUE);
    p.R_SEI = 0.0;
    CHECK_EQ_INT(try_model(&p, 3, 2, 4, 5, 3), BC_OK);
    p = good;
    p.U_sref = NAN;
    CHECK_EQ_INT(try_model(&p, 3, 2, 4, 5, 3), BC_EVALUE);
    p = good;
    p.brug = INFINITY;
    CHECK_EQ_INT(try_model(&p, 3, 2, 4, 5, 3), BC_EVALUE);
}

int main(void)
{
    check_params();
    check_layout();
    check_rest_no_sei();
    check_rest_sei();
    check_domain();
    check_bad_input();
    return check_report("test_dfn_model");
}
