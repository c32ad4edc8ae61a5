/*
 * residual.c -- DAE residual of the Doyle-Fuller-Newman cell with anode SEI film growth
 * (Moura 2011, eqs. 2.1-2.18 and 2.22-2.27, with the typos fixed as noted).
 *
 * Unknowns (x in [0, L], L = L_n + L_s + L_p; j in {n, p}; SI units; I > 0 discharges):
 *   c1_j(x, r, t)  solid concentration            -- differential
 *   c2(x, t)       electrolyte concentration      -- differential
 *   delta(x, t)    anode film thickness           -- differential
 *   phi1_j(x, t)   solid potential                -- algebraic
 *   phi2(x, t)     electrolyte potential          -- algebraic
 *   J_j(x, t)      total volumetric reaction current [A/m^3] (anode: J_n = J_1 + J_sd, 2.27) -- algebraic
 *   I(t)           cell current [A]               -- algebraic
 *
 * Equations
 *   (2.1)  dc1/dt = D1/r^2 d/dr(r^2 dc1/dr),  dc1/dr(0) = 0,  D1 dc1/dr(R) = -J_1/(a_geo F)
 *          (2.4 is a radial derivative; the thesis prints d/dx.  Only the intercalation part J_1
 *          enters the particle; in the cathode J_1 = J_p.)  a_geo = 3 eps1 / R: Table 2.1's a_j
 *          equal 3 eps1/R only to 1e-5 (anode) and 5e-5 (cathode), and the particle balance must use
 *          the geometric value for eps1 * mean(c1) to change by exactly -J_1/F (lithium conserved
 *          by construction); the kinetics (2.17, 2.25) use Table 2.1's a_j.
 *   (2.2)  eps2 dc2/dt = d/dx(D2eff dc2/dx) + (1 - t+) J / F,   D2eff = D2 eps2^b,  zero flux at 0, L
 *   (2.8)  d/dx(sigma_eff dphi1/dx) = J,  sigma_eff = sigma eps1^b (Bruggeman in both phases, as PyBaMM)
 *          phi1(0) = 0 (reference), -sigma_eff dphi1/dx = 0 at the separator faces,
 *          -sigma_eff dphi1/dx (L) = I / A
 *   (2.9)  standard DFN form (the thesis's sign/term is garbled):
 *          i2 = -kappa_eff dphi2/dx + kappa_eff gamma dln c2/dx,  di2/dx = J,
 *          kappa_eff = kappa(c2, T) eps2^b,  gamma = 2 R T (1 - t+)/F (thermodynamic factor 1),
 *          i2 = 0 at x = 0 and x = L
 *   (2.17) J_1 = a i0 [exp(alpha F eta / RT) - exp(-alpha F eta / RT)] = 2 a i0 sinh(alpha F eta / RT)
 *          (standard Butler-Volmer with alpha_a = alpha_c = alpha; the thesis drops the factor 2),
 *          i0 = k (c2 c1s (c1max - c1s))^alpha.  The row is written solved for the overpotential,
 *          eta - RT/(alpha F) asinh(J_1 / (2 a i0)) = 0 [V]: the same equation, but Newton's
 *          linearisation of sinh overshoots after a current step (a 1C step on a rested full cell
 *          diverged and needed input continuation; in this form it converges directly, with fewer
 *          matrices over a whole discharge: benchmarks/README.md).  That form is singular where i0
 *          goes to 0, so near a zero of i0 (c2 below 2 BC_DFN_CE_EPS, c1s (c1max - c1s) below
 *          2 BC_DFN_CS_BAND c1max^2: a depleted electrolyte, a surface filling up at high rate) the
 *          factors enter through bc_dfn_smooth_pos and the row is written as it stands,
 *          (2 a i0 sinh(alpha F eta / RT) - J_1) / (alpha F/RT J_1C) [V] (model.h).
 *          Elsewhere a state with c1s outside (0, c1max) is outside the model's domain (status 1).
 *   (2.18) eta_n = phi1 - phi2 - U_n(c1s/c1max) - J_n R_film / a_n,   eta_p = phi1 - phi2 - U_p(c1s/c1max)
 *   (2.23) R_film = R_SEI + delta / kappa_P
 *   (2.24) d delta/dt = -M_P J_sd / (a_n rho_P F)
 *   (2.25) J_sd = -i0s a_n exp(-0.5 F eta_sd / RT)
 *   (2.26) eta_sd = phi1 - phi2 - U_sref - J_n R_film / a_n
 *   (2.27) J_n = J_1 + J_sd
 *   input  CURRENT: I = value;  VOLTAGE: V = value;  POWER: V I = value,
 *          V = phi1(L) - phi1(0) = phi1[last] - (I/A) (dx_p/2) / sigma_eff_p
 *
 * Discretisation (conservative finite volumes)
 *   x: nn, ns, np uniform cells per region; unknowns at cell centres; face fluxes with the
 *      harmonic mean of the two half-cell conductances (exact flux continuity at the region
 *      interfaces, 2.6-2.7 and 2.15-2.16); phi1(0) = 0 through the half cell next to x = 0.
 *   r: nr uniform shells per particle; unknowns are shell averages; face fluxes
 *      D (c_{i+1} - c_i)/dr on the face areas; the outer face carries -J_1/(aF).  Surface
 *      concentration c1s = c_{nr-1} - J_1 dr / (2 a F D1) (half-shell extrapolation), or with
 *      DFNOptions.surface = "extrapolate" PyBaMM's c_{nr-1} + (c_{nr-1} - c_{nr-2}) / 2 (model.h).
 *   Residual rows: d/dt terms minus fluxes per unit volume (mol/m^3/s); kinetic rows
 *   eta - eta_BV(J_1) (V); film row (m/s); input row.  The current balances (A/m^3) are multiplied by
 *   dx^2/sigma_eff (solid) and dx^2/kappa_eff(ce0) (electrolyte), i.e. written in volts: with
 *   sigma = 100 S/m their raw rows are ~1e12 times larger than the kinetic rows, and the band LU's
 *   partial pivoting then loses the Newton corrections (4000 convergence failures per 1C discharge
 *   unscaled, none scaled).
 *
 * Layout: see dfn/model/model.h (node-major, x from 0 to L, I last).
 */
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "core/compiler.h"
#include "dfn/model/model.h"
#include "dfn/model/kinetics.h"

