"""The seed case with disc water and with SPH water, side by side.

    python benchmarks/seed_sph.py --spacing 5 2.5 [--duration 60] [--disc results/seed.h5]

Runs examples/reservoir_rockfall.json (disc water; or reads --disc, a result of it) and
examples/reservoir_rockfall_sph.json at each SPH spacing (ft), and prints for each: when the
bulk of the wave reaches the shore toe (the gauge at x = 1000 ft, 100 ft before the right
bank meets the shore: the first time its elevation passes 2 ft; a disc or spray particle does
not move a gauge) and the cliff (its first load), the maximum run-up and inundation, the
cliff's peak force, normal impulse and design check, the energy balance error and the wall
time. The paper says the wave reaches the cliff "around t = 19 s".
"""

from __future__ import annotations

import argparse
import json
import math
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

import tsunami2d

ROOT = Path(__file__).resolve().parents[1]
ARRIVAL_FT = 2.0  # elevation that marks the wave's arrival at a gauge, ft


def summarise(path: Path, wall: float) -> dict[str, Any]:
    r = tsunami2d.open_result(path).in_units("US")
    out: dict[str, Any] = {"status": r.status, "wall time (s)": wall}
    g = r.gauges
    if g is not None:
        k = int(np.argmin(np.abs(g.x - 1000.0)))
        up = np.flatnonzero(np.nan_to_num(g.elevation[:, k], nan=0.0) > ARRIVAL_FT)
        out["wave at x = 1000 ft (s)"] = float(g.time[up[0]]) if up.size else math.nan
        out["max at x = 1000 ft (ft)"] = float(np.nanmax(g.elevation[:, k]))
    ru = r.runup.get("right_shore")
    if ru is not None:
        out["max run-up (ft)"] = ru.max_elevation
        out["at (s)"] = ru.time_of_max_elevation
        out["max inundation (ft)"] = ru.max_inundation
    rec = r.summary.get("recorders", {})
    cliff = rec.get("walls/cliff", {})
    if cliff:
        lbf = 1.0 / 14.5939  # N/m -> lbf/ft
        out["cliff first loaded (s)"] = cliff.get("time_of_first_load")
        out["cliff peak force (lbf/ft)"] = cliff.get("peak_normal_force", math.nan) * lbf
        out["cliff peak at (s)"] = cliff.get("time_of_peak_normal_force")
        out["cliff impulse (lbf s/ft)"] = cliff.get("impulse_normal", math.nan) * lbf
        d = cliff.get("design_check") or {}
        out["sliding FS min"] = d.get("min_sliding_factor")
        out["overturning FS min"] = d.get("min_overturning_factor")
    e = rec.get("energy", {})
    out["energy error (%)"] = 100 * e.get("max_balance_error_fraction", math.nan)
    out["warnings"] = r.summary.get("warnings", [])
    return out


def run(scene: dict[str, Any], out: Path) -> float:
    t0 = time.perf_counter()
    tsunami2d.simulate(scene, out)
    return time.perf_counter() - t0


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--spacing", type=float, nargs="+", default=[5.0, 2.5])
    p.add_argument("--duration", type=float, default=60.0)
    p.add_argument("--disc", type=Path, help="a result of examples/reservoir_rockfall.json")
    a = p.parse_args()
    rows: dict[str, dict[str, Any]] = {}
    with tempfile.TemporaryDirectory() as d:
        if a.disc is not None:
            rows["disc water"] = summarise(a.disc, math.nan)
        else:
            sc = json.loads((ROOT / "examples/reservoir_rockfall.json").read_text())
            sc["run"]["duration"] = a.duration
            out = Path(d) / "disc.h5"
            rows["disc water"] = summarise(out, run(sc, out))
        for dp in a.spacing:
            sc = json.loads((ROOT / "examples/reservoir_rockfall_sph.json").read_text())
            sc["bodies"][0]["sph"]["spacing"] = dp
            sc["run"]["duration"] = a.duration
            out = Path(d) / f"sph_{dp:g}.h5"
            try:
                wall = run(sc, out)
            except tsunami2d.NumericalInstability as exc:
                print(f"SPH dp = {dp:g} ft: {exc}")
                wall = math.nan
            rows[f"SPH dp = {dp:g} ft"] = summarise(out, wall)
    keys = [k for k in next(iter(rows.values())) if k != "warnings"]
    print(f"{'':28s}" + "".join(f"{n:>20s}" for n in rows))
    for k in keys:
        vals = [rows[n].get(k) for n in rows]
        cells = [f"{v:>20.4g}" if isinstance(v, float) else f"{v!s:>20s}" for v in vals]
        print(f"{k:28s}" + "".join(cells))
    for n, r in rows.items():
        for w in r["warnings"]:
            print(f"{n}: {w}")


if __name__ == "__main__":
    main()
