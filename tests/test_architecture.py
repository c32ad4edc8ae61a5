"""The layering of ARCHITECTURE.md, checked on the source: each battctl package imports only the
packages its line allows (lazy imports inside functions included), and the C kernels include no
Python header and only files of their own layer or below."""
from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PKG = ROOT / "battctl"

FOUNDATIONS = {"battctl", "_core", "errors", "_validate", "_threads", "_units", "_frames", "cache", "interp", "ida_check",
               "sweep", "_progress", "_wording"}
ALLOWED = {
    "params": set(),
    "cell": {"params"},
    "aging": {"params", "cell"},
    "cycles": set(),
    "pack": {"params", "cell", "aging"},
    "vehicle": {"params", "cell", "aging", "pack", "cycles"},
    "dp": set(),
    "phev": {"params", "cell", "aging", "cycles", "pack", "vehicle", "dp"},
    "switching": {"params", "cell", "aging", "pack", "dp"},
    "slow": {"params", "cell", "aging", "cycles", "pack", "vehicle", "dp"},
    "reproduce": {"params", "cell", "aging", "cycles", "pack", "vehicle", "dp", "phev", "switching"},
    "studies": {"params", "cell", "aging", "cycles", "pack", "vehicle", "dp", "phev", "switching"},
}
# (importer module, imported package): the one sanctioned exception, with its reason
EXCEPTIONS = {("battctl.vehicle.powersplit", "slow"): "Powertrain.transition_numpy runs the NumPy twin for tests"}
FREE = {"bench", "demo", "cli"}   # the console script and the runner may use anything


def _module_name(path: Path) -> tuple[str, bool]:
    parts = path.relative_to(ROOT).with_suffix("").parts
    if parts[-1] == "__init__":
        return ".".join(parts[:-1]), True
    return ".".join(parts), False


def _package(mod: str) -> str:
    parts = mod.split(".")
    return "battctl" if len(parts) == 1 else parts[1]


def _imports(path: Path):
    mod, is_pkg = _module_name(path)
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] == "battctl":
                    yield a.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = mod.split(".") if is_pkg else mod.split(".")[:-1]
                base = base[:len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != "battctl":
                continue
            for a in node.names:  # "from .. import cache" imports the module battctl.cache
                sub = f"{target}.{a.name}"
                is_module = (ROOT / Path(*sub.split("."))).with_suffix(".py").exists() or \
                    (ROOT / Path(*sub.split("."))).is_dir()
                yield sub if is_module else target


def _violations():
    bad = []
    for path in sorted(PKG.rglob("*.py")):
        mod, _ = _module_name(path)
        src = _package(mod)
        if src in FREE or src in FOUNDATIONS and src != "battctl":
            allowed = None if src in FREE else FOUNDATIONS
        else:
            allowed = None if src == "battctl" else FOUNDATIONS | ALLOWED[src] | {src}
        for target in _imports(path):
            dst = _package(target)
            if allowed is not None and dst not in allowed and (mod, dst) not in EXCEPTIONS:
                bad.append(f"{mod} imports {target}")
    return bad


def test_python_packages_import_only_their_layers():
    assert _violations() == []


def test_the_rules_can_fail(tmp_path, monkeypatch):
    """A dp module importing phev is caught (the check is not vacuous)."""
    fake = PKG / "dp" / "_layering_probe.py"
    fake.write_text("from ..phev import costs\n")
    try:
        assert _violations() == ["battctl.dp._layering_probe imports battctl.phev.costs"]
    finally:
        fake.unlink()


C_LAYERS = {  # folder -> folders its files may include (besides its own)
    "core": set(),
    "interp": {"core"},
    "dfn/model": {"core"},
    "dfn/sim": {"core", "dfn/model"},
    "dfn/bdf": {"core", "dfn/model", "dfn/sim"},
    "dfn/parallel": {"core", "dfn/model", "dfn/sim"},
    "vehicle": {"core"},
    "dp": {"core", "interp"},
    "cycles": {"core"},
    "selftest": {"core"},
    "phev": {"core", "interp", "dp", "vehicle", "dfn/model", "dfn/sim"},
}


@pytest.mark.parametrize("folder", sorted(C_LAYERS))
def test_c_kernels_include_only_lower_layers_and_no_python(folder):
    allowed = C_LAYERS[folder] | {folder}
    files = sorted((ROOT / "csrc" / folder).glob("*.[ch]"))
    assert files
    for f in files:
        for inc in re.findall(r'#include\s+"([^"]+)"', f.read_text()):
            assert inc.rsplit("/", 1)[0] in allowed, f"{f.relative_to(ROOT)} includes {inc}"
        assert "Python.h" not in f.read_text() and "numpy/" not in f.read_text(), f


def test_no_source_file_is_over_600_lines():
    long = []
    for pattern in ("csrc/**/*.[ch]", "battctl/**/*.py", "tests/**/*.py", "tests/c/*.[ch]"):
        for f in ROOT.glob(pattern):
            n = len(f.read_text().splitlines())
            if n > 600:
                long.append(f"{f.relative_to(ROOT)}: {n}")
    assert long == []