#define BC_DFN_NAME(name) #name,
static const char *const bc_dfn_names[] = { BC_DFN_PARAMS(BC_DFN_NAME) };
#undef BC_DFN_NAME

#define BC_DFN_MODE_NAME(id, name) name,
const char *const bc_dfn_mode_names[BC_DFN_NMODE] = { BC_DFN_MODES(BC_DFN_MODE_NAME) };
const char *const bc_dfn_surface_names[BC_DFN_NSURFACE] = { BC_DFN_SURFACES(BC_DFN_MODE_NAME) };
#undef BC_DFN_MODE_NAME

int bc_dfn_param_count(void) { return (int)(sizeof bc_dfn_names / sizeof bc_dfn_names[0]); }

const char *bc_dfn_param_name(int k)
{
    return (k >= 0 && k < bc_dfn_param_count()) ? bc_dfn_names[k] : NULL;
}

void bc_dfn_params_unpack(const double *packed, bc_dfn_params *p)
{
    int k = 0;
#define BC_DFN_UNPACK(name) p->name = packed[k++];
    BC_DFN_PARAMS(BC_DFN_UNPACK)
#undef BC_DFN_UNPACK
}

static void shells(int nr, double R, double *fin, double *fout, double *w)
{
    double dr = R / nr, R3 = R * R * R;
    for (int i = 0; i < nr; ++i) {
        double ri = i * dr, ro = (i + 1) * dr;
        w[i] = (ro * ro * ro - ri * ri * ri) / R3;
        fin[i] = 3.0 * ri * ri / (R3 * w[i]);
        fout[i] = 3.0 * ro * ro / (R3 * w[i]);
    }
}

static inline double region_dx(const bc_dfn_model *m, int r)
{
    return r == 0 ? m->dx_n : (r == 1 ? m->dx_s : m->dx_p);
}

static inline double region_eps2(const bc_dfn_model *m, int r)
{
    return r == 0 ? m->p.eps2_n : (r == 1 ? m->p.eps2_s : m->p.eps2_p);
}

static inline double sigma_eff(const bc_dfn_model *m, int r)
{
    return r == 0 ? m->p.sigma_n * pow(m->p.eps1_n, m->p.brug) : m->p.sigma_p * pow(m->p.eps1_p, m->p.brug);
}

/* 1C-like current [A]: the anode's capacity over one hour (the scale of currents and J) */
static double current_1c(const bc_dfn_params *p)
{
    return p->eps1_n * p->L_n * p->area * p->cmax_n * BC_FARADAY / 3600.0;
}

