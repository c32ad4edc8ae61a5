/*
 * kinetics.h -- the intercalation and side-reaction kinetics at one electrode node (2.17, 2.18, 2.25),
 * for residual.c: the surface concentration (DFNOptions.surface), the exchange current and the row,
 * in its overpotential form or, near a zero of i0, its current form (residual.c's header, model.h).
 */
#ifndef BC_DFN_KINETICS_H
#define BC_DFN_KINETICS_H

#include <math.h>

#include "dfn/model/model.h"

/* asinh(x): libm's below |x| = 0.5 (log1p-based; log(x + sqrt(x^2 + 1)) cancels there), the
 * logarithm itself above, where it is within a few ulp and about 3x cheaper than libm's asinh
 * (which is ~6 % of a 1C discharge, one call per electrode node and residual). */
static inline double asinh_fast(double x)
{
    double ax = fabs(x), r;
    if (ax < 0.5) return asinh(x);
    r = ax < 1e150 ? log(ax + sqrt(ax * ax + 1.0)) : log(ax) + 0.69314718055994530942;
    return x < 0.0 ? -r : r;
}

/* Anode kinetics at one node: side-reaction current and intercalation residual. */
typedef struct {
    double jsd, j1, csurf, eta, eta_sd, res;  /* res = eta - eta_BV(J_1) [V] */
    int outside;  /* c1s not in (0, c1max) outside the bands (model.h): no exchange current defined */
} bc_dfn_kin;

/* Surface concentration of a particle whose shells are cs[0 .. nr-1], at intercalation flux j1 (model.h). */
static inline double surface_conc(const bc_dfn_model *m, int electrode, const double *cs, int nr, double j1)
{
    const double cs_last = cs[nr - 1];
    if (m->surface == BC_DFN_SURFACE_EXTRAPOLATE) return cs_last + 0.5 * (cs_last - cs[nr - 2]);
    const int tab = electrode == 0 ? m->tab_ds_n : m->tab_ds_p;
    return cs_last - j1 * (tab ? bc_dfn_surf_gain(m, electrode, cs_last, NULL) : (electrode == 0 ? m->csg_n : m->csg_p));
}

static inline bc_dfn_kin kinetics(const bc_dfn_model *m, int electrode, const double *cs, int nr, double ce, double phi1,
                                  double phi2, double J, double delta)
{
    const bc_dfn_params *p = &m->p;
    bc_dfn_kin k;
    double a, cmax, kr;
    if (electrode == 0) {
        a = p->a_n; cmax = p->cmax_n; kr = p->k_n;
        double drop = J * (m->rsei_a + m->film_a * delta);
        k.eta_sd = phi1 - phi2 - p->U_sref - drop;
        k.jsd = p->i0s > 0.0 ? -p->i0s * a * exp(-0.5 * m->F_RT * k.eta_sd) : 0.0;
        k.j1 = J - k.jsd;
        k.csurf = surface_conc(m, 0, cs, nr, k.j1);
        k.eta = phi1 - phi2 - bc_dfn_ocp(m, 0, k.csurf * m->inv_cmax_n, NULL) - drop;
    } else {
        a = p->a_p; cmax = p->cmax_p; kr = p->k_p;
        k.eta_sd = 0.0;
        k.jsd = 0.0;
        k.j1 = J;
        k.csurf = surface_conc(m, 1, cs, nr, k.j1);
        k.eta = phi1 - phi2 - bc_dfn_ocp(m, 1, k.csurf * m->inv_cmax_p, NULL);
    }
    const double cs_part = k.csurf * (cmax - k.csurf);
    if (bc_dfn_i0_band(ce, cs_part, cmax)) {
        /* near a zero of i0 (model.h): 2.17 as it stands, J_1 = 2 a i0 sinh(alpha f eta), scaled to
         * volts, which stays regular as i0 goes to 0 */
        const double prod = bc_dfn_smooth_pos(ce, BC_DFN_CE_EPS, NULL) *
                            bc_dfn_smooth_pos(cs_part, BC_DFN_CS_BAND * cmax * cmax, NULL);
        const double i0 = prod > 0.0 ? kr * (p->alpha == 0.5 ? sqrt(prod) : pow(prod, p->alpha)) : 0.0;
        const double x = fmin(fmax(k.eta / m->inv_af, -BC_DFN_SINH_MAX), BC_DFN_SINH_MAX);
        k.outside = !isfinite(k.eta);
        k.res = k.outside ? NAN : (2.0 * a * i0 * sinh(x) - k.j1) * (electrode == 0 ? m->jform_n : m->jform_p);
        return k;
    }
    double prod = ce * k.csurf * (cmax - k.csurf);
    /* 2.17 solved for the overpotential (see the header); a surface beyond empty or full (only a
     * Newton iterate gets there) is outside the model's domain: res is NaN and the caller cuts the
     * step */
    k.outside = !(prod > 0.0);
    double i0 = k.outside ? 0.0 : kr * (p->alpha == 0.5 ? sqrt(prod) : pow(prod, p->alpha));
    k.res = k.outside ? NAN : k.eta - asinh_fast(k.j1 / (2.0 * a * i0)) * m->inv_af;
    return k;
}

#endif /* BC_DFN_KINETICS_H */
