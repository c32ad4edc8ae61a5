"""The benchmark runner's honesty (issue 23): header, pinned pools, matched instants, labels, dfn_tol.

Nothing here times PyBaMM; the tests that need threadpoolctl or PyBaMM skip without them.
"""
from __future__ import annotations

import io
import json

import numpy as np
import pytest

from battctl.bench import runner
from battctl.bench.case_dfn import (DIFFERENT_CELL, MESH_PETLION, PYBAMM_PRADA, PYBAMM_SAME, _check, _ours_drive,
                                    _setup, drive_times, zoh_knots)
from battctl.bench.runner import Case, run_case


def _pool_threads(_inputs) -> dict:
    """Thread count of every pool that can have more than one (a BLAS built without threading, such
    as the one pybammsolvers loads once PyBaMM is imported, always reports 1)."""
    from threadpoolctl import threadpool_info

    return {p["filepath"]: p["num_threads"] for p in threadpool_info() if p.get("threading_layer") != "disabled"}


def _pinned_case(seen: dict) -> Case:
    def check(ours, refs) -> str:
        seen.update(ours=ours, ref=refs["pool reader"])
        return "read"
    return Case("pools", "reads the thread pools", lambda: {}, _pool_threads, {"pool reader": _pool_threads}, check,
                repeats=1)


@pytest.mark.parametrize("threads,outside", [(1, 2), (2, 1)])
def test_pools_are_pinned_inside_every_timed_call(threads, outside):
    threadpoolctl = pytest.importorskip("threadpoolctl")
    import scipy.linalg  # noqa: F401 -- a second BLAS, as the SciPy references load it

    seen: dict = {}
    with threadpoolctl.threadpool_limits(outside):  # what the calls would see without the runner's pinning
        assert set(_pool_threads(None).values()) == {outside}
        row = run_case(_pinned_case(seen), out=io.StringIO(), threads=threads)
    assert seen["ref"] and set(seen["ref"].values()) == {threads}
    assert set(seen["ours"].values()) == {threads}
    assert row["threads"] == threads


def test_header_names_the_cpu_and_the_blas(monkeypatch, tmp_path, capsys):
    pytest.importorskip("threadpoolctl")
    from battctl import get_num_threads, set_num_threads
    from battctl.bench.header import cpu_model

    toy = Case("toy", "sum of a vector", lambda: {"x": np.arange(100.0)}, lambda i: i["x"].sum(), repeats=1)
    monkeypatch.setattr(runner, "discover", lambda: {"toy": toy})
    before = get_num_threads()
    try:
        assert runner.main(["toy", "--json", str(tmp_path / "b.json")]) == 0
    finally:
        set_num_threads(before)
    text = capsys.readouterr().out
    cpu = cpu_model()
    assert cpu and cpu != "unknown"
    assert f"CPU: {cpu}; " in text and "logical cores" in text
    blas = [line for line in text.splitlines() if line.strip().startswith("BLAS: ")]
    assert blas and all("num_threads" in line and "-> 1 when pinned" in line for line in blas)
    assert "SUNDIALS: battctl built against" in text and "numpy " in text and "scipy " in text
    data = json.loads((tmp_path / "b.json").read_text())
    head = data["header"]
    assert head["cpu"] == cpu and head["threads"] == 1 and data["cases"][0]["case"] == "toy"
    pools = [p for p in head["pools"] if p["user_api"] == "blas"]
    assert pools and all(p["internal_api"] and p["num_threads_pinned"] == 1 for p in pools)
    assert all(k in pools[0] for k in ("version", "threading_layer", "architecture", "num_threads"))
    assert head["sundials"]["battctl_built_major"] >= 6


def test_both_sides_are_timed_in_alternation():
    """A slow minute falls on both sides: after the warm-ups the timed calls alternate, the first
    of a round turning from round to round, and a side with fewer repeats is spread over the
    rounds instead of bunched at one end."""
    calls: list = []
    case = Case("alt", "records its calls", lambda: {}, lambda i: calls.append("ours"),
                {"ref": lambda i: calls.append("ref")}, repeats=4, ref_repeats=2)
    row = run_case(case, out=io.StringIO(), threads=1)
    assert calls == ["ours", "ref"] + ["ours", "ref", "ours", "ref", "ours", "ours"]
    assert len(row["ours_times_s"]) == 4 and len(row["references"]["ref"]["times_s"]) == 2
    calls.clear()
    runner.time_interleaved({"a": lambda i: calls.append("a"), "b": lambda i: calls.append("b")}, {},
                            {"a": 3, "b": 3}, {"a": False, "b": False})
    assert calls == ["a", "b", "b", "a", "a", "b"]


def test_a_reference_that_cannot_import_is_skipped_and_battctl_still_timed():
    def missing(_inputs):
        raise ImportError("no module named 'elsewhere'")

    for warm in (True, False):
        case = Case("skip", "one reference missing", lambda: {}, lambda i: 1, {"gone": missing, "here": lambda i: 2},
                    repeats=3, ref_warmup=warm)
        text = io.StringIO()
        row = run_case(case, out=text, threads=1)
        assert row["references"]["gone"] == {"skipped": "no module named 'elsewhere'"}
        assert len(row["ours_times_s"]) == 3 and len(row["references"]["here"]["times_s"]) == 3
        assert "gone" in text.getvalue() and "skipped" in text.getvalue()


