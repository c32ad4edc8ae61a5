"""Material curves as data (battctl.params.curves, csrc/dfn/model/curve.c): the interpolants against
SciPy, C against NumPy, a tabulated A123 cell against the closed forms, the Jacobian on tables
against finite differences, lithium conservation with a concentration-dependent solid diffusivity,
the Arrhenius factors, and the errors on bad tables."""
from __future__ import annotations

import pickle

import numpy as np
import pytest
from scipy.interpolate import CubicHermiteSpline, PchipInterpolator

from battctl import _core, cache
from battctl.cell import ocp
from battctl.cell.dfn import DFN, simulate
from battctl.cell.experiment import CC
from battctl.params import A123_MOURA2011, NO_SEI, SEI_RAMADASS2004, pack
from battctl.params.curves import MAX_POINTS, Curve

SLOT = {name: k for k, name in enumerate(_core.DFN_CURVES)}
SMALL = dict(n_neg=4, n_sep=3, n_pos=4, n_r_neg=5, n_r_pos=4)


def _dun(x):   # d/dx of the Ramadass 2004 graphite OCP (differentiated by hand from battctl.cell.ocp)
    sx = np.sqrt(x)
    return (0.1387 + 0.0145 / sx + 0.0172 / x ** 2 - 0.00285 / (x * x * sx) - 4.212 * np.exp(0.9 - 15 * x)
            - 0.7984 * 0.4465 * np.exp(0.4465 * x - 0.4108))


def _dup(y):   # d/dy of the Afshar 2017 LiFePO4 OCP
    return -0.020269 - 75.0 * np.exp(-150.0 * y) - 27.0 * np.exp(-30.0 * (1.0 - y))


def tabulated_a123(n: int = MAX_POINTS):
    """The A123 cell with its two OCPs as Hermite tables (exact node slopes, nodes graded to the curvature)."""
    cn = Curve.from_function(ocp.ocp_neg, 0.002, 0.9, n, method="hermite", dfdx=_dun, spacing="adaptive",
                             name="ocp_neg", source="Ramadass 2004, tabulated")
    cp = Curve.from_function(ocp.ocp_pos, 0.001, 0.9, n, method="hermite", dfdx=_dup, spacing="adaptive",
                             name="ocp_pos", source="Afshar 2017, tabulated")
    return A123_MOURA2011.replace(ocp_neg=cn, ocp_pos=cp)


def _variable_cell():
    """A123 with every slot a table, each concentration-dependent: OCP tables (PCHIP), Valoen-Reimers
    conductivity at the cell's temperature (PCHIP), D_e(c) and D_s(x) varying by a factor ~2 (made up
    for the test: smooth, positive)."""
    c = A123_MOURA2011
    T = c.temperature_K
    ce = np.linspace(1.0, 4000.0, 400)
    x = np.linspace(0.0, 1.0, 300)
    return c.replace(
        ocp_neg=Curve(x[1:] * 0.999 + 0.001, ocp.ocp_neg(x[1:] * 0.999 + 0.001), name="ocp_neg"),
        ocp_pos=Curve(x, ocp.ocp_pos(x), name="ocp_pos"),
        conductivity_e=Curve(ce, ocp.kappa_e(ce, T), name="conductivity_e"),
        diffusivity_e=Curve(ce, c.diffusivity_e_m2_s * (1.5 - 0.5 * np.tanh((ce - 1000) / 800)), name="diffusivity_e"),
        diffusivity_neg=Curve(x, c.diffusivity_neg_m2_s * (0.5 + 1.5 * x ** 2), name="diffusivity_neg"),
        diffusivity_pos=Curve(x, c.diffusivity_pos_m2_s * (2.0 - x), name="diffusivity_pos", method="linear"))


