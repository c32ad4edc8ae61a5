/*
 * jacobian.c -- analytic iteration matrix dF/dy + cj dF/dy' of the DFN residual (residual.c),
 * written into the CSC pattern of jac_sparse.c.  Row by row it differentiates exactly the
 * discrete equations of residual.c (same symbols); tests/test_dfn.py compares it with finite
 * differences of the C residual on random states, in all three input modes.
 */
#include <math.h>
#include <string.h>

#include "core/compiler.h"
#include "dfn/model/jac_sparse.h"

/* Position of entry (row, col) in the CSC arrays (the pattern contains it by construction). */
static inline sunindextype at(const bc_dfn_csc *csc, int64_t row, int64_t col)
{
    if (col < 0) return -1;   /* a local variable this node does not have */
    for (sunindextype k = csc->colptr[col]; k < csc->colptr[col + 1]; ++k)
        if (csc->rowval[k] == row) return k;
    return -1;
}

static inline void add(const bc_dfn_csc *csc, double *val, int64_t row, int64_t col, double d, int *bad)
{
    sunindextype k = at(csc, row, col);
    if (!isfinite(d)) {  /* a state outside the model's domain (the caller cuts the step) */
        *bad |= 1;
        return;
    }
    if (k < 0) {
        if (d != 0.0) *bad |= 2;
        return;
    }
    val[k] += d;
}

static inline double region_dx(const bc_dfn_model *m, int r)
{
    return r == 0 ? m->dx_n : (r == 1 ? m->dx_s : m->dx_p);
}

static inline double region_eps2(const bc_dfn_model *m, int r)
{
    return r == 0 ? m->p.eps2_n : (r == 1 ? m->p.eps2_s : m->p.eps2_p);
}

/* One entry of dF/dy' (see mass_walk); 0, or 1 if it is not in the pattern. */
static inline int mass_entry(const bc_dfn_csc *csc, int64_t row, double c, double cj, double *val,
                             sunindextype *pos, double *coef, int64_t k)
{
    sunindextype q = at(csc, row, row);
    if (val != NULL && q >= 0) val[q] += cj * c;
    if (pos != NULL) {
        pos[k] = q;
        coef[k] = c;
    }
    return q < 0;
}

/*
 * The residual's dF/dy' (residual.c): a constant diagonal, eps_e on the electrolyte rows and 1 on
 * the shells and the film thickness.  With val: val += cj dF/dy'; with pos/coef: the entries'
 * positions in csc's value order and their coefficients.  Returns the number of entries, or -1 if
 * one is not in the pattern.
 */
static int64_t mass_walk(const bc_dfn_model *m, const bc_dfn_csc *csc, double cj, double *val, sunindextype *pos,
                         double *coef)
{
    int64_t k = 0;
    int bad = 0;
    for (int ix = 0; ix < m->nx; ++ix) {
        int r = bc_dfn_region(m, ix);
        bad |= mass_entry(csc, bc_dfn_i_ce(m, ix), region_eps2(m, r), cj, val, pos, coef, k++);
        if (r == 1) continue;
        int nr = r == 0 ? m->nr_n : m->nr_p;
        for (int i = 0; i < nr; ++i) bad |= mass_entry(csc, bc_dfn_i_cs(m, ix, i), 1.0, cj, val, pos, coef, k++);
        if (r == 0) bad |= mass_entry(csc, bc_dfn_i_delta(m, ix), 1.0, cj, val, pos, coef, k++);
    }
    return bad ? -1 : k;
}

int64_t bc_dfn_mass_diag(const bc_dfn_model *m, const bc_dfn_csc *csc, sunindextype *pos, double *coef)
{
    return mass_walk(m, csc, 0.0, NULL, pos, coef);
}

