/*
 * ocp.c -- the material curves: the built-in closed forms the thesis does not publish (Fig. D.4 is
 * only a picture), their derivatives, and the reading of tabulated curves (curve.h) into a model.
 *
 * Graphite:  U_n(x) = 0.7222 + 0.1387 x + 0.029 x^0.5 - 0.0172/x + 0.0019/x^1.5
 *                     + 0.2808 exp(0.9 - 15 x) - 0.7984 exp(0.4465 x - 0.4108)
 *            Ramadass et al., J. Electrochem. Soc. 151 (2004) A196 -- the curve Table D.1 names for the
 *            SEI maps (also PyBaMM's graphite_ocp_Ramadass2004).  Decreasing on (0, 1] (needed by
 *            Proposition 1); x is clamped to [1e-6, 1] because the curve is singular at 0.
 * LiFePO4:   U_p(y) = 3.4077 - 0.020269 y + 0.5 exp(-150 y) - 0.9 exp(-30 (1 - y))
 *            Afshar et al., Sci. Rep. 7 (2017) 2066 (PyBaMM's LFP_ocp_Afshar2017, used in its
 *            Prada2013 A123 set): the flat 3.4 V plateau of LiFePO4 with steep ends.
 * Electrolyte conductivity (LiPF6 in EC:DMC-type solvent), Valoen and Reimers, J. Electrochem. Soc.
 *            152 (2005) A882, eq. 17 written for c in mol/m^3 (as in Moura's fastDFN electrolyteCond):
 *            kappa = 1e-4 c [(-10.5 + 0.668e-3 c + 0.494e-6 c^2) + (0.074 - 1.78e-5 c - 8.86e-10 c^2) T
 *                            + (-6.96e-5 + 2.8e-8 c) T^2]^2   [S/m]
 */
#include <math.h>
#include <stdint.h>

#include "dfn/model/model.h"

double bc_ocp_neg(double x)
{
    if (x < 1e-6) x = 1e-6;
    if (x > 1.0) x = 1.0;
    double sx = sqrt(x);
    return 0.7222 + 0.1387 * x + 0.029 * sx - 0.0172 / x + 0.0019 / (x * sx) + 0.2808 * exp(0.9 - 15.0 * x)
           - 0.7984 * exp(0.4465 * x - 0.4108);
}

double bc_ocp_pos(double y)
{
    /* for y > 0.26 the exp(-150 y) term is below 6e-18, under half an ulp of the sum (~2e-16):
     * adding it cannot change the result, so it is skipped (bit-identical; one exp per call) */
    double lo = y > 0.26 ? 0.0 : 0.5 * exp(-150.0 * y);
    return 3.4077 - 0.020269 * y + lo - 0.9 * exp(-30.0 * (1.0 - y));
}

double bc_kappa_e(double c, double T)
{
    double s = (-10.5 + 0.668e-3 * c + 0.494e-6 * c * c) + (0.074 - 1.78e-5 * c - 8.86e-10 * c * c) * T
               + (-6.96e-5 + 2.8e-8 * c) * T * T;
    return 1e-4 * c * s * s;
}

/* Derivatives of the material curves of ocp.c (zero where ocp.c clamps). */
double bc_docp_neg(double x)
{
    if (x < 1e-6 || x > 1.0) return 0.0;
    double sx = sqrt(x);
    return 0.1387 + 0.0145 / sx + 0.0172 / (x * x) - 0.00285 / (x * x * sx) - 4.212 * exp(0.9 - 15.0 * x)
           - 0.7984 * 0.4465 * exp(0.4465 * x - 0.4108);
}

double bc_docp_pos(double y)
{
    return -0.020269 - 75.0 * exp(-150.0 * y) - 27.0 * exp(-30.0 * (1.0 - y));
}