int bc_dfn_model_init(bc_dfn_model *m, const bc_dfn_params *p, int nn, int ns, int np, int nr_n, int nr_p,
                      bc_err *err)
{
    return bc_dfn_model_init_curves(m, p, NULL, 0, nn, ns, np, nr_n, nr_p, err);
}

int bc_dfn_model_init_curves(bc_dfn_model *m, const bc_dfn_params *p, const double *tail, int64_t tail_len, int nn,
                             int ns, int np, int nr_n, int nr_p, bc_err *err)
{
    memset(m, 0, offsetof(bc_dfn_model, cv));
    for (int s = 0; s < BC_DFN_NCURVE; ++s) m->cv[s].kind = BC_CURVE_NONE, m->cv[s].n = 0;
    if (nn < 1 || ns < 1 || np < 1) return bc_fail(err, BC_EVALUE, "mesh: need at least one cell per region");
    if (nn > BC_DFN_MAXX || ns > BC_DFN_MAXX || np > BC_DFN_MAXX)
        return bc_fail(err, BC_EVALUE, "mesh: at most %d cells per region", BC_DFN_MAXX);
    if (nr_n < 1 || nr_p < 1 || nr_n > BC_DFN_MAXR || nr_p > BC_DFN_MAXR)
        return bc_fail(err, BC_EVALUE, "mesh: shells per particle must be in [1, %d]", BC_DFN_MAXR);
    const struct { const char *name; double v; } pos[] = {
        { "L_n", p->L_n }, { "L_s", p->L_s }, { "L_p", p->L_p }, { "R_n", p->R_n }, { "R_p", p->R_p },
        { "cmax_n", p->cmax_n }, { "cmax_p", p->cmax_p }, { "D1_n", p->D1_n }, { "D1_p", p->D1_p }, { "D2", p->D2 },
        { "eps1_n", p->eps1_n }, { "eps1_p", p->eps1_p }, { "eps2_n", p->eps2_n }, { "eps2_s", p->eps2_s },
        { "eps2_p", p->eps2_p }, { "sigma_n", p->sigma_n }, { "sigma_p", p->sigma_p }, { "area", p->area },
        { "a_n", p->a_n }, { "a_p", p->a_p }, { "alpha", p->alpha }, { "k_n", p->k_n }, { "k_p", p->k_p },
        { "T", p->T }, { "ce0", p->ce0 }, { "M_P", p->M_P }, { "rho_P", p->rho_P }, { "kappa_P", p->kappa_P } };
    for (size_t k = 0; k < sizeof pos / sizeof pos[0]; ++k)
        if (!(pos[k].v > 0.0) || !isfinite(pos[k].v))
            return bc_fail(err, BC_EVALUE, "params: %s must be positive and finite, got %g", pos[k].name, pos[k].v);
    if (!(p->t_plus >= 0.0 && p->t_plus < 1.0))
        return bc_fail(err, BC_EVALUE, "params: t_plus must be in [0, 1), got %g", p->t_plus);
    if (!(p->i0s >= 0.0) || !(p->R_SEI >= 0.0) || !isfinite(p->U_sref) || !isfinite(p->brug))
        return bc_fail(err, BC_EVALUE, "params: i0s and R_SEI must be >= 0, U_sref and brug finite");
    if (bc_dfn_read_curves(m, tail, tail_len, err) != BC_OK) return BC_EVALUE;
    m->tab_de = m->cv[BC_DFN_CV_DIFF_E].kind != BC_CURVE_NONE;
    m->tab_ds_n = m->cv[BC_DFN_CV_DIFF_NEG].kind != BC_CURVE_NONE;
    m->tab_ds_p = m->cv[BC_DFN_CV_DIFF_POS].kind != BC_CURVE_NONE;
    m->p = *p;
    m->nn = nn;
    m->ns = ns;
    m->np = np;
    m->nr_n = nr_n;
    m->nr_p = nr_p;
    m->nx = nn + ns + np;
    m->bn = nr_n + 5;
    m->bp = nr_p + 4;
    m->n = (int64_t)nn * m->bn + 2 * (int64_t)ns + (int64_t)np * m->bp + 1;
    m->dx_n = p->L_n / nn;
    m->dx_s = p->L_s / ns;
    m->dx_p = p->L_p / np;
    m->dr_n = p->R_n / nr_n;
    m->dr_p = p->R_p / nr_p;
    shells(nr_n, p->R_n, m->fin_n, m->fout_n, m->w_n);
    shells(nr_p, p->R_p, m->fin_p, m->fout_p, m->w_p);
    m->ageo_n = 3.0 * p->eps1_n / p->R_n;
    m->ageo_p = 3.0 * p->eps1_p / p->R_p;
    m->F_RT = BC_FARADAY / (BC_RGAS * p->T);
    m->gamma_D = 2.0 * (1.0 - p->t_plus) / m->F_RT;
    for (int i = 0; i < nr_n; ++i) {
        m->gin_n[i] = m->fin_n[i] * p->D1_n / m->dr_n;
        m->gout_n[i] = m->fout_n[i] * p->D1_n / m->dr_n;
    }
    for (int i = 0; i < nr_p; ++i) {
        m->gin_p[i] = m->fin_p[i] * p->D1_p / m->dr_p;
        m->gout_p[i] = m->fout_p[i] * p->D1_p / m->dr_p;
    }
    m->gsurf_n = m->fout_n[nr_n - 1] / (m->ageo_n * BC_FARADAY);
    m->gsurf_p = m->fout_p[nr_p - 1] / (m->ageo_p * BC_FARADAY);
    m->csg_n = m->dr_n / (2.0 * m->ageo_n * BC_FARADAY * p->D1_n);
    m->csg_p = m->dr_p / (2.0 * m->ageo_p * BC_FARADAY * p->D1_p);
    m->inv_cmax_n = 1.0 / p->cmax_n;
    m->inv_cmax_p = 1.0 / p->cmax_p;
    m->inv_af = 1.0 / (p->alpha * m->F_RT);
    m->jform_n = m->inv_af * p->area * p->L_n / current_1c(p);   /* 1 / (alpha f J_1C), J_1C as in the scales */
    m->jform_p = m->inv_af * p->area * p->L_p / current_1c(p);
    m->rsei_a = p->R_SEI / p->a_n;
    m->film_a = 1.0 / (p->kappa_P * p->a_n);
    for (int r = 0; r < 3; ++r) {
        double dx = region_dx(m, r), k0 = bc_dfn_kappa(m, p->ce0, NULL) * pow(region_eps2(m, r), p->brug);
        m->rs_phi2[r] = dx * dx / k0;
        m->rs_phi1[r] = r == 1 ? 0.0 : dx * dx / sigma_eff(m, r);
        m->epsb[r] = pow(region_eps2(m, r), p->brug);
        m->deff[r] = p->D2 * m->epsb[r];
        m->sig[r] = r == 1 ? 0.0 : sigma_eff(m, r);
        m->hd[r] = 0.5 * dx / m->deff[r];
        m->inv_dx[r] = 1.0 / dx;
    }
    return BC_OK;
}

