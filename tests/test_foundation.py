"""The SUNDIALS link (closed-form DAE), the error convention, the CLI and the bench runner."""
from __future__ import annotations

import pickle
import subprocess
import sys

import numpy as np
import pytest

import battctl
from battctl import SolverError, ida_check
from battctl.cli import main as cli_main


@pytest.mark.parametrize("solver", ["dense", "band", "klu"])
def test_ida_matches_closed_form(solver):
    if solver == "klu" and not ida_check.have_klu():
        pytest.skip("this SUNDIALS build has no KLU")
    t = np.linspace(0.1, 12.0, 40)
    for rtol in (1e-6, 1e-9):
        res = ida_check.solve(t, k1=0.8, k2=0.3, y0=2.0, linear_solver=solver, rtol=rtol, atol=rtol * 1e-2)
        err = np.max(np.abs(res.y - ida_check.exact(t, 0.8, 0.3, 2.0)))
        # global error of a BDF solve stays within a modest multiple of the tolerance
        assert err < 50 * rtol * 2.0
        # the algebraic constraint holds to the Newton tolerance (IDA repaired the inconsistent guess)
        np.testing.assert_allclose(res.y.sum(axis=1), 2.0, rtol=0, atol=10 * rtol * 2.0)
        assert res.nsteps > 0


def test_tighter_tolerance_is_more_accurate():
    t = np.linspace(0.5, 10.0, 10)
    errs = [np.max(np.abs(ida_check.solve(t, rtol=r, atol=r * 1e-2).y - ida_check.exact(t, 0.8, 0.3, 1.0)))
            for r in (1e-4, 1e-7, 1e-10)]
    assert errs[0] > errs[1] > errs[2]


def test_sundials_version_is_the_one_the_build_found():
    """The compiled-in major equals the SUNDIALS_VERSION of the headers setup.py discovers now (a build
    against one SUNDIALS run with another's headers would differ)."""
    import importlib.util
    from pathlib import Path

    setup_py = Path(__file__).resolve().parents[1] / "setup.py"
    if not setup_py.exists():
        pytest.skip("not a source checkout")
    spec = importlib.util.spec_from_file_location("battctl_setup_probe", setup_py)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)  # defines functions only: setup() runs under __main__
    assert ida_check.sundials_major() == mod.find_sundials()["major"]


def test_solver_failure_keeps_the_partial_result():
    # with a tiny step budget per output interval, IDA stops part-way (IDA_TOO_MUCH_WORK)
    t = np.array([1.0, 2.0, 3.0, 1e4])
    with pytest.raises(SolverError, match="IDA_TOO_MUCH_WORK") as info:
        ida_check.solve(t, rtol=1e-10, atol=1e-12, max_steps=200)
    err = info.value
    assert 3.0 <= err.t_reached < 1e4
    done = t <= err.t_reached
    assert done[:3].all() and not done[3]
    # the rows solved before the failure are right; the rest stay zero
    np.testing.assert_allclose(err.partial[done], ida_check.exact(t[done], 0.8, 0.3, 1.0), atol=1e-7)
    np.testing.assert_array_equal(err.partial[~done], 0.0)


def test_impossible_tolerance_is_a_solver_error_not_a_crash():
    with pytest.raises(SolverError, match="IDACalcIC"):
        ida_check.solve([1.0, 2.0], rtol=1e-300, atol=1e-300)


def test_solver_error_pickles_with_its_attributes():
    e = SolverError("boom", 3.5, {"t": [1, 2]})
    e2 = pickle.loads(pickle.dumps(e))
    assert str(e2) == "boom" and e2.t_reached == 3.5 and e2.partial == {"t": [1, 2]}


@pytest.mark.parametrize("kwargs, word", [
    ({"k1": -1.0}, "k1"), ({"k2": 0.8}, "k2"), ({"rtol": 0.0}, "rtol"),
    ({"linear_solver": "lu"}, "linear_solver"), ({"k1": float("nan")}, "k1"),
])
def test_ida_check_bad_input(kwargs, word):
    with pytest.raises(ValueError, match=word):
        ida_check.solve([1.0, 2.0], **kwargs)
    with pytest.raises(ValueError, match="t"):
        ida_check.solve([2.0, 1.0])


def test_cli_help_and_info(capsys):
    with pytest.raises(SystemExit) as e:
        cli_main(["--help"])
    assert e.value.code == 0
    assert "demo" in capsys.readouterr().out
    assert cli_main(["info"]) == 0
    assert "SUNDIALS" in capsys.readouterr().out


def test_console_script_runs_demo():
    out = subprocess.run([sys.executable, "-m", "battctl.cli", "demo"], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    assert "IDA" in out.stdout and "interpolated" in out.stdout


def test_bench_runner_lists_and_times_a_case(capsys):
    from battctl.bench.runner import Case, run_case

    case = Case("toy", "sum of a vector", lambda: {"x": np.arange(1000.0)}, lambda i: i["x"].sum(),
                {"python sum": lambda i: sum(i["x"])}, lambda a, r: f"diff {abs(a - r['python sum'])}", repeats=3)
    row = run_case(case)
    assert row["ours_median_s"] > 0 and row["references"]["python sum"]["ratio"] > 0
    assert "toy" in capsys.readouterr().out
    from battctl.bench import discover

    assert "interp4d" in discover()


def test_version_is_the_package_metadata():
    """__version__ is what pip installed (the distribution metadata) and what pyproject.toml says."""
    import importlib.metadata
    from pathlib import Path

    tomllib = pytest.importorskip("tomllib")

    assert battctl.__version__ == importlib.metadata.version("battctl")
    pyproject = Path(__file__).resolve().parents[1] / "pyproject.toml"
    if pyproject.exists():
        assert battctl.__version__ == tomllib.loads(pyproject.read_text())["project"]["version"]
