"""Shared fixtures: where the reference data of ../shared lives (tests skip cleanly without it)."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def shared_dir() -> Path | None:
    """The shared reference folder: $BATTCTL_SHARED, else ../shared next to the checkout."""
    env = os.environ.get("BATTCTL_SHARED")
    cands = [Path(env)] if env else []
    cands += [REPO.parent / "shared", REPO.parent.parent / "shared"]
    for c in cands:
        if (c / "data").is_dir():
            return c
    return None


#: True when the tests run under a preloaded AddressSanitizer runtime (``make sanitize-test``),
#: where matplotlib's ft2font (C++ exceptions) aborts the interpreter.
UNDER_ASAN = "libasan" in os.environ.get("LD_PRELOAD", "")


def pytest_collection_modifyitems(config, items):
    """Tests marked ``plots`` render with matplotlib: skipped under ASan (see UNDER_ASAN)."""
    if not UNDER_ASAN:
        return
    skip = pytest.mark.skip(reason="matplotlib's ft2font aborts under a preloaded ASan runtime")
    for item in items:
        if "plots" in item.keywords:
            item.add_marker(skip)


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """``shared/data``; the test is skipped where the folder is absent."""
    d = shared_dir()
    if d is None:
        pytest.skip("../shared/data is not present (reference data only)")
    return d / "data"


@pytest.fixture(scope="module")
def prob():
    """The coarse PHEV problem (shared by the closed-loop, controller and result-table tests)."""
    from battctl.phev.problem import PHEVGrid, build_problem

    return build_problem(grid=PHEVGrid.coarse())


@pytest.fixture(scope="module")
def blended(prob):
    """The blended policy on :func:`prob` and its solve result."""
    from battctl.phev.problem import CostSpec

    return prob.solve(CostSpec("blended"))


@pytest.fixture(scope="session")
def reproduce_quick_run(tmp_path_factory):
    """One ``battctl reproduce --quick --gallery OUT/gallery`` run per session (about 90 s on 2 cores), shared
    by the report's tests and the gallery's: ``OUT/report/``, ``OUT/run_log.json``, ``OUT/gallery/``."""
    import warnings

    from battctl.cli import main

    out = tmp_path_factory.mktemp("reproduce")
    with warnings.catch_warnings():       # a checkout with edits: the gallery warns that its commit is dirty
        warnings.filterwarnings("ignore", message="report: made from", category=UserWarning)
        assert main(["reproduce", "--quick", "--out", str(out), "--no-progress", "--gallery", str(out / "gallery")]) == 0
    return out
