"""Value checks on a notebook's printed output (quick mode or full): structural facts and independent
references that a wrong result would break, beside the test that the lines were printed at all."""
from __future__ import annotations

import re

import numpy as np

#: EPA's published schedule distances [km] (40 CFR 86 App. I, 600 Subpart B App. I: UDDS 7.45 mi, HWFET
#: 10.26 mi, US06 8.01 mi, FTP-75 11.04 mi, SC03 3.58 mi, LA92 9.82 mi).
EPA_KM = {"udds": 11.99, "hwfet": 16.51, "us06": 12.89, "ftp75": 17.77, "sc03": 5.76, "la92": 15.80}


def ch2_drive_cycles(text: str) -> None:
    for name, km in EPA_KM.items():
        got = [float(m) for m in re.findall(rf"(?m)^{name}\s+\d+ s\s+([\d.]+) km", text)]
        assert got and abs(got[0] - km) / km < 0.005, f"{name}: {got} km vs EPA {km} km"
    ks = float(re.search(r"KS distance to NHTS = ([\d.]+)", text).group(1))
    assert 0.0 < ks < 0.25, ks                                 # the fitted stop law follows NHTS


def ch2_models(text: str) -> None:
    rd, rc = (float(x) for x in re.search(r"R at SOC 0.5: ([\d.]+) mOhm \(discharge\), ([\d.]+) mOhm", text).groups())
    assert 10 < rd < 100 and abs(rd - rc) / rd < 0.1, (rd, rc)   # one cell, one resistance in both directions
    rms = float(re.search(r"ECM vs DFN on UDDS: RMS ([\d.]+) mV", text).group(1))
    assert rms < 60.0, rms
    infl = float(re.search(r"inflection SOC \(concave -> convex\): ([\d.]+)", text).group(1))
    infl_b = float(re.search(r"map \(b\) inflection SOC: ([\d.]+)", text).group(1))
    assert 0.0 < infl < 1.0 and infl_b == infl                 # the rest curve is the same OCP in both maps
    assert float(re.search(r"map \(a\) max \|rate\| for I >= 0: ([\d.e+-]+)", text).group(1)) == 0.0


def ch3_phev_sdp(text: str) -> None:
    # the cost per 100 km times the distance is the cost: 2 x FTP-72 = 2 x 11.99 km
    blocks = re.findall(r"energy_cost_usd \[USD\]\s+([\d.]+)\s+([\d.]+)\s*\nusd_per_100km \[USD/100km\]\s+"
                        r"([\d.]+)\s+([\d.]+)", text)
    assert blocks
    cb, cc, pb, pc = (float(x) for x in blocks[0])
    assert abs(cb - pb * 0.2398) < 0.002 and abs(cc - pc * 0.2398) < 0.002, blocks[0]
    betas = [float(x) for x in re.search(r"net generation \(grid energy < 0\) for beta in \[([\d., ]+)\]",
                                         text).group(1).split(",")]
    even = float(re.search(r"break-even ([\d.]+)", text).group(1))
    assert all(b < even for b in betas), (betas, even)        # net generation only below the break-even price


def ch3_battery_size(text: str) -> None:
    table = {int(k): float(v) for k, v in re.findall(r"(?m)^\s*(\d+) kWh\s+[\d.]+\s+[\d.]+\s+(-?[\d.]+) \+- ", text)}
    ecm = {int(k): float(v) for k, v in re.findall(r"(\d+) kWh: saving ECM\s+(-?[\d.]+) %", text)}
    assert table and ecm and table == ecm, (table, ecm)        # the same runs, reported twice
    a, b = (float(x) for x in re.search(r"saving falls from (-?[\d.]+) % \(\d+ kWh\) to (-?[\d.]+) %", text).groups())
    sizes = sorted(table)
    assert np.isclose(a, round(table[sizes[0]], 1)) and np.isclose(b, round(table[sizes[-1]], 1)), (a, b, table)


def ch3_health(text: str) -> None:
    for kind in ("film", "Ah"):
        m = re.search(rf"{kind} Pareto: best alpha ([\d.]+) \(bootstrap 5-95 %: ([\d.]+)-([\d.]+);", text)
        best, lo, hi = (float(x) for x in m.groups())
        assert 0.0 <= lo <= best <= hi <= 1.0, (kind, best, lo, hi)
    k, n = (int(x) for x in re.search(r"best alpha unchanged in (\d+) of (\d+) variants", text).groups())
    assert 0 <= k <= n
    ours, thesis, pct = re.search(r"film x1e12 = ([\d.]+) vs the thesis's ([\d.]+) \((-?\d+) %\)", text).groups()
    assert abs(100 * (float(ours) / float(thesis) - 1) - int(pct)) <= 1, (ours, thesis, pct)


def ch4_parallel_pack(text: str) -> None:
    miss = float(re.search(r"every scheme ends within ([\d.e+-]+) SOC of the target", text).group(1))
    assert miss < 1e-4, miss
    rows = re.findall(r"(?m)^(standard|ddp|heuristic)\s+([\d.e+-]+) \(\s*[\d.]+\)\s+([\d.]+) %", text)
    c = {s: (float(v), float(r)) for s, v, r in rows[:3]}
    for s in ("ddp", "heuristic"):   # the printed reduction is the printed film against the standard's
        assert abs(100 * (1 - c[s][0] / c["standard"][0]) - c[s][1]) < 0.1, (s, c)


CHECKS = {"ch2_drive_cycles.ipynb": ch2_drive_cycles, "ch2_models.ipynb": ch2_models,
          "ch3_phev_sdp.ipynb": ch3_phev_sdp, "ch3_battery_size.ipynb": ch3_battery_size,
          "ch3_health.ipynb": ch3_health, "ch4_parallel_pack.ipynb": ch4_parallel_pack}
