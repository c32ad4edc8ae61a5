"""Re-key battctl's shipped tables after a change to a parameter object that leaves every value alone.

The shipped film maps, ECM and DFN feasibility table carry the cache key of the parameters they were
built from; a new (defaulted) field of ``CellParameters`` changes that key although no number changes.
Rebuilding them costs tens of CPU-minutes.  This script instead recomputes a sample of each table with
the current code -- two SOC rows of every film map and of the feasibility table, the pulse
resistances at three SOCs of the ECM -- and writes the current key (and the current parameters in the
metadata) only if every recomputed value equals the shipped one bitwise.  Any difference aborts:
then the table must be rebuilt with its module's ``_main``.

Usage: ``python tools/rekey_shipped.py`` (from the repository root).
"""
from __future__ import annotations

import sys

import numpy as np

from battctl import cache
from battctl.aging import build as fm
from battctl.cell import identify as idf
from battctl.params import A123_MOURA2011, SEI_BASHASH2011, SEI_RAMADASS2004
from battctl.vehicle import dfn_feasibility as feas


def _same(a, b) -> bool:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return a.shape == b.shape and bool(np.all((a == b) | (np.isnan(a) & np.isnan(b))))


def _rewrite(path, arrays, meta, key) -> None:
    meta = dict(meta, cache_key=key, cell=A123_MOURA2011)
    cache.save(path, arrays, meta)
    print(f"re-keyed {path.name}: {key[:12]}")


def main() -> int:
    bad = []
    s, c = fm.default_grids()
    for v in fm.VARIANTS:
        path = fm.SHIPPED / f"film_map_{v}.npz"
        arrays, meta = cache.load(path)
        sei = SEI_BASHASH2011 if v == "bashash2011" else SEI_RAMADASS2004
        opts = fm.MapOptions()
        # no_rest_discharge's rows are post-processed from the dfn variant's (checked through it)
        for k in () if v == "no_rest_discharge" else (7, 29):
            row = fm.film_rate_row(s[k], currents_A=c, cell=A123_MOURA2011, sei=sei, options=opts)
            if not _same(row["rate_m_s"], arrays["rate_m_s"][k]):
                bad.append(f"{path.name} row {k}")
        if not bad:
            _rewrite(path, arrays, meta, cache.key(fm.MAP_ALGORITHM, v, A123_MOURA2011, sei, opts, s, c))
    path = idf._shipped_path()
    arrays, meta = cache.load(path)
    soc = np.linspace(0.0, 1.0, 41)
    for k in (5, 20, 35):
        r = idf.pulse_resistance(soc[k], cell=A123_MOURA2011, sei=SEI_RAMADASS2004, options=idf.ECMOptions())
        for name in ("r_discharge_ohm", "r_charge_ohm"):
            if not _same(r[name], arrays[name][k]):
                bad.append(f"{path.name} {name} at SOC {soc[k]}")
    if not bad:
        _rewrite(path, arrays, meta, cache.key(idf.ECM_ALGORITHM, A123_MOURA2011, SEI_RAMADASS2004, idf.ECMOptions(), soc))
    path = feas._shipped_path()
    arrays, meta = cache.load(path)
    for k in (10, 80):
        row = feas.feasibility_row(arrays["soc_grid"][k], powers_W=arrays["power_grid_W"], cell=A123_MOURA2011,
                                   sei=SEI_RAMADASS2004, dt_s=1.0, i_max_discharge_A=70.0, i_max_charge_A=10.0,
                                   dfn=feas.DFNOptions(), shortcut=True)
        if not (_same(row["reason"], arrays["reason"][k]) and _same(row["current_A"], arrays["current_A"][k])):
            bad.append(f"{path.name} row {k}")
    if not bad:
        _rewrite(path, arrays, meta, feas._default_key())
    if bad:
        print("values differ, rebuild instead:", *bad, sep="\n  ")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