double bc_dfn_voltage(const bc_dfn_model *m, const double *y)
{
    double I = y[bc_dfn_i_I(m)];
    return y[bc_dfn_i_phi1(m, m->nx - 1)] - (I / m->p.area) * (0.5 * m->dx_p) / m->sig[2];
}

/* y'_i: given (yp), or c0 y_i + hs_i (the BDF's Newton iterate: the vector is never formed). */
BC_INLINE double ydot(const double *y, const double *yp, double c0, const double *hs, const int fromh, int64_t i)
{
    return fromh ? c0 * y[i] + hs[i] : yp[i];
}

/* One particle's shells with a concentration-dependent diffusivity: face diffusivity the mean of
 * the two shells' D(c / c_max) (PyBaMM's arithmetic node-to-edge mean), the shells' geometric
 * factors f / dr as in the constant case. */
static void shells_variable(const bc_dfn_model *m, int electrode, int nr, const double *c, const double *cp, double c0,
                            const double *hp, int fromh, double j1, double *rc)
{
    const double *fi = electrode == 0 ? m->fin_n : m->fin_p, *fo = electrode == 0 ? m->fout_n : m->fout_p;
    const double idr = 1.0 / (electrode == 0 ? m->dr_n : m->dr_p), icm = electrode == 0 ? m->inv_cmax_n : m->inv_cmax_p;
    const double gsurf = electrode == 0 ? m->gsurf_n : m->gsurf_p;
    double d_here = bc_dfn_diff_s(m, electrode, c[0] * icm, NULL), in = 0.0;
    for (int i = 0; i < nr; ++i) {
        double out;
        if (i + 1 < nr) {  /* q: D_face dc/dr on the face between shells i and i + 1 */
            double d_next = bc_dfn_diff_s(m, electrode, c[i + 1] * icm, NULL);
            double q = 0.5 * (d_here + d_next) * (c[i + 1] - c[i]) * idr;
            out = fo[i] * q;
            rc[i] = ydot(c, cp, c0, hp, fromh, i) - (out - in);
            in = fi[i + 1] * q;
            d_here = d_next;
        } else {
            out = -gsurf * j1;
            rc[i] = ydot(c, cp, c0, hp, fromh, i) - (out - in);
        }
    }
}

