"""What accuracy costs: reference cases swept over resolution, time-step factor and stiffness.

Each point runs in its own process (so its peak memory is its own) one after another (never
two at once on this 2-core machine), and records the error against the reference, wall time,
discs or SPH particles, steps and peak resident memory. Writes docs/accuracy_sweep.md (tables,
observed convergence orders), docs/accuracy_sweep.json and docs/accuracy_pareto.png (error
against wall time), which docs/accuracy.md summarises.

    python benchmarks/accuracy_cost.py            # the full sweep (about 15 min here)
    python benchmarks/accuracy_cost.py --quick    # one point per case, to check it runs
    python benchmarks/accuracy_cost.py --only sph # the SPH points only (disc rows kept)
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import subprocess
import sys
import time
from typing import Any

ROOT = pathlib.Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"

# One point: (case, builder kwargs). The error measure of each case is named in ERRORS.
SWEEP: list[tuple[str, dict[str, Any]]] = [
    *[("dam_break", {"width_over_radius": n, "packing": "fluid"}) for n in (10, 20, 40)],
    ("dam_break", {"width_over_radius": 20, "packing": "fluid", "safety_factor": 0.4}),
    ("dam_break", {"width_over_radius": 20, "packing": "fluid", "sound_ratio": 10}),
    ("dam_break", {"width_over_radius": 20, "packing": "fluid", "sound_ratio": 40}),
    ("dam_break", {"width_over_radius": 20, "packing": "polydisperse"}),
    ("dam_break", {"width_over_radius": 20, "packing": "hex"}),
    *[("ritter", {"depth_over_radius": n, "packing": "fluid"}) for n in (5, 10, 20, 40)],
    ("ritter", {"depth_over_radius": 10, "packing": "fluid", "safety_factor": 0.4}),
    ("ritter", {"depth_over_radius": 10, "packing": "fluid", "sound_ratio": 40}),
    ("ritter", {"depth_over_radius": 10, "packing": "polydisperse"}),
    ("ritter", {"depth_over_radius": 10, "packing": "hex"}),
    *[
        ("hydrostatics", {"depth_over_radius": n, "sound_ratio": 30.0, "seed": s})
        for n in (10, 15, 20, 40)
        for s in (0, 1)
    ],
    ("hydrostatics", {"depth_over_radius": 15, "sound_ratio": 20.0}),
    ("hydrostatics", {"depth_over_radius": 15, "sound_ratio": 60.0}),
    ("hydrostatics", {"depth_over_radius": 15, "packing": "polydisperse", "sound_ratio": 30.0}),
    ("hydrostatics", {"depth_over_radius": 15, "packing": "hex", "sound_ratio": 30.0}),
    ("seed", {"radius_scale": 1.0}),
    ("seed", {"radius_scale": 0.5}),
]

# The same cases with SPH water (tsunami2d.analysis.validation's model="sph": the same
# geometry and measurement), swept over the particle spacing; and SPH sloshing (disc water
# does not slosh, docs/accuracy.md).
SPH_SWEEP: list[tuple[str, dict[str, Any]]] = [
    *[("dam_break", {"model": "sph", "width_over_dp": n}) for n in (10, 20, 40)],
    *[("ritter", {"model": "sph", "depth_over_dp": n}) for n in (10, 20, 40)],
    *[("hydrostatics", {"model": "sph", "depth_over_dp": n}) for n in (20, 40, 80)],
    *[("celerity", {"model": "sph", "depth_over_dp": n}) for n in (10, 20)],
    *[("sloshing", {"depth_over_length": r, "h_over_dp": n}) for r in (0.5, 0.1) for n in (20, 40)],
]

#: The resolution parameter of each case, for the observed order of convergence.
RESOLUTION = {"width_over_radius", "depth_over_radius", "width_over_dp", "depth_over_dp",
              "h_over_dp"}  # fmt: skip

ERRORS = {
    "dam_break": "RMS of Z - Z_ref over Martin & Moyce's points (units of a)",
    "ritter": "|contour speed / Ritter - 1| + |dam depth / (4/9 h0) - 1|",
    "hydrostatics": "|thrust / (1/2 rho_b g h^2) - 1|",
    "celerity": "|speed of the half-height point / simple-wave speed - 1|",
    "sloshing": "|first-mode period / linear theory's - 1| (SPH only)",
    "seed": "none (no reference): run-up and cliff force reported",
}

CHILD = r"""
import json, math, resource, sys, time, pathlib, tempfile
import tsunami2d
from tsunami2d.analysis import validation as V
from tsunami2d.analysis import validation_sph as VS
case, kw = sys.argv[1], json.loads(sys.argv[2])
out = pathlib.Path(tempfile.mkdtemp()) / "r.h5"
if case == "seed":
    scene = json.loads((pathlib.Path(sys.argv[3]) / "examples/reservoir_rockfall.json").read_text())
    k = kw["radius_scale"]
    for b in scene["bodies"]:
        b["fill"]["radius"] *= k
    scene["outputs"].pop("frames", None)
