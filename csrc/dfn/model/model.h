/*
 * dfn_model.h -- the Doyle-Fuller-Newman cell with anode SEI film growth: parameters, mesh,
 * state layout and the residual kernel (see residual.c for the equations).
 *
 * The parameter struct is generated from one X-macro list so that the order Python packs
 * (battctl.params.pack) and the C struct cannot drift apart: bc_dfn_param_name(k) names
 * field k, and a test compares the two lists.
 */
#ifndef BC_DFN_MODEL_H
#define BC_DFN_MODEL_H

#include <stdint.h>

#include "core/status.h"
#include "dfn/model/curve.h"

/* Every field is a double in SI units, in this order. */
#define BC_DFN_PARAMS(X)                                                                         \
    X(L_n) X(L_s) X(L_p)                 /* region thicknesses [m] */                           \
    X(R_n) X(R_p)                        /* particle radii [m] */                               \
    X(cmax_n) X(cmax_p)                  /* max solid concentrations [mol/m^3] */               \
    X(D1_n) X(D1_p)                      /* solid diffusivities [m^2/s] */                      \
    X(D2)                                /* electrolyte diffusivity [m^2/s] */                  \
    X(eps1_n) X(eps1_p)                  /* solid volume fractions [-] */                       \
    X(eps2_n) X(eps2_s) X(eps2_p)        /* electrolyte volume fractions [-] */                 \
    X(sigma_n) X(sigma_p)                /* solid conductivities [S/m] */                       \
    X(area)                              /* electrode cross-section [m^2] */                    \
    X(a_n) X(a_p)                        /* specific interfacial areas [1/m] */                 \
    X(alpha)                             /* transfer coefficient (anodic = cathodic) [-] */     \
    X(brug)                              /* Bruggeman exponent [-] */                           \
    X(k_n) X(k_p)                        /* rate constants [A/m^2 / (mol/m^3)^(3 alpha)] */     \
    X(t_plus)                            /* transference number [-] */                          \
    X(T)                                 /* temperature [K] */                                  \
    X(ce0)                               /* initial electrolyte concentration [mol/m^3] */      \
    X(theta_n0) X(theta_n100)            /* anode stoichiometry at 0 % / 100 % SOC [-] */       \
    X(theta_p0) X(theta_p100)            /* cathode stoichiometry at 0 % / 100 % SOC [-] */     \
    X(i0s)                               /* side-reaction exchange current density [A/m^2] */   \
    X(U_sref)                            /* side-reaction equilibrium potential [V] */          \
    X(M_P)                               /* film molar mass [kg/mol] */                         \
    X(rho_P)                             /* film density [kg/m^3] */                            \
    X(kappa_P)                           /* film conductivity [S/m] */                          \
    X(R_SEI)                             /* initial SEI resistance [Ohm m^2] */

#define BC_DFN_FIELD(name) double name;
typedef struct bc_dfn_params {
    BC_DFN_PARAMS(BC_DFN_FIELD)
} bc_dfn_params;
#undef BC_DFN_FIELD

int bc_dfn_param_count(void);
const char *bc_dfn_param_name(int k);
/* Fill p from a packed array of bc_dfn_param_count() doubles. */
void bc_dfn_params_unpack(const double *packed, bc_dfn_params *p);

/* Material-curve slots (battctl.params.CURVE_SLOTS, same order): NONE in a slot keeps the built-in
 * closed form (the A123 cell's OCPs, Valoen-Reimers conductivity) or the constant diffusivity. */
#define BC_DFN_CURVES(X)                                                                                \
    X(OCP_NEG, "ocp_neg") X(OCP_POS, "ocp_pos") X(KAPPA_E, "conductivity_e") X(DIFF_E, "diffusivity_e")  \
    X(DIFF_NEG, "diffusivity_neg") X(DIFF_POS, "diffusivity_pos")
#define BC_DFN_CURVE_ENUM(id, name) BC_DFN_CV_##id,
enum { BC_DFN_CURVES(BC_DFN_CURVE_ENUM) BC_DFN_NCURVE };
#undef BC_DFN_CURVE_ENUM
extern const char *const bc_dfn_curve_names[BC_DFN_NCURVE];