BC_INLINE int residual_body(const bc_dfn_model *m, const double *y, const double *yp, double c0, const double *hs,
                            const int fromh, int mode, double value, double *res)
{
    int bad = 0;
    const bc_dfn_params *p = &m->p;
    const int nx = m->nx;
    const double *epsb = m->epsb, *sig = m->sig;
    double I = y[bc_dfn_i_I(m)];
    /* kappa_eff and ln(ce) of the current node, carried to the next face */
    /* half-cell ionic resistance 0.5 dx / kappa_eff and ln(ce) of the current node, carried to the
     * next face (one division per node) */
    const double ce_0 = bc_dfn_ce_reg(y[bc_dfn_i_ce(m, 0)], NULL);
    double hk_here = 0.5 * m->dx_n / (bc_dfn_kappa(m, ce_0, NULL) * epsb[0]);
    double ln_here = log(ce_0);
    /* half-cell diffusion resistance of the current node (a concentration-dependent D2 only) */
    double hd_here = m->tab_de ? 0.5 * m->dx_n / (bc_dfn_diff_e(m, ce_0, NULL) * epsb[0]) : 0.0;
    const double a_t = (1.0 - p->t_plus) / BC_FARADAY, c_film = p->M_P / (p->a_n * p->rho_P * BC_FARADAY);

    /* Left-face fluxes carried from one node to the next (zero at x = 0). */
    double flux_c_left = 0.0, cur_e_left = 0.0;
    double cur_s_left = 0.0;
    for (int ix = 0; ix < nx; ++ix) {
        int r = bc_dfn_region(m, ix);
        const double idx = m->inv_dx[r];
        int64_t ice = bc_dfn_i_ce(m, ix), iphi2 = bc_dfn_i_phi2(m, ix);
        double ce = y[ice], phi2 = y[iphi2];
        if (!isfinite(ce)) bad = 1;
        double flux_c_right = 0.0, cur_e_right = 0.0;
        if (ix + 1 < nx) {
            int r2 = bc_dfn_region(m, ix + 1);
            double ce2 = y[bc_dfn_i_ce(m, ix + 1)], phi22 = y[bc_dfn_i_phi2(m, ix + 1)];
            const double ce2_reg = bc_dfn_ce_reg(ce2, NULL);
            double resist_c;
            if (m->tab_de) {
                double hd_next = 0.5 * region_dx(m, r2) / (bc_dfn_diff_e(m, ce2_reg, NULL) * epsb[r2]);
                resist_c = hd_here + hd_next;
                hd_here = hd_next;
            } else {
                resist_c = m->hd[r] + m->hd[r2];
            }
            flux_c_right = (ce2 - ce) / resist_c;
            double hk_next = 0.5 * region_dx(m, r2) / (bc_dfn_kappa(m, ce2_reg, NULL) * epsb[r2]), ln_next = log(ce2_reg);
            double resist_e = hk_here + hk_next;
            cur_e_right = (-(phi22 - phi2) + m->gamma_D * (ln_next - ln_here)) / resist_e;
            hk_here = hk_next;
            ln_here = ln_next;
        }
        double J = (r == 1) ? 0.0 : y[bc_dfn_i_J(m, ix)];
        res[ice] = region_eps2(m, r) * ydot(y, yp, c0, hs, fromh, ice) - (flux_c_right - flux_c_left) * idx - a_t * J;
        res[iphi2] = ((cur_e_right - cur_e_left) * idx - J) * m->rs_phi2[r];
        flux_c_left = flux_c_right;
        cur_e_left = cur_e_right;

        if (r == 1) continue;
        /* solid phase of an electrode node */
        int64_t iphi1 = bc_dfn_i_phi1(m, ix), iJ = bc_dfn_i_J(m, ix);
        double phi1 = y[iphi1];
        int first = (r == 0) ? (ix == 0) : (ix == m->nn + m->ns);
        int last = (r == 0) ? (ix == m->nn - 1) : (ix == nx - 1);
        if (first) cur_s_left = (r == 0) ? -sig[0] * (phi1 - 0.0) * (2.0 * idx) : 0.0;
        double cur_s_right;
        if (!last)
            cur_s_right = -sig[r] * (y[bc_dfn_i_phi1(m, ix + 1)] - phi1) * idx;
        else
            cur_s_right = (r == 0) ? 0.0 : I / p->area;
        res[iphi1] = ((cur_s_right - cur_s_left) * idx + J) * m->rs_phi1[r];
        cur_s_left = cur_s_right;

        int nr = (r == 0) ? m->nr_n : m->nr_p;
        int64_t ics = bc_dfn_i_cs(m, ix, 0);
        double delta = (r == 0) ? y[bc_dfn_i_delta(m, ix)] : 0.0;
        bc_dfn_kin k = kinetics(m, r == 0 ? 0 : 1, y + ics, nr, ce, phi1, phi2, J, delta);
        res[iJ] = k.res;
        bad |= k.outside;
        res[ics + nr - 1] = k.j1;  /* kept for the shells' loop below, which overwrites it */
        if (r == 0) {
            int64_t id = bc_dfn_i_delta(m, ix);
            res[id] = ydot(y, yp, c0, hs, fromh, id) + c_film * k.jsd;
        }
    }
    /* shells, in a loop of their own (between the nodes' kinetics, whose chains of dependent sqrt,
     * division and log then overlap) and without a carried difference (so that it vectorises):
     * the outer face carries -J_1/(a F) */
    for (int ix = 0; ix < nx; ++ix) {
        int r = bc_dfn_region(m, ix);
        if (r == 1) continue;
        int nr = (r == 0) ? m->nr_n : m->nr_p;
        const double *restrict gi = (r == 0) ? m->gin_n : m->gin_p, *restrict go = (r == 0) ? m->gout_n : m->gout_p;
        int64_t ics = bc_dfn_i_cs(m, ix, 0);
        const double *restrict c = y + ics, *restrict cp = fromh ? NULL : yp + ics;
        const double *restrict hp = fromh ? hs + ics : NULL;
        double *restrict rc = res + ics;
        const double j1 = rc[nr - 1];
        if (nr > 1 && (r == 0 ? m->tab_ds_n : m->tab_ds_p)) {
            shells_variable(m, r == 0 ? 0 : 1, nr, c, cp, c0, hp, fromh, j1, rc);
            continue;
        }
        if (nr == 1) {
            rc[0] = ydot(c, cp, c0, hp, fromh, 0) - (-((r == 0) ? m->gsurf_n : m->gsurf_p) * j1);
            continue;
        }
        rc[0] = ydot(c, cp, c0, hp, fromh, 0) - (go[0] * (c[1] - c[0]) - gi[0] * 0.0);
        for (int i = 1; i + 1 < nr; ++i)
            rc[i] = ydot(c, cp, c0, hp, fromh, i) - (go[i] * (c[i + 1] - c[i]) - gi[i] * (c[i] - c[i - 1]));
        rc[nr - 1] = ydot(c, cp, c0, hp, fromh, nr - 1) -
                     (-((r == 0) ? m->gsurf_n : m->gsurf_p) * j1 - gi[nr - 1] * (c[nr - 1] - c[nr - 2]));
    }
    int64_t iI = bc_dfn_i_I(m);
    switch (mode) {
    case BC_DFN_VOLTAGE: res[iI] = bc_dfn_voltage(m, y) - value; break;
    case BC_DFN_POWER: res[iI] = bc_dfn_voltage(m, y) * I - value; break;
    default: res[iI] = I - value; break;
    }
    return bad;
}