# ---- the interpolants ----------------------------------------------------------------------------
@pytest.mark.parametrize("uniform", [True, False])
def test_pchip_is_scipys_pchip_and_c_is_numpy(uniform):
    rng = np.random.default_rng(3)
    x = np.linspace(0, 2, 60) if uniform else np.sort(rng.uniform(0, 2, 60))
    y = np.cumsum(rng.normal(size=60))   # not monotone: the limiter is exercised
    cv = Curve(x, y, name="ocp_neg")
    xq = np.linspace(x[0], x[-1], 5001)
    ref = PchipInterpolator(x, y)
    np.testing.assert_allclose(cv(xq), ref(xq), rtol=0, atol=1e-12 * np.abs(y).max())
    np.testing.assert_allclose(cv.derivative(xq), ref.derivative()(xq), rtol=0, atol=1e-10 * np.abs(ref.derivative()(xq)).max())
    # C evaluates the same table (as the anode OCP of a model), including the linear continuation outside
    cell = A123_MOURA2011.replace(ocp_neg=Curve(x * 0.45 + 0.001, y, name="ocp_neg"))
    xc = np.concatenate([np.linspace(-0.1, 1.1, 3001), x * 0.45 + 0.001])
    v, d = _core.dfn_curve(DFN(cell, **SMALL)._model, SLOT["ocp_neg"], xc)
    np.testing.assert_allclose(v, cell.ocp_neg(xc), rtol=0, atol=1e-12 * np.abs(y).max())
    np.testing.assert_allclose(d, cell.ocp_neg.derivative(xc), rtol=1e-9, atol=1e-9 * np.abs(d).max())
    # outside: the end value and end slope
    lo = xc < cell.ocp_neg.x[0]
    assert np.allclose(d[lo], cell.ocp_neg.slopes()[0])


def test_linear_and_hermite_against_numpy_and_scipy():
    rng = np.random.default_rng(8)
    x = np.sort(rng.uniform(0, 1, 40))
    y, s = rng.normal(size=40), rng.normal(size=40)
    xq = np.linspace(x[0], x[-1], 3001)
    np.testing.assert_allclose(Curve(x, y, method="linear", name="t")(xq), np.interp(xq, x, y), atol=1e-13)
    h = Curve(x, y, method="hermite", dydx=s, name="t")
    np.testing.assert_allclose(h(xq), CubicHermiteSpline(x, y, s)(xq), atol=1e-12)
    np.testing.assert_allclose(h.derivative(xq), CubicHermiteSpline(x, y, s).derivative()(xq), atol=1e-9)
    for method, kw in (("linear", {}), ("hermite", {"dydx": s})):
        cell = A123_MOURA2011.replace(conductivity_e=Curve(x * 3000 + 1, np.abs(y) + 0.1, method=method,
                                                           name="conductivity_e", **({"dydx": s} if kw else {})))
        v, _ = _core.dfn_curve(DFN(cell, **SMALL)._model, SLOT["conductivity_e"], xq * 3000 + 1)
        np.testing.assert_allclose(v, cell.conductivity_e(xq * 3000 + 1), atol=1e-12)


def test_builtin_slots_are_the_closed_forms():
    m = DFN(**SMALL)._model
    x = np.linspace(0.01, 0.95, 101)
    # to round-off, not bit for bit: on an AVX-512 CPU NumPy's vector exp differs from libm's (which
    # the C calls) in the last bit at 4 of these 101 points (measured 2.2e-16 V on a Zen 5)
    np.testing.assert_allclose(_core.dfn_curve(m, SLOT["ocp_neg"], x)[0], ocp.ocp_neg(x), rtol=0, atol=1e-15)
    np.testing.assert_allclose(_core.dfn_curve(m, SLOT["ocp_pos"], x)[0], ocp.ocp_pos(x), rtol=0, atol=1e-15)
    c = np.linspace(10.0, 3000.0, 50)
    np.testing.assert_allclose(_core.dfn_curve(m, SLOT["conductivity_e"], c)[0],
                               ocp.kappa_e(c, A123_MOURA2011.temperature_K), rtol=1e-14)
    assert np.all(_core.dfn_curve(m, SLOT["diffusivity_e"], c)[0] == A123_MOURA2011.diffusivity_e_m2_s)