else:
    build = {"dam_break": V.dam_break, "ritter": V.ritter_reservoir,
             "hydrostatics": V.hydrostatic_basin, "celerity": V.celerity_channel,
             "sloshing": VS.sloshing_scene}[case]
    scene = build(**kw)
t0 = time.perf_counter()
s = tsunami2d.simulate(scene, out)
wall = time.perf_counter() - t0
row = {"n_discs": s.n_discs, "n_sph": s.n_sph_particles, "steps": s.steps + s.turn_on_steps,
       "wall": wall, "compile": s.compile_time, "dt": s.dt}
if case == "seed":
    rec = s.recorders
    ru = [v for k2, v in rec.items() if k2.startswith("runup/")]
    wl = [v for k2, v in rec.items() if k2.startswith("walls/")]
    row["runup_ft"] = ru[0]["max_elevation"] / 0.3048 if ru else math.nan
    row["peak_wall_force_lbf_ft"] = wl[0]["peak_normal_force"] / 14.5939 if wl else math.nan
    row["error"] = math.nan
else:
    res = tsunami2d.open_result(out)
    if case == "dam_break":
        m = V.measure_dam_break(res)
        row["error"] = m.rms_error
    elif case == "ritter":
        m = V.measure_ritter(res)
        row["error"] = abs(m.contour_speed_ratio - 1) + abs(m.dam_depth_ratio - 1)
        row["speed_ratio"], row["depth_ratio"] = m.contour_speed_ratio, m.dam_depth_ratio
    elif case == "celerity":
        m = V.measure_celerity(res)
        row["error"] = abs(m.speed_ratio / m.reference_ratio - 1)
        row["speed_ratio"], row["reference_ratio"] = m.speed_ratio, m.reference_ratio
    elif case == "sloshing":
        import numpy as np
        T = VS.sloshing_period(np.asarray(res.gauges.time), np.asarray(res.gauges.elevation))
        ref = VS.linear_sloshing_period(1.0, kw["depth_over_length"])
        row["error"], row["period_ratio"] = abs(T / ref - 1), T / ref
    else:
        m = V.measure_hydrostatics(res)
        row["error"] = abs(m.thrust_ratio - 1)
        row["thrust_ratio"], row["profile_error"] = m.thrust_ratio, m.profile_error