BC_HOT_CLONES
int bc_dfn_residual(const bc_dfn_model *m, const double *y, const double *yp, int mode, double value,
                    double *res)
{
    return residual_body(m, y, yp, 0.0, NULL, 0, mode, value, res);
}

BC_HOT_CLONES
int bc_dfn_residual_h(const bc_dfn_model *m, const double *y, double c0, const double *hs, int mode, double value,
                      double *res)
{
    return residual_body(m, y, NULL, c0, hs, 1, mode, value, res);
}

void bc_dfn_diff_id(const bc_dfn_model *m, double *id)
{
    for (int64_t k = 0; k < m->n; ++k) id[k] = 0.0;
    for (int ix = 0; ix < m->nx; ++ix) {
        int r = bc_dfn_region(m, ix);
        id[bc_dfn_i_ce(m, ix)] = 1.0;
        if (r == 1) continue;
        int nr = r == 0 ? m->nr_n : m->nr_p;
        for (int i = 0; i < nr; ++i) id[bc_dfn_i_cs(m, ix, i)] = 1.0;
        if (r == 0) id[bc_dfn_i_delta(m, ix)] = 1.0;
    }
}

void bc_dfn_scales(const bc_dfn_model *m, double *scale)
{
    const bc_dfn_params *p = &m->p;
    double i1c = current_1c(p);
    for (int ix = 0; ix < m->nx; ++ix) {
        int r = bc_dfn_region(m, ix);
        scale[bc_dfn_i_ce(m, ix)] = p->ce0;
        scale[bc_dfn_i_phi2(m, ix)] = 1.0;
        if (r == 1) continue;
        int nr = r == 0 ? m->nr_n : m->nr_p;
        double L = r == 0 ? p->L_n : p->L_p;
        for (int i = 0; i < nr; ++i) scale[bc_dfn_i_cs(m, ix, i)] = r == 0 ? p->cmax_n : p->cmax_p;
        scale[bc_dfn_i_phi1(m, ix)] = 1.0;
        scale[bc_dfn_i_J(m, ix)] = i1c / (p->area * L);
        if (r == 0) scale[bc_dfn_i_delta(m, ix)] = 1e-9;
    }
    scale[bc_dfn_i_I(m)] = i1c;
}