# ---- a tabulated copy of the A123 cell reproduces the closed forms -------------------------------
def test_tabulated_a123_reproduces_the_closed_form_cell():
    cell = tabulated_a123()
    tn = np.linspace(A123_MOURA2011.theta_neg_0pct, A123_MOURA2011.theta_neg_100pct, 100001)
    tp = np.linspace(A123_MOURA2011.theta_pos_100pct, A123_MOURA2011.theta_pos_0pct, 100001)
    assert np.abs(cell.ocp_neg(tn) - ocp.ocp_neg(tn)).max() < 1e-10   # measured 1.0e-11 V
    assert np.abs(cell.ocp_pos(tp) - ocp.ocp_pos(tp)).max() < 1e-10   # measured 1.5e-12 V
    soc = np.linspace(0, 1, 201)
    assert np.abs(ocp.ocv(soc, cell) - ocp.ocv(soc, A123_MOURA2011)).max() < 1e-10
    r0 = simulate(DFN(A123_MOURA2011), CC(2.3), soc0=1.0)
    r1 = simulate(DFN(cell), CC(2.3), soc0=1.0)
    # the whole 1C discharge: measured 9.7e-9 V max (the solvers' paths differ by the tables' 1e-11 V)
    assert r0.termination == r1.termination
    assert abs(r0.time_s[-1] - r1.time_s[-1]) < 1e-3
    assert np.abs(r0.voltage_V[:-1] - r1.voltage_V[:-1]).max() < 1e-7


# ---- the Jacobian on tables -----------------------------------------------------------------------
@pytest.mark.parametrize("sei", [NO_SEI, SEI_RAMADASS2004])
def test_analytic_jacobian_on_tables_matches_finite_differences(sei):
    model = DFN(_variable_cell(), sei=sei, **SMALL)
    p = model._model
    _, _, _, _, scales = _core.dfn_layout(p)
    rng = np.random.default_rng(17)
    for trial in range(3):
        y = model.rest_state(rng.uniform(0.1, 0.9), 2e-9) + 1e-3 * scales * rng.standard_normal(model.n_states)
        y[model.layout.ce] *= 1.0 + 0.3 * rng.standard_normal(model.layout.ce.size)   # where D_e(c) bends
        yp = 1e-4 * scales * rng.standard_normal(model.n_states)
        floor = 1e-7 * np.abs(y) + 1e-7 * scales
        floor[model.layout.delta] = 1e-7 * 7.4e-3
        for mode, value in ((0, 2.3), (1, 3.3), (2, 6.0)):
            exact, _ = _core.dfn_jacobian(p, y, yp, 37.0, mode, value, floor, True)
            fd, _ = _core.dfn_jacobian(p, y, yp, 37.0, mode, value, floor, False)
            row_scale = np.abs(fd).max(axis=1, keepdims=True)
            assert np.all(np.abs(exact - fd) <= 2e-6 * row_scale)


def test_constant_tables_equal_the_constants():
    """A two-point table of a constant diffusivity is the constant (same discharge to solver noise)."""
    c = A123_MOURA2011
    flat = c.replace(diffusivity_e=Curve([1.0, 5000.0], [c.diffusivity_e_m2_s] * 2, name="diffusivity_e"),
                     diffusivity_neg=Curve([0.0, 1.0], [c.diffusivity_neg_m2_s] * 2, name="diffusivity_neg"),
                     diffusivity_pos=Curve([0.0, 1.0], [c.diffusivity_pos_m2_s] * 2, name="diffusivity_pos"))
    r0 = simulate(DFN(c, **SMALL), CC(4.6), soc0=0.9, n_out=40)
    r1 = simulate(DFN(flat, **SMALL), CC(4.6), soc0=0.9, n_out=40)
    assert np.abs(r0.voltage_V[:-1] - r1.voltage_V[:-1]).max() < 1e-6
    assert r1.time_s[-1] == pytest.approx(r0.time_s[-1], rel=1e-5)