/* Input modes of the last (current) equation: the cell current [A], terminal voltage [V] or power [W]. */
#define BC_DFN_MODES(X) X(CURRENT, "current") X(VOLTAGE, "voltage") X(POWER, "power")
#define BC_DFN_MODE_ENUM(id, name) BC_DFN_##id,
enum { BC_DFN_MODES(BC_DFN_MODE_ENUM) BC_DFN_NMODE };
extern const char *const bc_dfn_mode_names[BC_DFN_NMODE];

/* The particle-surface concentration of the kinetics: the outer shell's value plus the boundary
 * flux over its outer half (battctl's default), or PyBaMM's linear extrapolation from the two outer
 * shells' centres, c_N + (c_N - c_{N-1}) / 2 on the uniform shells (needs two shells; for
 * comparisons at equal discretisation). */
#define BC_DFN_SURFACES(X) X(FLUX, "flux") X(EXTRAPOLATE, "extrapolate")
#define BC_DFN_SURF_ENUM(id, name) BC_DFN_SURFACE_##id,
enum { BC_DFN_SURFACES(BC_DFN_SURF_ENUM) BC_DFN_NSURFACE };
extern const char *const bc_dfn_surface_names[BC_DFN_NSURFACE];

/* Physical constants [SI]. */
#define BC_FARADAY 96485.33212
#define BC_RGAS 8.314462618

#define BC_DFN_MAXR 200
/* At most this many finite volumes per region (x direction): with BC_DFN_MAXR shells the state is then
 * under 10^6 unknowns. */
#define BC_DFN_MAXX 2000

/*
 * The mesh and everything precomputed from it.  Node-major layout, left to right in x:
 *   anode node k   : [cs_0 .. cs_{nr_n-1}, ce, phi1, phi2, J, delta]   (nr_n + 5 entries)
 *   separator node : [ce, phi2]                                         (2 entries)
 *   cathode node k : [cs_0 .. cs_{nr_p-1}, ce, phi1, phi2, J]           (nr_p + 4 entries)
 *   last entry     : I, the cell current [A] (positive = discharge)
 */
typedef struct bc_dfn_model {
    bc_dfn_params p;
    int nn, ns, np, nr_n, nr_p;
    double v_window[2];     /* the cell's voltage window [V] (set by the glue; voltage holds must lie in it) */
    int nx;                 /* nn + ns + np */
    int64_t n;              /* state size */
    int bn, bp;             /* anode and cathode block sizes */
    double dx_n, dx_s, dx_p, dr_n, dr_p;
    /* shell geometry: area/volume factors 3 r_f^2 / (R^3 w_i) for inner/outer faces [1/m] */
    double fin_n[BC_DFN_MAXR], fout_n[BC_DFN_MAXR], fin_p[BC_DFN_MAXR], fout_p[BC_DFN_MAXR];
    double w_n[BC_DFN_MAXR], w_p[BC_DFN_MAXR];  /* shell volume fractions (sum 1) */
    double ageo_n, ageo_p;  /* 3 eps1 / R: particle surface per electrode volume [1/m] */
    double F_RT;            /* F / (R T) [1/V] */
    double gamma_D;         /* 2 R T (1 - t+) / F: diffusional conductivity factor [V] */
    double epsb[3], deff[3], sig[3];  /* eps2^b, D2 eps2^b, sigma eps1^b per region */
    double rs_phi1[3], rs_phi2[3];  /* row scales of the current balances per region [m^3/(A/V)] */
    /* precomputed for the residual (products and reciprocals, so that its loops do not divide) */
    double gin_n[BC_DFN_MAXR], gout_n[BC_DFN_MAXR], gin_p[BC_DFN_MAXR], gout_p[BC_DFN_MAXR];  /* f D / dr [1/s] */
    double gsurf_n, gsurf_p; /* fout of the outer shell / (a_geo F): the surface flux per J_1 */
    double csg_n, csg_p;     /* dr / (2 a_geo F D): c1s = c_outer - csg J_1 */
    double hd[3];            /* 0.5 dx / (D2 eps2^b) per region: half-cell diffusion resistance */
    double inv_dx[3];
    double inv_cmax_n, inv_cmax_p, inv_af;  /* 1/c1max; 1/(alpha F/RT) [V] */
    double rsei_a, film_a;   /* R_SEI / a_n, 1 / (kappa_P a_n): J R_film / a_n = J (rsei_a + film_a delta) */
    int tab_de, tab_ds_n, tab_ds_p;  /* concentration-dependent diffusivities (curves given) */
    int surface;             /* BC_DFN_SURFACE_*: how the kinetics take the surface concentration */
    double jform_n, jform_p; /* current-form kinetics row (near a zero of i0): 1/(alpha F/RT J_1C) [V m^3/A] */
    bc_curve cv[BC_DFN_NCURVE];      /* the material curves (kind NONE: built-in), last: large */
} bc_dfn_model;