void bc_dfn_fd_scales(const bc_dfn_model *m, double *scale)
{
    bc_dfn_scales(m, scale);
    /* delta enters only through R_film = R_SEI + delta/kappa_P: its natural size for a difference
     * quotient is where it changes R_film, kappa_P R_SEI (7 mm), not its typical value (1 nm, at
     * which J R_film / a moves by less than the round-off of phi1 - phi2). */
    double d = fmax(m->p.kappa_P * m->p.R_SEI, 1e-6);
    for (int ix = 0; ix < m->nn; ++ix) scale[bc_dfn_i_delta(m, ix)] = d;
}

/* Dependency pattern of dF/dy + cj dF/dy' (see dfn_model.h). */
void bc_dfn_pattern(const bc_dfn_model *m, void (*visit)(int64_t, int64_t, void *), void *ctx)
{
    for (int64_t k = 0; k < m->n; ++k) visit(k, k, ctx);
    for (int ix = 0; ix < m->nx; ++ix) {
        int r = bc_dfn_region(m, ix);
        int64_t ice = bc_dfn_i_ce(m, ix), iphi2 = bc_dfn_i_phi2(m, ix);
        for (int d = -1; d <= 1; ++d) {
            int jx = ix + d;
            if (jx < 0 || jx >= m->nx) continue;
            visit(ice, bc_dfn_i_ce(m, jx), ctx);
            visit(iphi2, bc_dfn_i_ce(m, jx), ctx);
            visit(iphi2, bc_dfn_i_phi2(m, jx), ctx);
        }
        if (r == 1) continue;
        int64_t iJ = bc_dfn_i_J(m, ix), iphi1 = bc_dfn_i_phi1(m, ix);
        visit(ice, iJ, ctx);
        visit(iphi2, iJ, ctx);
        visit(iphi1, iJ, ctx);
        for (int d = -1; d <= 1; ++d) {
            int jx = ix + d;
            if (jx < 0 || jx >= m->nx || bc_dfn_region(m, jx) != r) continue;
            visit(iphi1, bc_dfn_i_phi1(m, jx), ctx);
        }
        int nr = r == 0 ? m->nr_n : m->nr_p;
        int64_t ics = bc_dfn_i_cs(m, ix, 0);
        int64_t local[5] = { ics + nr - 1, ice, iphi1, iphi2, iJ };
        for (int q = 0; q < 5; ++q) visit(iJ, local[q], ctx);
        if (m->surface == BC_DFN_SURFACE_EXTRAPOLATE && nr > 1) visit(iJ, ics + nr - 2, ctx);
        if (r == 0) {
            int64_t id = bc_dfn_i_delta(m, ix);
            visit(iJ, id, ctx);
            int64_t sd[4] = { iphi1, iphi2, iJ, id };
            for (int q = 0; q < 4; ++q) visit(id, sd[q], ctx);
        }
        for (int i = 0; i < nr; ++i) {
            for (int d = -1; d <= 1; ++d)
                if (i + d >= 0 && i + d < nr) visit(ics + i, ics + i + d, ctx);
        }
        /* outer shell: J_1 = J - J_sd(phi1, phi2, J, delta) */
        visit(ics + nr - 1, iJ, ctx);
        if (r == 0) {
            visit(ics + nr - 1, iphi1, ctx);
            visit(ics + nr - 1, iphi2, ctx);
            visit(ics + nr - 1, bc_dfn_i_delta(m, ix), ctx);
        }
        if (ix == m->nx - 1) {
            visit(iphi1, bc_dfn_i_I(m), ctx);
            visit(bc_dfn_i_I(m), iphi1, ctx);
        }
    }
    visit(bc_dfn_i_I(m), bc_dfn_i_I(m), ctx);
}