def test_concentration_dependent_diffusivities_conserve_lithium_and_matter():
    cell = _variable_cell()
    model = DFN(cell, sei=NO_SEI, **SMALL)
    r = simulate(model, CC(4.6), soc0=0.9, n_out=30, fields=True)
    f = r.fields
    lay, c = model.layout, cell
    solid = (c.solid_fraction_neg * c.length_neg_m / lay.nn * f["cs_avg_neg_mol_m3"].sum(axis=1)
             + c.solid_fraction_pos * c.length_pos_m / lay.np_ * f["cs_avg_pos_mol_m3"].sum(axis=1))
    assert np.ptp(solid) < 1e-9 * solid[0]   # shells telescope: the solid's lithium is conserved
    # and the curves are used: the constant-D cell discharges differently
    r_const = simulate(DFN(A123_MOURA2011.replace(ocp_neg=cell.ocp_neg, ocp_pos=cell.ocp_pos,
                                                  conductivity_e=cell.conductivity_e), sei=NO_SEI, **SMALL),
                       CC(4.6), soc0=0.9, n_out=30)
    assert abs(r_const.time_s[-1] - r.time_s[-1]) > 1.0


# ---- identity, Arrhenius, errors ------------------------------------------------------------------
def test_cells_with_tables_pickle_compare_and_key_by_content():
    cell = _variable_cell()
    back = pickle.loads(pickle.dumps(cell))
    assert back == cell and hash(back) == hash(cell) and cache.key(back) == cache.key(cell)
    y = np.array(cell.diffusivity_neg.y)
    y[7] *= 1 + 1e-12
    other = cell.replace(diffusivity_neg=Curve(cell.diffusivity_neg.x, y, name="diffusivity_neg"))
    assert other != cell and cache.key(other) != cache.key(cell) and other.digest() != cell.digest()
    assert np.array_equal(pack(back, NO_SEI), pack(cell, NO_SEI))
    assert DFN(back, **SMALL).ocv(0.5) == pytest.approx(float(DFN(cell, **SMALL).ocv(0.5)), abs=0)


def test_arrhenius_factors_scale_the_packed_rates_and_transport():
    ea = dict(activation_energy_rate_neg_J_mol=35000.0, activation_energy_rate_pos_J_mol=17800.0,
              activation_energy_diffusivity_neg_J_mol=0.0, activation_energy_diffusivity_pos_J_mol=20000.0,
              activation_energy_diffusivity_e_J_mol=0.0)
    names = _core.DFN_PARAMS
    base = A123_MOURA2011.replace(**ea)
    assert np.array_equal(pack(base, NO_SEI), pack(A123_MOURA2011, NO_SEI))   # at the reference: no change
    for T in (273.15, 318.15):
        hot = base.replace(temperature_K=T)
        p = pack(hot, NO_SEI)
        f = np.exp(35000.0 / 8.314462618 * (1 / 298.2 - 1 / T))
        assert p[names.index("k_n")] == pytest.approx(A123_MOURA2011.rate_constant_neg * f, rel=1e-14)
        assert p[names.index("D1_n")] == A123_MOURA2011.diffusivity_neg_m2_s
        assert p[names.index("T")] == T
        assert (p[names.index("k_p")] > A123_MOURA2011.rate_constant_pos) == (T > 298.2)