row["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print("ROW " + json.dumps(row))
"""


def run_point(case: str, kw: dict[str, Any]) -> dict[str, Any]:
    """Run one point in a fresh process; returns its row (or an error row)."""
    env_cmd = [sys.executable, "-c", CHILD, case, json.dumps(kw), str(ROOT)]
    t0 = time.perf_counter()
    p = subprocess.run(env_cmd, capture_output=True, text=True, check=False)
    for line in p.stdout.splitlines():
        if line.startswith("ROW "):
            return {"case": case, "params": kw, **json.loads(line[4:])}
    tail = (p.stderr.strip().splitlines() or ["?"])[-1]
    return {"case": case, "params": kw, "failed": tail, "wall": time.perf_counter() - t0}


def order_of_convergence(rows: list[dict[str, Any]], key: str) -> float:
    """Slope of log(error) against log(resolution) over the rows that vary ``key`` only."""
    pts = [
        (math.log(r["params"][key]), math.log(r["error"]))
        for r in rows
        if "error" in r and r["error"] > 0 and math.isfinite(r["error"])
    ]
    if len(pts) < 2:
        return math.nan
    n = len(pts)
    mx = sum(p[0] for p in pts) / n
    my = sum(p[1] for p in pts) / n
    sxx = sum((p[0] - mx) ** 2 for p in pts)
    sxy = sum((p[0] - mx) * (p[1] - my) for p in pts)
    return -sxy / sxx if sxx > 0 else math.nan


def write_report(rows: list[dict[str, Any]]) -> None:
    """docs/accuracy_sweep.md (the measured tables) and docs/accuracy_pareto.png."""
    lines = ["# Accuracy against cost: measured sweep", ""]
    day = time.strftime("%Y-%m-%d")
    lines.append(
        f"Written by `python benchmarks/accuracy_cost.py` on this machine ({day}); one point "
        "at a time, each in its own process."
    )
    for case, what in ERRORS.items():
        sel = [r for r in rows if r["case"] == case]
        if not sel:
            continue
        lines += ["", f"## {case}", "", f"Error: {what}.", ""]
        lines.append(
            "| parameters | discs | SPH particles | steps | wall s (of it compile) | peak MB "
            "| error | extra |"
        )
        lines.append("|---|---|---|---|---|---|---|---|")
        for r in sel:
            if "failed" in r:
                lines.append(f"| {r['params']} | | | | | | failed: {r['failed']} | |")
                continue
            extra = {
                k: round(v, 3)
                for k, v in r.items()
                if k in ("thrust_ratio", "profile_error", "speed_ratio", "depth_ratio",
                         "reference_ratio", "period_ratio", "runup_ft",
                         "peak_wall_force_lbf_ft")
            }  # fmt: skip
            lines.append(
                f"| {json.dumps(r['params'])} | {r['n_discs']} | {r.get('n_sph', 0)} | "
                f"{r['steps']} | {r['wall']:.1f} ({r.get('compile', 0.0):.1f}) | "
                f"{r['peak_rss_mb']:.0f} | {r['error']:.3f} "
                f"| {extra} |"
            )
        key = {"dam_break": "width_over_radius", "ritter": "depth_over_radius",
               "hydrostatics": "depth_over_radius"}.get(case)  # fmt: skip
        if key:
            base = [
                r for r in sel
                if "failed" not in r and set(r["params"]) <= {key, "packing", "sound_ratio", "seed"}
                and r["params"].get("packing", "fluid") == "fluid"
                and r["params"].get("sound_ratio") in (None, 30.0)
            ]  # fmt: skip
            slope = order_of_convergence(base, key)
            lines += ["", f"Disc water: observed order of convergence in {key}: {slope:.2f}.", ""]
        for sph_key in ("width_over_dp", "depth_over_dp", "h_over_dp"):
            groups: dict[str, list[dict[str, Any]]] = {}
            for r in sel:
                if "failed" not in r and sph_key in r["params"]:
                    rest = {k: v for k, v in r["params"].items() if k != sph_key}
                    groups.setdefault(json.dumps(rest), []).append(r)
            for rest, grp in groups.items():
                if len(grp) > 1:
                    slope = order_of_convergence(grp, sph_key)
                    lines += ["", f"SPH {rest}: observed order of convergence in {sph_key}: "
                              f"{slope:.2f}.", ""]  # fmt: skip
    (DOCS / "accuracy_sweep.md").write_text("\n".join(lines) + "\n")
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return
    fig, ax = plt.subplots(figsize=(6, 4))
    for case in ("dam_break", "ritter", "hydrostatics", "celerity", "sloshing"):
        for model, marker in (("discs", "o"), ("sph", "s")):
            pts = [(r["wall"], r["error"]) for r in rows
                   if r["case"] == case and "failed" not in r and r["error"] > 0
                   and (model == "sph") == (r.get("n_sph", 0) > 0)]  # fmt: skip
            if pts:
                ax.loglog(*zip(*pts, strict=True), marker, label=f"{case}, {model}")
    ax.set_xlabel("wall time, s")
    ax.set_ylabel("error (see docs/accuracy.md)")
    ax.legend()
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(DOCS / "accuracy_pareto.png", dpi=110)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one point per case")
    ap.add_argument("--only", choices=["discs", "sph"], default=None,
                    help="run one water model's points; the other's rows are kept from "
                    "docs/accuracy_sweep.json")  # fmt: skip
    args = ap.parse_args()
    sweep = {"discs": SWEEP, "sph": SPH_SWEEP}.get(args.only, SWEEP + SPH_SWEEP)
    if args.quick:
        seen: set[str] = set()
        sweep = [p for p in sweep if not (p[0] in seen or seen.add(p[0]))]  # type: ignore[func-returns-value]
    rows = []
    for case, kw in sweep:
        row = run_point(case, kw)
        rows.append(row)
        print(json.dumps(row), flush=True)
    if args.only:
        old_path = DOCS / "accuracy_sweep.json"
        kept = json.loads(old_path.read_text()) if old_path.exists() else []
        is_sph = args.only == "sph"
        kept = [r for r in kept if (r.get("n_sph", 0) > 0 or r["case"] == "sloshing") != is_sph]
        rows = kept + rows
    (DOCS / "accuracy_sweep.json").write_text(json.dumps(rows, indent=1))
    write_report(rows)


if __name__ == "__main__":
    main()