/* The electrolyte concentration the conductivity, the diffusivity and ln c_e see: c_e itself down
 * to 2 eps, then eps + c^2 / (4 eps) (C1), and eps at and below 0 (an electrolyte depleted at high
 * rate: the raw functions turn singular there; the widths do not decide results, docs/cell.md).
 * *ds = ds/dc. */
#define BC_DFN_SINH_MAX 40.0  /* alpha f eta clipped there in the current-form row (sinh overflows) */
#define BC_DFN_CE_EPS 0.1   /* [mol/m^3] */
static inline double bc_dfn_ce_reg(double c, double *ds)
{
    const double e = BC_DFN_CE_EPS, s = c >= 2.0 * e ? 1.0 : (c > 0.0 ? c / (2.0 * e) : 0.0);
    if (ds) *ds = s;
    return c >= 2.0 * e ? c : (c > 0.0 ? e + c * c / (4.0 * e) : e);
}

/* x down to 2 e, then x^2/e - x^3/(4 e^2) (C1, to 0 at 0), and 0 at and below 0; *d = d/dx (if d). */
static inline double bc_dfn_smooth_pos(double x, double e, double *d)
{
    if (x >= 2.0 * e) { if (d) *d = 1.0; return x; }
    if (!(x > 0.0)) { if (d) *d = 0.0; return 0.0; }
    if (d) *d = 2.0 * x / e - 3.0 * x * x / (4.0 * e * e);
    return x * x / e - x * x * x / (4.0 * e * e);
}

/* The exchange current's factors near their zeros: c_e below 2 BC_DFN_CE_EPS (an electrolyte depleted
 * at high rate) and c1s (c1max - c1s) below 2 BC_DFN_CS_BAND c1max^2 (a surface filled or emptied)
 * enter i0 through bc_dfn_smooth_pos, and there the kinetics row is written in the current form,
 * which stays regular as i0 goes to 0 (residual.c); elsewhere both are the raw values. */
#define BC_DFN_CS_BAND 5e-4

/* Near a zero of i0 (the bands above): the residual and the Jacobian switch the row's form on it. */
static inline int bc_dfn_i0_band(double ce, double cs_part, double cmax)
{
    return ce < 2.0 * BC_DFN_CE_EPS || cs_part < 2.0 * BC_DFN_CS_BAND * cmax * cmax;
}

/* Region of x-node m: 0 anode, 1 separator, 2 cathode. */
static inline int bc_dfn_region(const bc_dfn_model *m, int ix)
{
    return ix < m->nn ? 0 : (ix < m->nn + m->ns ? 1 : 2);
}

/* Offset of the first entry of x-node ix. */
static inline int64_t bc_dfn_node_offset(const bc_dfn_model *m, int ix)
{
    if (ix < m->nn) return (int64_t)ix * m->bn;
    if (ix < m->nn + m->ns) return (int64_t)m->nn * m->bn + 2 * (int64_t)(ix - m->nn);
    return (int64_t)m->nn * m->bn + 2 * (int64_t)m->ns + (int64_t)(ix - m->nn - m->ns) * m->bp;
}