def test_a_temperature_without_activation_energies_is_refused():
    with pytest.raises(ValueError, match="activation_energy_rate_neg_J_mol.*activation_energy_diffusivity_e_J_mol"):
        A123_MOURA2011.replace(temperature_K=268.0)
    # no reference temperature: the legacy "given at temperature_K" reading, no factors
    free = A123_MOURA2011.replace(reference_temperature_K=None, temperature_K=268.0)
    assert pack(free, NO_SEI)[_core.DFN_PARAMS.index("k_n")] == A123_MOURA2011.rate_constant_neg


@pytest.mark.parametrize("x, y, match", [
    ([0.0, 0.5, 0.4], [1, 2, 3], r"ocp_neg: x must be strictly increasing \(x\[1\] = 0.5"),
    ([0.0, 0.5, 1.0], [1, np.nan, 3], r"ocp_neg: the table holds a NaN"),
    ([0.0], [1.0], "ocp_neg: a table needs 2"),
    ([0.0, 1.0], [1.0, 2.0, 3.0], "ocp_neg: x and y differ"),
])
def test_bad_tables_name_the_entry(x, y, match):
    with pytest.raises(ValueError, match=match):
        Curve(x, y, name="ocp_neg")


def test_tables_that_do_not_fit_the_cell_name_the_slot():
    c = A123_MOURA2011
    with pytest.raises(ValueError, match=r"ocp_neg: the table covers \[0.1, 1\] but the anode"):
        c.replace(ocp_neg=Curve([0.1, 0.5, 1.0], [0.3, 0.1, 0.05], name="ocp_neg"))
    with pytest.raises(ValueError, match="ocp_pos: the table covers"):
        c.replace(ocp_pos=Curve([0.0, 0.5], [3.5, 3.4], name="ocp_pos"))
    with pytest.raises(ValueError, match="diffusivity_e: a conductivity or diffusivity table must be positive"):
        c.replace(diffusivity_e=Curve([1.0, 2000.0], [1e-10, -1e-10], name="diffusivity_e"))
    with pytest.raises(TypeError, match="conductivity_e: expected a Curve"):
        c.replace(conductivity_e=lambda ce: 1.0)
    with pytest.raises(ValueError, match="dydx is required"):
        Curve([0, 1], [0, 1], method="hermite", name="ocp_neg")
    # the C side checks a hand-made tail too, naming the slot
    p = pack(_variable_cell(), NO_SEI)
    n0 = len(_core.DFN_PARAMS)
    with pytest.raises(ValueError, match="ocp_neg: the table holds a NaN"):
        q = p.copy()
        q[n0 + 4 + 1] = np.nan
        _core.dfn_model(q, (2, 2, 2, 2, 2), (2.0, 3.6))
    with pytest.raises(ValueError, match="values after the curves"):
        _core.dfn_model(np.concatenate([p, [1.0]]), (2, 2, 2, 2, 2), (2.0, 3.6))


@pytest.mark.parametrize("mesh", [(1, 1, 1, 1, 1), (4, 3, 5, 6, 7)])
def test_c_residual_on_tables_and_arrhenius_matches_the_numpy_twin(mesh):
    from battctl.slow.dfn import residual as residual_numpy

    cell = _variable_cell().replace(
        reference_temperature_K=298.2, temperature_K=310.0, activation_energy_rate_neg_J_mol=35000.0,
        activation_energy_rate_pos_J_mol=17800.0, activation_energy_diffusivity_neg_J_mol=30000.0,
        activation_energy_diffusivity_pos_J_mol=10000.0, activation_energy_diffusivity_e_J_mol=15000.0,
        activation_energy_conductivity_e_J_mol=12000.0)
    model = DFN(cell, sei=SEI_RAMADASS2004, n_neg=mesh[0], n_sep=mesh[1], n_pos=mesh[2], n_r_neg=mesh[3],
                n_r_pos=mesh[4])
    _, _, _, _, scales = _core.dfn_layout(model._model)
    rng = np.random.default_rng(4)
    for trial in range(3):
        y = model.rest_state(rng.uniform(0.2, 0.8), 1e-9) + 1e-3 * scales * rng.standard_normal(model.n_states)
        y[model.layout.ce] *= 1.0 + 0.3 * rng.uniform(-1, 1, model.layout.ce.size)
        yp = rng.standard_normal(model.n_states) * scales
        for mode, value in ((0, 3.0), (1, 3.3), (2, -8.0)):
            rc = _core.dfn_residual(model._model, y, yp, mode, value)
            rn = residual_numpy(cell, SEI_RAMADASS2004, mesh, y, yp, mode, value)
            big = np.abs(rn) > 1e-12 * np.abs(rn).max()
            assert np.all(np.abs(rc - rn)[big] <= 1e-9 * np.abs(rn)[big] + 1e-9), (mode, trial)