double bc_dkappa_e(double c, double T)
{
    double s = (-10.5 + 0.668e-3 * c + 0.494e-6 * c * c) + (0.074 - 1.78e-5 * c - 8.86e-10 * c * c) * T
               + (-6.96e-5 + 2.8e-8 * c) * T * T;
    double ds = (0.668e-3 + 0.988e-6 * c) + (-1.78e-5 - 1.772e-9 * c) * T + 2.8e-8 * T * T;
    return 1e-4 * (s * s + 2.0 * c * s * ds);
}

double bc_dfn_ocv(const bc_dfn_model *m, double soc)
{
    const double tn = m->p.theta_n0 + soc * (m->p.theta_n100 - m->p.theta_n0);
    const double tp = m->p.theta_p0 + soc * (m->p.theta_p100 - m->p.theta_p0);
    return bc_dfn_ocp(m, 1, tp, NULL) - bc_dfn_ocp(m, 0, tn, NULL);
}

#define BC_DFN_CURVE_NAME(id, name) name,
const char *const bc_dfn_curve_names[BC_DFN_NCURVE] = { BC_DFN_CURVES(BC_DFN_CURVE_NAME) };
#undef BC_DFN_CURVE_NAME

/* Read the curve tail (model.h) into m->cv. */
int bc_dfn_read_curves(bc_dfn_model *m, const double *tail, int64_t len, bc_err *err)
{
    int64_t at = 0;
    for (int s = 0; s < BC_DFN_NCURVE; ++s) {
        const char *name = bc_dfn_curve_names[s];
        if (tail == NULL || len == 0) break;
        if (at + 4 > len) return bc_fail(err, BC_EVALUE, "params: the curve data ends before %s's header", name);
        double nd = tail[at], kd = tail[at + 1], scale = tail[at + 2], ex = tail[at + 3];
        if (!(nd >= 0.0 && nd <= BC_CURVE_MAXN && nd == (double)(int)nd))
            return bc_fail(err, BC_EVALUE, "%s: the point count must be 0 or 2 .. %d, got %g", name, BC_CURVE_MAXN, nd);
        int n = (int)nd;
        at += 4;
        if (n == 0) continue;
        if (!(kd == BC_CURVE_PCHIP || kd == BC_CURVE_LINEAR || kd == BC_CURVE_HERMITE))
            return bc_fail(err, BC_EVALUE, "%s: unknown interpolation code %g", name, kd);
        if (!(ex == 0.0 || ex == 1.0))
            return bc_fail(err, BC_EVALUE, "%s: the extrapolation code must be 0 (linear) or 1 (constant), got %g", name, ex);
        int cols = kd == BC_CURVE_HERMITE ? 3 : 2;  /* x, y (and dy/dx) */
        if (at + cols * (int64_t)n > len)
            return bc_fail(err, BC_EVALUE, "%s: the curve data ends inside its table (%d points announced)", name, n);
        if (bc_curve_init(&m->cv[s], (int)kd, n, tail + at, tail + at + n, cols == 3 ? tail + at + 2 * n : NULL, scale,
                          ex == 1.0, name, err) != BC_OK)
            return BC_EVALUE;
        at += cols * (int64_t)n;
    }
    if (tail != NULL && len != 0 && at != len)
        return bc_fail(err, BC_EVALUE, "params: %lld values after the curves' tables (expected %d slots)",
                       (long long)(len - at), BC_DFN_NCURVE);
    for (int s = 0; s < BC_DFN_NCURVE; ++s)  /* positive properties stay positive on their tables */
        if (s != BC_DFN_CV_OCP_NEG && s != BC_DFN_CV_OCP_POS && m->cv[s].kind != BC_CURVE_NONE)
            for (int k = 0; k < m->cv[s].n; ++k)
                if (!(m->cv[s].y[k] > 0.0))
                    return bc_fail(err, BC_EVALUE, "%s: must be positive at every node (point %d is %g)",
                                   bc_dfn_curve_names[s], k, m->cv[s].y[k]);
    return BC_OK;
}