BC_HOT_CLONES
int bc_dfn_jac_analytic(const bc_dfn_model *m, const bc_dfn_csc *csc, int mode, double value, double cj,
                        const double *y, double *val)
{
    (void)value;
    const bc_dfn_params *p = &m->p;
    const int nx = m->nx;
    const double F = BC_FARADAY, f = m->F_RT, al = p->alpha;
    int bad = 0;
    memset(val, 0, (size_t)csc->nnz * sizeof *val);
    for (int ix = 0; ix < nx; ++ix) {
        int r = bc_dfn_region(m, ix);
        double dx = region_dx(m, r);
        int64_t ice = bc_dfn_i_ce(m, ix), iphi2 = bc_dfn_i_phi2(m, ix);
        double ce = y[ice];
        /* ---- electrolyte rows: faces to the left (ix-1, ix) and right (ix, ix+1) */
        for (int side = -1; side <= 1; side += 2) {
            int jx = ix + side;
            if (jx < 0 || jx >= nx) continue;
            int64_t jce = bc_dfn_i_ce(m, jx), jphi2 = bc_dfn_i_phi2(m, jx);
            /* ionic current and concentration flux of the face, oriented from the lower to the higher index */
            int lo = side > 0 ? ix : jx, hi = side > 0 ? jx : ix;
            int rlo = bc_dfn_region(m, lo), rhi = bc_dfn_region(m, hi);
            double clo = y[bc_dfn_i_ce(m, lo)], chi = y[bc_dfn_i_ce(m, hi)];
            /* the coefficients and ln c_e see the regularised concentration (model.h) */
            double dslo, dshi;
            const double slo = bc_dfn_ce_reg(clo, &dslo), shi = bc_dfn_ce_reg(chi, &dshi);
            double dxlo = region_dx(m, rlo), dxhi = region_dx(m, rhi);
            /* concentration flux (chi - clo) / (h_lo + h_hi), h = 0.5 dx / (D2(c) eps2^b); the row holds
             * -(flux_right - flux_left) / dx, i.e. -side * flux / dx */
            double hlo = m->hd[rlo], hhi = m->hd[rhi], dhlo = 0.0, dhhi = 0.0;
            if (m->tab_de) {
                double dDlo, dDhi, Dlo = bc_dfn_diff_e(m, slo, &dDlo), Dhi = bc_dfn_diff_e(m, shi, &dDhi);
                dDlo *= dslo;
                dDhi *= dshi;
                hlo = 0.5 * dxlo / (Dlo * m->epsb[rlo]);
                hhi = 0.5 * dxhi / (Dhi * m->epsb[rhi]);
                dhlo = -hlo * dDlo / Dlo;
                dhhi = -hhi * dDhi / Dhi;
            }
            double rc = hlo + hhi;
            if (!m->tab_de) {  /* constant D2: d res / d ce = 1/(rc dx), d / d c_neighbour = -1/(rc dx) */
                add(csc, val, ice, ice, 1.0 / (rc * dx), &bad);
                add(csc, val, ice, jce, -1.0 / (rc * dx), &bad);
            } else {
                double flux = (chi - clo) / rc;
                double dflux_lo = -1.0 / rc - flux / rc * dhlo, dflux_hi = 1.0 / rc - flux / rc * dhhi;
                double cs_ = -(side > 0 ? 1.0 : -1.0) / dx;
                add(csc, val, ice, bc_dfn_i_ce(m, lo), cs_ * dflux_lo, &bad);
                add(csc, val, ice, bc_dfn_i_ce(m, hi), cs_ * dflux_hi, &bad);
            }
            double dklo, dkhi;
            double klo = bc_dfn_kappa(m, slo, &dklo) * m->epsb[rlo], khi = bc_dfn_kappa(m, shi, &dkhi) * m->epsb[rhi];
            dklo *= dslo;
            dkhi *= dshi;
            double Re = 0.5 * dxlo / klo + 0.5 * dxhi / khi;
            double num = -(y[bc_dfn_i_phi2(m, hi)] - y[bc_dfn_i_phi2(m, lo)]) + m->gamma_D * (log(shi) - log(slo));
            double dRe_dclo = -0.5 * dxlo / (klo * klo) * dklo * m->epsb[rlo];
            double dRe_dchi = -0.5 * dxhi / (khi * khi) * dkhi * m->epsb[rhi];
            double di_dphilo = 1.0 / Re, di_dphihi = -1.0 / Re;
            double di_dclo = -m->gamma_D * dslo / (slo * Re) - num / (Re * Re) * dRe_dclo;
            double di_dchi = m->gamma_D * dshi / (shi * Re) - num / (Re * Re) * dRe_dchi;
            /* row: (i_right - i_left)/dx * rs: the face is i_right when side > 0 */
            double sgn = (side > 0 ? 1.0 : -1.0) * m->rs_phi2[r] / dx;
            int64_t plo = bc_dfn_i_phi2(m, lo), phi = bc_dfn_i_phi2(m, hi);
            add(csc, val, iphi2, plo, sgn * di_dphilo, &bad);
            add(csc, val, iphi2, phi, sgn * di_dphihi, &bad);
            add(csc, val, iphi2, bc_dfn_i_ce(m, lo), sgn * di_dclo, &bad);
            add(csc, val, iphi2, bc_dfn_i_ce(m, hi), sgn * di_dchi, &bad);
            (void)jphi2;
            (void)ce;
        }
        if (r == 1) continue;

        /* ---- solid phase of an electrode node */
        int64_t iphi1 = bc_dfn_i_phi1(m, ix), iJ = bc_dfn_i_J(m, ix);
        double sig = m->sig[r], rs1 = m->rs_phi1[r];
        int first = (r == 0) ? (ix == 0) : (ix == m->nn + m->ns);
        int last = (r == 0) ? (ix == m->nn - 1) : (ix == nx - 1);
        add(csc, val, ice, iJ, -(1.0 - p->t_plus) / F, &bad);
        add(csc, val, iphi2, iJ, -m->rs_phi2[r], &bad);
        add(csc, val, iphi1, iJ, rs1, &bad);
        if (!last) {  /* cur_right = -sig (phi_{k+1} - phi_k)/dx */
            add(csc, val, iphi1, bc_dfn_i_phi1(m, ix + 1), rs1 * (-sig / dx) / dx, &bad);
            add(csc, val, iphi1, iphi1, rs1 * (sig / dx) / dx, &bad);
        } else if (r == 2) {  /* cur_right = I / A */
            add(csc, val, iphi1, bc_dfn_i_I(m), rs1 / (p->area * dx), &bad);
        }
        if (!first) {  /* cur_left = -sig (phi_k - phi_{k-1})/dx, subtracted */
            add(csc, val, iphi1, iphi1, rs1 * (sig / dx) / dx, &bad);
            add(csc, val, iphi1, bc_dfn_i_phi1(m, ix - 1), rs1 * (-sig / dx) / dx, &bad);
        } else if (r == 0) {  /* cur_left = -sig phi_0 / (dx/2) */
            add(csc, val, iphi1, iphi1, rs1 * (sig / (0.5 * dx)) / dx, &bad);
        }

        /* ---- kinetics: derivatives with respect to (cN, ce, phi1, phi2, J, delta, c_{N-1}) */
        int nr = r == 0 ? m->nr_n : m->nr_p;
        int64_t ics = bc_dfn_i_cs(m, ix, 0), icN = ics + nr - 1;
        double a = r == 0 ? p->a_n : p->a_p, cmax = r == 0 ? p->cmax_n : p->cmax_p;
        double kr = r == 0 ? p->k_n : p->k_p;
        double J = y[iJ], phi1 = y[iphi1], phi2 = y[iphi2];
        /* VM: the shell below the outer one, where the surface is extrapolated (model.h) */
        const int extrap = m->surface == BC_DFN_SURFACE_EXTRAPOLATE && nr > 1;
        enum { VN = 0, VCE, VP1, VP2, VJ, VD, VM, NV };
        int64_t col[NV] = { icN, ice, iphi1, iphi2, iJ, r == 0 ? bc_dfn_i_delta(m, ix) : -1, extrap ? icN - 1 : -1 };
        double d_drop[NV] = { 0 }, d_jsd[NV] = { 0 }, d_j1[NV] = { 0 }, d_cs[NV] = { 0 }, d_eta[NV] = { 0 };
        double drop = 0.0, jsd = 0.0;
        if (r == 0) {
            double delta = y[col[VD]], rfa = m->rsei_a + m->film_a * delta;  /* R_film / a_n */
            drop = J * rfa;
            d_drop[VJ] = rfa;
            d_drop[VD] = J * m->film_a;
            double eta_sd = phi1 - phi2 - p->U_sref - drop;
            jsd = p->i0s > 0.0 ? -p->i0s * a * exp(-0.5 * f * eta_sd) : 0.0;
            double d_etasd[NV] = { 0, 0, 1.0, -1.0, -d_drop[VJ], -d_drop[VD] };
            for (int q = 0; q < NV; ++q) d_jsd[q] = jsd * (-0.5 * f) * d_etasd[q];
        }
        double j1 = J - jsd, g = r == 0 ? m->csg_n : m->csg_p, dg = 0.0;
        if (!extrap && (r == 0 ? m->tab_ds_n : m->tab_ds_p)) g = bc_dfn_surf_gain(m, r == 0 ? 0 : 1, y[icN], &dg);
        double csurf = extrap ? y[icN] + 0.5 * (y[icN] - y[icN - 1]) : y[icN] - j1 * g;
        for (int q = 0; q < NV; ++q) {
            d_j1[q] = (q == VJ ? 1.0 : 0.0) - d_jsd[q];
            if (extrap)
                d_cs[q] = q == VN ? 1.5 : (q == VM ? -0.5 : 0.0);
            else
                d_cs[q] = (q == VN ? 1.0 - j1 * dg : 0.0) - g * d_j1[q];
        }
        double du;
        const double U = bc_dfn_ocp(m, r == 0 ? 0 : 1, csurf / cmax, &du);
        du /= cmax;
        for (int q = 0; q < NV; ++q)
            d_eta[q] = (q == VP1 ? 1.0 : 0.0) - (q == VP2 ? 1.0 : 0.0) - du * d_cs[q] - d_drop[q];
        const double cs_part = csurf * (cmax - csurf);
        if (bc_dfn_i0_band(ce, cs_part, cmax)) {
            const double e_cs = BC_DFN_CS_BAND * cmax * cmax;
            /* near a zero of i0: the row g (2 a i0 sinh(x) - j1), x = al f eta clipped (residual.c) */
            double dsce, dscs;
            const double sce = bc_dfn_smooth_pos(ce, BC_DFN_CE_EPS, &dsce), scs = bc_dfn_smooth_pos(cs_part, e_cs, &dscs);
            const double prod = sce * scs;
            double i0 = 0.0, di0_dprod = 0.0;
            if (prod > 0.0) {
                i0 = kr * pow(prod, al);
                di0_dprod = al * i0 / prod;
            }
            const double gj = r == 0 ? m->jform_n : m->jform_p, eta = phi1 - phi2 - U - drop, x = eta / m->inv_af;
            const double xc = fmin(fmax(x, -BC_DFN_SINH_MAX), BC_DFN_SINH_MAX), S = sinh(xc);
            const double dS = xc == x ? cosh(x) / m->inv_af : 0.0;   /* d sinh(x) / d eta */
            for (int q = 0; q < NV; ++q) {
                if (col[q] < 0) continue;
                double dprod = (q == VCE ? scs * dsce : 0.0) + sce * dscs * (cmax - 2.0 * csurf) * d_cs[q];
                add(csc, val, iJ, col[q], gj * (2.0 * a * (di0_dprod * dprod * S + i0 * dS * d_eta[q]) - d_j1[q]), &bad);
            }
        } else {
            double prod = ce * csurf * (cmax - csurf);
            double i0 = 0.0, di0_dprod = 0.0;
            if (prod > 0.0) {
                i0 = kr * pow(prod, al);
                di0_dprod = al * i0 / prod;
            }
            /* row eta - asinh(u) / (al f), u = j1 / (2 a i0); outside the domain (residual.c) */
            if (!(i0 > 0.0)) {
                bad |= 1;
                continue;
            }
            double u = j1 / (2.0 * a * i0), w = 1.0 / (al * f * sqrt(1.0 + u * u));
            for (int q = 0; q < NV; ++q) {
                if (col[q] < 0) continue;
                double dprod = (q == VCE ? csurf * (cmax - csurf) : 0.0) + ce * (cmax - 2.0 * csurf) * d_cs[q];
                double du_q = (d_j1[q] - u * 2.0 * a * di0_dprod * dprod) / (2.0 * a * i0);
                add(csc, val, iJ, col[q], d_eta[q] - w * du_q, &bad);
            }
        }

        /* ---- shells */
        const double *gin = r == 0 ? m->gin_n : m->gin_p, *gout = r == 0 ? m->gout_n : m->gout_p;
        const double gsurf = r == 0 ? m->gsurf_n : m->gsurf_p;
        const int var_d = (r == 0 ? m->tab_ds_n : m->tab_ds_p) && nr > 1;
        const double *cs = y + ics, icm = 1.0 / cmax, idr = 1.0 / (r == 0 ? m->dr_n : m->dr_p);
        const double *fin = r == 0 ? m->fin_n : m->fin_p, *fout = r == 0 ? m->fout_n : m->fout_p;
        /* a concentration-dependent D: D(c_i / c_max) and dD/dc_i of every shell, once per particle */
        double Ds[BC_DFN_MAXR], dDs[BC_DFN_MAXR];
        for (int i = 0; var_d && i < nr; ++i) {
            Ds[i] = bc_dfn_diff_s(m, r == 0 ? 0 : 1, cs[i] * icm, &dDs[i]);
            dDs[i] *= icm;
        }
        for (int i = 0; i < nr; ++i) {
            /* the shells' constant diffusion entries by their precomputed positions (most of the
             * matrix's entries: a search per entry was half the evaluation) */
            const sunindextype *q3 = csc->q3 + 3 * (ics + i);
            if (q3[1] < 0 || (i > 0 && q3[0] < 0) || (i + 1 < nr && q3[2] < 0)) {
                bad |= 2;  /* not in the pattern: a bug */
                continue;
            }
            if (var_d) {
                /* face flux q = 0.5 (D_i + D_{i+1}) (c_{i+1} - c_i) / dr: the row is
                 * dc_i/dt - fout_i q_out + fin_i q_in */
                if (i > 0) {
                    double dc = cs[i] - cs[i - 1], a0 = fin[i] * idr, Df = 0.5 * (Ds[i - 1] + Ds[i]);
                    val[q3[1]] += a0 * (Df + 0.5 * dDs[i] * dc);
                    val[q3[0]] += a0 * (-Df + 0.5 * dDs[i - 1] * dc);
                }
                if (i + 1 < nr) {
                    double dc = cs[i + 1] - cs[i], a1 = fout[i] * idr, Df = 0.5 * (Ds[i] + Ds[i + 1]);
                    val[q3[2]] -= a1 * (Df + 0.5 * dDs[i + 1] * dc);
                    val[q3[1]] -= a1 * (-Df + 0.5 * dDs[i] * dc);
                }
            } else {
                if (i > 0) {
                    val[q3[1]] += gin[i];
                    val[q3[0]] -= gin[i];
                }
                if (i + 1 < nr) {
                    val[q3[2]] -= gout[i];
                    val[q3[1]] += gout[i];
                }
            }
            if (i + 1 == nr) {  /* out = -gsurf j1, subtracted */
                for (int q = 0; q < NV; ++q)
                    if (col[q] >= 0 && d_j1[q] != 0.0) add(csc, val, ics + i, col[q], gsurf * d_j1[q], &bad);
            }
        }
        if (r == 0) {
            int64_t id = col[VD];
            double c = p->M_P / (p->a_n * p->rho_P * F);
            for (int q = 0; q < NV; ++q)
                if (col[q] >= 0 && d_jsd[q] != 0.0) add(csc, val, id, col[q], c * d_jsd[q], &bad);
        }
    }
    /* ---- input row */
    int64_t iI = bc_dfn_i_I(m), ilast = bc_dfn_i_phi1(m, nx - 1);
    double dV_dI = -(0.5 * m->dx_p) / (p->area * m->sig[2]);
    double I = y[iI], V = bc_dfn_voltage(m, y);
    switch (mode) {
    case BC_DFN_VOLTAGE:
        add(csc, val, iI, ilast, 1.0, &bad);
        add(csc, val, iI, iI, dV_dI, &bad);
        break;
    case BC_DFN_POWER:
        add(csc, val, iI, ilast, I, &bad);
        add(csc, val, iI, iI, V + I * dV_dI, &bad);
        break;
    default: add(csc, val, iI, iI, 1.0, &bad); break;
    }
    if (cj != 0.0 && mass_walk(m, csc, cj, val, NULL, NULL) < 0) bad |= 2;
    return (bad & 2) ? 2 : bad;
}