def test_node_slopes_match_the_derivative_and_stay_inside_a_range():
    """node_slopes (the importers' Hermite slopes): fourth order inside, one-sided where f is not
    defined past an end (sqrt at 0: the slope there is large but finite on the table's side)."""
    from battctl.params.curves import node_slopes

    t = np.linspace(0.0, 1.0, 513)
    x = 0.002 + (0.9 - 0.002) * 0.5 * (1.0 - np.cos(np.pi * t))
    d = node_slopes(ocp.ocp_neg, x)
    assert np.max(np.abs(d - _dun(x)) / np.abs(_dun(x))) < 1e-6      # graphite's steep low end included
    xs = np.linspace(0.0, 1.0, 101)
    rel = np.abs(node_slopes(np.sqrt, xs[1:]) * np.sqrt(xs[1:]) / 0.5 - 1.0)
    assert rel.max() < 1e-4 and rel[19:].max() < 1e-9     # measured 2.3e-5 at x = 0.01 (h^4 f^(5))
    with np.errstate(invalid="ignore"):
        d0 = node_slopes(lambda z: np.sqrt(z) + z, xs)
    assert np.isfinite(d0).all() and d0[0] > 5.0          # forward into the table at x = 0
    np.testing.assert_allclose(d0[5:], 0.5 / np.sqrt(xs[5:]) + 1.0, rtol=1e-6)


def test_spline_slopes_make_the_hermite_curve_scipys_cubic_spline():
    """spline_slopes: the Hermite curve on them is SciPy's not-a-knot CubicSpline (the independent
    reference), with a continuous second derivative at the nodes, where PCHIP's jumps."""
    from scipy.interpolate import CubicSpline

    from battctl.params.curves import spline_slopes

    x = np.sort(np.random.default_rng(7).uniform(0.01, 0.99, 60))
    y = ocp.ocp_pos(x)
    c = Curve(x, y, method="hermite", dydx=spline_slopes(x, y), name="ocp_pos")
    xq = np.linspace(x[0], x[-1], 2001)
    np.testing.assert_allclose(c(xq), CubicSpline(x, y)(xq), rtol=0, atol=1e-12)
    h = 1e-7 * np.diff(x).min()
    second = lambda cv, z: (cv.derivative(z + h) - cv.derivative(z - h)) / (2 * h)   # noqa: E731
    p = Curve(x, y, name="ocp_pos")
    inner = x[1:-1]
    scale = np.abs(second(c, inner)).max()
    assert np.abs(second(c, inner) - CubicSpline(x, y)(inner, 2)).max() < 1e-5 * scale
    left = (p.derivative(inner) - p.derivative(inner - h)) / h
    right = (p.derivative(inner + h) - p.derivative(inner)) / h
    assert np.abs(right - left).max() > 1e-3 * scale                # PCHIP's second derivative jumps
    with pytest.raises(ValueError, match="strictly increasing"):
        from battctl.params.bpx_import import _table_curve
        _table_curve(type("T", (), {"x": [0.0, 0.5, 0.4, 1.0], "y": [1.0, 2.0, 3.0, 4.0]})(), "OCP", "spline", "ocp_pos")
