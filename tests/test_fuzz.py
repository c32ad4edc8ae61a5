"""The fuzz suite (issue 16): every battctl._core function under hostile arguments, each case in a child
process (tests/fuzz_harness.py says how).  Every run tries every single-argument mutation of every
function (about 9,000 cases: each argument x each of the 40 hostile values) and a fixed-seed set of
random double mutations per function: 20 in ``make test`` (about 30 s in all), BATTCTL_FUZZ_EXAMPLES
(default 2,000) under ``make fuzz`` and ``make sanitize-fuzz``."""
from __future__ import annotations

import itertools
import os

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

import fuzz_harness as F  # noqa: E402
from fuzz_public import PUBLIC_LABELS  # noqa: E402
from fuzz_slow import DRAWS, SLOW_LABELS, specs_for  # noqa: E402

FULL = os.environ.get("BATTCTL_FUZZ") == "full"


@pytest.fixture(scope="module")
def runner(tmp_path_factory):
    os.environ.setdefault("BATTCTL_CACHE", str(tmp_path_factory.mktemp("fuzzcache")))
    r = F.Runner(timeout=120.0)
    yield r
    r.close()


@pytest.fixture(scope="module")
def slow_runner(tmp_path_factory):
    """A worker that also holds the slow entry points (fuzz_slow.py), built once (about 30 s)."""
    os.environ.setdefault("BATTCTL_CACHE", str(tmp_path_factory.mktemp("fuzzcache")))
    r = F.Runner(timeout=120.0, slow_dir=str(tmp_path_factory.mktemp("fuzzslow")))
    yield r
    r.close()


def test_every_core_function_is_covered(runner):
    from battctl import _core

    funcs = {n for n in dir(_core) if callable(getattr(_core, n)) and not n.startswith("_")}
    assert funcs == set(F.CORE_PARAMS) == set(runner.targets)


@pytest.mark.parametrize("target", sorted(F.CORE_PARAMS))
def test_recorded_call_is_valid(runner, target):
    """The unmutated call, as the public API makes it, returns a result."""
    out = runner.run(target)
    assert out.kind == "ok", F.acceptable(target, out)


def _single_cases(runner, target):
    return [(target, [(p, s)]) for p, s in itertools.product(range(runner.targets[target]), F.SPECS)]


@pytest.mark.parametrize("target", sorted(F.CORE_PARAMS))
def test_single_hostile_arguments(runner, target):
    bad = []
    for tgt, muts in _single_cases(runner, target):
        why = F.acceptable(tgt, runner.run(tgt, muts))
        if why:
            bad.append(f"{tgt} {muts}: {why}")
    assert not bad, "\n".join(bad[:20]) + (f"\n... {len(bad)} in all" if len(bad) > 20 else "")


@pytest.mark.parametrize("target", sorted(F.CORE_PARAMS))
def test_double_hostile_arguments(runner, target):
    n = runner.targets[target]
    if n == 0:
        pytest.skip("no arguments")
    mutation = st.tuples(st.integers(0, n - 1), st.sampled_from(F.SPECS))

    @settings(max_examples=F.n_examples(2000 if FULL else 20), derandomize=True, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(st.lists(mutation, min_size=2, max_size=2))
    def case(muts):
        why = F.acceptable(target, runner.run(target, muts))
        assert why is None, f"{target} {muts}: {why}"

    case()


def _hostile_keywords(runner, label, specs=lambda name: F.SPECS):
    """The valid call of ``label`` is ok, and each of its keywords replaced by each of ``specs(keyword)``
    gives a result or a documented exception that names a parameter."""
    given, names = runner.public[label]
    names = names + [n for n in given if n not in names]   # option keywords (SDPSolver.solve's **options)
    out = runner.run_public(label)
    assert out.kind == "ok", F.acceptable(label, out, names)
    bad = []
    for name in given:
        for spec in specs(name):
            why = F.acceptable(label, runner.run_public(label, [(name, spec)]), names)
            if why:
                bad.append(f"{label} {name} <- {spec}: {why}")
    assert not bad, "\n".join(bad[:25]) + (f"\n... {len(bad)} in all" if len(bad) > 25 else "")


@pytest.mark.parametrize("label", sorted(PUBLIC_LABELS))
def test_public_entry_point_survives_hostile_keywords(runner, label):
    """Each keyword of each public entry point replaced by each hostile value: a result, or a documented
    exception that names the keyword."""
    _hostile_keywords(runner, label)


@pytest.mark.skipif(not FULL, reason="make fuzz only (BATTCTL_FUZZ=full): a valid call runs a study")
@pytest.mark.parametrize("label", [pytest.param(x, marks=pytest.mark.plots) if x in DRAWS else x
                                   for x in sorted(SLOW_LABELS)])
def test_slow_entry_point_survives_hostile_keywords(slow_runner, label):
    """The same for the slow drivers and the plots (fuzz_slow.py), on coarse options; a few keywords of
    the whole-study drivers get fewer hostile values (fuzz_slow.REDUCED says why)."""
    _hostile_keywords(slow_runner, label, lambda name: specs_for(label, name))


def _error_path(runner, target):
    """A mutation that makes target raise one of the allowed exceptions (its error path)."""
    for pos in range(runner.targets[target]):
        for spec in ("nan", "str", "empty", "neg", "none"):
            out = runner.run(target, [(pos, spec)])
            if out.kind == "raised" and out.exc in F.ALLOWED:
                return [(pos, spec)]
    return None


@pytest.mark.skipif(not os.path.exists("/proc/self/statm"), reason="needs /proc")
@pytest.mark.skipif("asan" in os.environ.get("LD_PRELOAD", ""), reason="ASan quarantines freed memory")
@pytest.mark.parametrize("target", sorted(F.CORE_PARAMS))
def test_memory_stays_flat(runner, target):
    """Up to 10^5 calls of each path (success and error), within a time budget per path (slow kernels make
    fewer calls): the worker's RSS after the first tenth grows by under 2 MB, so a leak of more than
    20 bytes a call (10^5 calls) or a few kB a call (the slowest) would fail."""
    budget = 3.0 if FULL else 0.6
    paths = {"success": []}
    err = _error_path(runner, target)
    if err is not None:
        paths["error"] = err
    for name, muts in paths.items():
        n, grown = runner.rss(target, muts, 100_000, budget)
        print(f"{target} {name}: {n} calls, RSS {grown / 2 ** 20:+.2f} MB")
        assert grown < 2 * 2 ** 20, f"{target} {name} path: RSS grew {grown / 2 ** 20:.1f} MB over {n} calls"


def test_case_count(runner):
    """Runs last: the suite tried at least 10^4 cases (and at least the single mutations otherwise)."""
    singles = sum(n for n in runner.targets.values()) * len(F.SPECS)
    print(f"fuzz: {runner.count} cases on {len(runner.targets)} functions; outcomes {dict(sorted(runner.outcomes.items()))}")
    assert runner.count >= (10_000 if FULL else singles), runner.count


@pytest.mark.skipif(not FULL, reason="make fuzz only")
def test_slow_case_count(slow_runner):
    """Runs after the slow entry points: what they gave (the numbers of tests/README.md's fuzz table)."""
    print(f"slow fuzz: {slow_runner.count} cases on {len(SLOW_LABELS)} entry points; outcomes "
          f"{dict(sorted(slow_runner.outcomes.items()))}")
    assert slow_runner.count >= len(SLOW_LABELS)