/* Offsets of the named variables of x-node ix (solid ones only in electrodes). */
static inline int64_t bc_dfn_i_ce(const bc_dfn_model *m, int ix)
{
    int r = bc_dfn_region(m, ix);
    return bc_dfn_node_offset(m, ix) + (r == 0 ? m->nr_n : (r == 1 ? 0 : m->nr_p));
}
static inline int64_t bc_dfn_i_phi2(const bc_dfn_model *m, int ix)
{
    int r = bc_dfn_region(m, ix);
    return r == 1 ? bc_dfn_node_offset(m, ix) + 1 : bc_dfn_i_ce(m, ix) + 2;
}
static inline int64_t bc_dfn_i_phi1(const bc_dfn_model *m, int ix) { return bc_dfn_i_ce(m, ix) + 1; }
static inline int64_t bc_dfn_i_J(const bc_dfn_model *m, int ix) { return bc_dfn_i_ce(m, ix) + 3; }
static inline int64_t bc_dfn_i_delta(const bc_dfn_model *m, int ix) { return bc_dfn_i_ce(m, ix) + 4; }
static inline int64_t bc_dfn_i_cs(const bc_dfn_model *m, int ix, int shell)
{
    return bc_dfn_node_offset(m, ix) + shell;
}
static inline int64_t bc_dfn_i_I(const bc_dfn_model *m) { return m->n - 1; }

/* Validate the mesh and parameters and precompute the geometry (built-in curves). */
int bc_dfn_model_init(bc_dfn_model *m, const bc_dfn_params *p, int nn, int ns, int np, int nr_n, int nr_p,
                      bc_err *err);

/* The same with material curves: `tail` holds, per slot of BC_DFN_CURVES in order,
 * [n, kind, scale, extrapolation (0 linear, 1 constant), x_0 .. x_{n-1}, y_0 .. y_{n-1}] and, for
 * kind HERMITE, dy/dx at the nodes (n = 0: the built-in, then just [0, 0, 0, 0]);
 * tail_len its length (0 or NULL tail: all built-in). */
int bc_dfn_model_init_curves(bc_dfn_model *m, const bc_dfn_params *p, const double *tail, int64_t tail_len, int nn,
                             int ns, int np, int nr_n, int nr_p, bc_err *err);



/* Residual F(t, y, y') of the DAE under input `mode` with value `value` (A, V or W).
 * Returns 1 (recoverable: IDA retries with a smaller step) if an electrolyte concentration is <= 0. */
int bc_dfn_residual(const bc_dfn_model *m, const double *y, const double *yp, int mode, double value,
                    double *res);

/* The same with y' = c0 y + hs (a BDF iterate; bitwise the residual at that y'). */
int bc_dfn_residual_h(const bc_dfn_model *m, const double *y, double c0, const double *hs, int mode, double value,
                      double *res);

/* 1 for differential components, 0 for algebraic ones. */
void bc_dfn_diff_id(const bc_dfn_model *m, double *id);

/* Typical magnitude of each component (absolute tolerances are atol * scale). */
void bc_dfn_scales(const bc_dfn_model *m, double *scale);

/* Increment scales of the difference-quotient Jacobian: bc_dfn_scales except for the film
 * thickness, whose increment must be large enough to move R_film above round-off. */
void bc_dfn_fd_scales(const bc_dfn_model *m, double *scale);

/* Dependency pattern of dF/dy + cj dF/dy': visit(row, col, ctx) for every structurally nonzero
 * entry (the diagonal included; an entry may be visited more than once). */
void bc_dfn_pattern(const bc_dfn_model *m, void (*visit)(int64_t, int64_t, void *), void *ctx);

/* Half-bandwidths of dF/dy + cj dF/dy' computed from the dependency pattern. */
void bc_dfn_bandwidths(const bc_dfn_model *m, int64_t *mu, int64_t *ml);

/* Derived outputs of a state. */
double bc_dfn_voltage(const bc_dfn_model *m, const double *y);
double bc_dfn_soc(const bc_dfn_model *m, const double *y);
double bc_dfn_mean_delta(const bc_dfn_model *m, const double *y);
double bc_dfn_li_lost_mol(const bc_dfn_model *m, const double *y);