def test_drive_instants_coincide_on_both_sides():
    rng = np.random.default_rng(3)
    prof = np.repeat(rng.uniform(-4.6, 6.9, 6), rng.integers(1, 4, 6))  # piecewise constant, some levels held
    n = len(prof)
    t_knots, i_knots = zoh_knots(prof)
    sampled = drive_times(n)
    # PyBaMM stops (t_eval = the knots) and is sampled at every instant battctl reports ...
    assert np.all(np.isin(sampled, t_knots))
    # ... where its current is still the one battctl held over the step ending there (not the next one)
    np.testing.assert_array_equal(np.interp(sampled, t_knots, i_knots), prof)
    np.testing.assert_array_equal(np.interp(sampled - 0.5, t_knots, i_knots), prof)
    # each change is a ramp between two stop points, after the instant
    ramp = t_knots[2::2] - t_knots[1:-1:2]
    assert np.all((ramp > 0) & (ramp < 1e-5))
    # battctl's own run reports exactly those instants, one voltage per step
    inp = _setup(MESH_PETLION, 1e-4, 1e-6, False, same_cell=True)
    inp["profile"] = prof
    ours = _ours_drive(inp)
    np.testing.assert_array_equal(ours["t"], sampled)
    assert len(ours["V"]) == n and np.all(np.isfinite(ours["V"]))


def test_a_different_cell_is_labelled_not_comparable(capsys):
    ours = {"t": np.linspace(0.0, 100.0, 11), "V": np.linspace(3.4, 3.2, 11), "setup_s": 1e-3}
    other = {"t": ours["t"], "V": ours["V"] + 0.05, "setup_s": 1.0}
    same = _check("match")(ours, {PYBAMM_SAME: other})
    assert "RMS dV 50.000 mV" in same and "same cell" in same
    prada = _check("1c")(ours, {PYBAMM_PRADA: other})
    assert "not comparable (different cell)" in prada and "RMS dV" not in prada
    from battctl.bench import discover

    case = discover()["dfn_1c"]
    assert case.ref_notes == {PYBAMM_PRADA: DIFFERENT_CELL}
    toy = Case("toy", "toy", lambda: {}, lambda i: 1, {"ref": lambda i: 1}, ref_notes={"ref": "different cell"},
               repeats=1)
    row = run_case(toy, out=io.StringIO(), threads=1)
    assert row["references"]["ref"]["note"] == "different cell"
    # every other PyBaMM comparison is on the same cell: battctl's exported, or PyBaMM's Chen2020 imported
    from battctl.bench.case_chen2020 import PYBAMM_CHEN

    assert {name for c in discover().values() for name in c.references if "pybamm" in name} == {
        PYBAMM_SAME, PYBAMM_PRADA, PYBAMM_CHEN}
    assert [c.name for c in discover().values() if PYBAMM_PRADA in c.references] == ["dfn_1c"]


def test_dfn_tol_is_listed_and_runs_itself(capsys):
    assert runner.main(["--list"]) == 0
    listed = [line.split()[0] for line in capsys.readouterr().out.splitlines() if line.strip()]
    assert "dfn_tol" in listed
    from battctl.bench import discover
    from battctl.bench.case_dfn_tol import RTOLS, TIGHT

    case = discover()["dfn_tol"]
    assert case.run is not None and RTOLS == (1e-4, 1e-5, 1e-6, 1e-7, 1e-8)
    assert TIGHT[0] == ("bdf", 1e-10, 1e-12)


def test_pybamm_gets_finite_volumes_in_the_particles():
    pybamm = pytest.importorskip("pybamm")
    from battctl.params.pybamm_export import pybamm_fv_discretisation

    model = pybamm.lithium_ion.DFN()
    kw = pybamm_fv_discretisation(model)
    for domain in ("negative particle", "positive particle"):
        assert kw["submesh_types"][domain] is pybamm.Uniform1DSubMesh
        assert type(kw["spatial_methods"][domain]) is pybamm.FiniteVolume
    for domain in ("negative electrode", "separator", "positive electrode"):
        assert kw["submesh_types"][domain] is model.default_submesh_types[domain]
    assert set(kw["submesh_types"]) == set(model.default_submesh_types)


def test_scaling_times_battctl_on_more_threads_with_them_in_force(capsys):
    """--scaling N: battctl's side runs again with N kernel threads (the knob it reads) and the speed-up is
    the ratio of the two medians; the knob is restored afterwards."""
    import battctl

    seen = []

    def ours(_inputs):
        seen.append(battctl.get_num_threads())
        return 0

    before = battctl.get_num_threads()
    row = run_case(Case("knob", "reads the thread knob", lambda: {}, ours, repeats=2), threads=1, scaling=2,
                   out=io.StringIO())
    assert set(seen[:3]) == {before} and set(seen[3:]) == {2}   # warm-up + 2 timed calls each
    assert battctl.get_num_threads() == before
    assert row["scaling"]["threads"] == 2
    assert row["scaling"]["speedup"] == pytest.approx(row["ours_median_s"] / row["scaling"]["median_s"])
    with pytest.raises(SystemExit):
        runner.main(["--scaling", "0", "interp4d"])
    assert "--scaling: expected a positive number of threads" in capsys.readouterr().err