typedef struct {
    int64_t mu, ml;
} band_acc;

static void band_visit(int64_t row, int64_t col, void *ctx)
{
    band_acc *b = (band_acc *)ctx;
    if (col - row > b->mu) b->mu = col - row;
    if (row - col > b->ml) b->ml = row - col;
}

void bc_dfn_bandwidths(const bc_dfn_model *m, int64_t *mu, int64_t *ml)
{
    band_acc b = { 0, 0 };
    bc_dfn_pattern(m, band_visit, &b);
    *mu = b.mu;
    *ml = b.ml;
}

double bc_dfn_soc(const bc_dfn_model *m, const double *y)
{
    /* shell by shell over the nodes first: independent sums (one running sum over all shells is
     * a chain of dependent additions, the cost of this function) */
    double col[BC_DFN_MAXR] = { 0.0 };
    for (int ix = 0; ix < m->nn; ++ix) {
        const double *c = y + bc_dfn_i_cs(m, ix, 0);
        for (int i = 0; i < m->nr_n; ++i) col[i] += c[i];
    }
    double s = 0.0;
    for (int i = 0; i < m->nr_n; ++i) s += m->w_n[i] * col[i];
    double theta = s / (m->nn * m->p.cmax_n);
    return (theta - m->p.theta_n0) / (m->p.theta_n100 - m->p.theta_n0);
}

double bc_dfn_mean_delta(const bc_dfn_model *m, const double *y)
{
    double s = 0.0;
    for (int ix = 0; ix < m->nn; ++ix) s += y[bc_dfn_i_delta(m, ix)];
    return s / m->nn;
}

double bc_dfn_li_lost_mol(const bc_dfn_model *m, const double *y)
{
    /* integral of -J_sd/F over the anode volume and time, from (2.24): rho_P a_n delta / M_P per m^3 */
    double s = 0.0;
    for (int ix = 0; ix < m->nn; ++ix) s += y[bc_dfn_i_delta(m, ix)];
    return s * m->dx_n * m->p.area * m->p.a_n * m->p.rho_P / m->p.M_P;
}

void bc_dfn_rest_state(const bc_dfn_model *m, double soc, const double *delta, double *y, double *yp)
{
    const bc_dfn_params *p = &m->p;
    double tn = p->theta_n0 + soc * (p->theta_n100 - p->theta_n0);
    double tp = p->theta_p0 + soc * (p->theta_p100 - p->theta_p0);
    double un = bc_dfn_ocp(m, 0, tn, NULL), up = bc_dfn_ocp(m, 1, tp, NULL);
    for (int64_t k = 0; k < m->n; ++k) y[k] = yp[k] = 0.0;
    for (int ix = 0; ix < m->nx; ++ix) {
        int r = bc_dfn_region(m, ix);
        y[bc_dfn_i_ce(m, ix)] = p->ce0;
        y[bc_dfn_i_phi2(m, ix)] = -un;
        if (r == 1) continue;
        int nr = r == 0 ? m->nr_n : m->nr_p;
        for (int i = 0; i < nr; ++i) y[bc_dfn_i_cs(m, ix, i)] = (r == 0 ? tn * p->cmax_n : tp * p->cmax_p);
        y[bc_dfn_i_phi1(m, ix)] = r == 0 ? 0.0 : up - un;
        if (r == 0) y[bc_dfn_i_delta(m, ix)] = delta ? delta[ix] : 0.0;
    }
}