/* The rested state at SOC `soc` with film thicknesses delta[nn] (NULL: no film). */
void bc_dfn_rest_state(const bc_dfn_model *m, double soc, const double *delta, double *y, double *yp);

/* Open-circuit potentials [V] of the two electrodes at stoichiometry x (ocp.c). */
double bc_ocp_neg(double x);
double bc_ocp_pos(double x);
/* The fresh cell's open-circuit voltage U_p(theta_p(SOC)) - U_n(theta_n(SOC)) [V] (battctl.cell.ocp.ocv). */
double bc_dfn_ocv(const bc_dfn_model *m, double soc);
/* Electrolyte conductivity [S/m] at concentration c [mol/m^3] and temperature T [K]. */
double bc_kappa_e(double c, double T);
/* Their derivatives (zero where ocp.c clamps), d kappa / d c at T. */
double bc_docp_neg(double x);
double bc_docp_pos(double x);
double bc_dkappa_e(double c, double T);

/* Read the curve tail of bc_dfn_model_init_curves into m->cv (ocp.c). */
int bc_dfn_read_curves(bc_dfn_model *m, const double *tail, int64_t len, bc_err *err);

/* The material curves of a model, built-in or tabulated: the value and, with d != NULL, the
 * derivative.  A built-in diffusivity is the (Arrhenius-scaled) constant of the parameters. */
static inline double bc_dfn_ocp(const bc_dfn_model *m, int electrode, double x, double *d)
{
    const bc_curve *c = &m->cv[electrode == 0 ? BC_DFN_CV_OCP_NEG : BC_DFN_CV_OCP_POS];
    if (c->kind != BC_CURVE_NONE) return bc_curve_eval(c, x, d);
    if (d) *d = electrode == 0 ? bc_docp_neg(x) : bc_docp_pos(x);
    return electrode == 0 ? bc_ocp_neg(x) : bc_ocp_pos(x);
}
static inline double bc_dfn_kappa(const bc_dfn_model *m, double ce, double *d)  /* [S/m] */
{
    const bc_curve *c = &m->cv[BC_DFN_CV_KAPPA_E];
    if (c->kind != BC_CURVE_NONE) return bc_curve_eval(c, ce, d);
    if (d) *d = bc_dkappa_e(ce, m->p.T);
    return bc_kappa_e(ce, m->p.T);
}
static inline double bc_dfn_diff_e(const bc_dfn_model *m, double ce, double *d)  /* [m^2/s] */
{
    const bc_curve *c = &m->cv[BC_DFN_CV_DIFF_E];
    if (c->kind != BC_CURVE_NONE) return bc_curve_eval(c, ce, d);
    if (d) *d = 0.0;
    return m->p.D2;
}
static inline double bc_dfn_diff_s(const bc_dfn_model *m, int electrode, double x, double *d)  /* at stoichiometry x */
{
    const bc_curve *c = &m->cv[electrode == 0 ? BC_DFN_CV_DIFF_NEG : BC_DFN_CV_DIFF_POS];
    if (c->kind != BC_CURVE_NONE) return bc_curve_eval(c, x, d);
    if (d) *d = 0.0;
    return electrode == 0 ? m->p.D1_n : m->p.D1_p;
}

/* dr / (2 a_geo F D(c_N / c_max)): the surface concentration c1s = c_N - J_1 times this, with the
 * diffusivity of the outer shell's concentration c_N where it depends on concentration (d: the
 * derivative with respect to c_N). */
static inline double bc_dfn_surf_gain(const bc_dfn_model *m, int electrode, double c_last, double *d)
{
    const double icm = electrode == 0 ? m->inv_cmax_n : m->inv_cmax_p;
    const double base = electrode == 0 ? m->dr_n / (2.0 * m->ageo_n * BC_FARADAY)
                                       : m->dr_p / (2.0 * m->ageo_p * BC_FARADAY);
    double dD, D = bc_dfn_diff_s(m, electrode, c_last * icm, &dD);
    if (d) *d = -base / (D * D) * dD * icm;
    return base / D;
}

#endif /* BC_DFN_MODEL_H */
