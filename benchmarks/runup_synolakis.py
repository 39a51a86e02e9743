"""Solitary-wave run-up on a 1:19.85 beach (reference case 4) against Synolakis (1987).

Runs :func:`tsunami2d.analysis.validation_runup.solitary_beach` for the laboratory points
whose run-up is resolvable (at least one disc diameter, 2 r) at each resolution, plus variants
of the fill and the contact damping at H / d = 0.3, one after another in this process
(single-threaded), and prints a table: H / d target and measured, R / d measured, Synolakis'
law and his laboratory figure, the error against the laboratory, wall time and discs. About
9.5 minutes on the 2-core project machine.

    OMP_WAIT_POLICY=PASSIVE NUMBA_NUM_THREADS=1 python benchmarks/runup_synolakis.py [--quick]
    python benchmarks/runup_synolakis.py --sph 10 20    # SPH water at H/d = 0.3 instead
"""

from __future__ import annotations

import argparse
import math
import pathlib
import tempfile
import time
from typing import Any

import tsunami2d
from tsunami2d.analysis import validation_runup as V

#: (label, builder kwargs): the lab points at d / r = 10 and 20, then variants at H / d = 0.3.
RESOLUTIONS = (10.0, 20.0)
LAB_AT_20 = (0.097, 0.16, 0.3)  # d / r = 20 is 8x the cost: not H / d = 0.04 (longer flume)
VARIANTS: list[tuple[str, dict[str, Any]]] = [
    ("polydisperse, contact damping 0.5", {"contact_damping": 0.5}),
    ("hex", {"packing": "hex"}),
    ("random p = 0.4", {"packing": "random", "polydispersity": 0.4}),
    ("fluid p = 0.4", {"packing": "fluid"}),
]


def resolvable(runup: float, depth_over_radius: float) -> bool:
    """A run-up of ``runup`` R / d spans at least one disc diameter at ``depth_over_radius``."""
    return runup * depth_over_radius >= 2.0


def run_point(kwargs: dict[str, Any], work: pathlib.Path) -> tuple[V.Runup, float, int]:
    scene = V.solitary_beach(**kwargs)
    path = work / "run.h5"
    t0 = time.perf_counter()
    tsunami2d.simulate(scene, path)
    wall = time.perf_counter() - t0
    res = tsunami2d.open_result(path)
    assert res.frames is not None
    n = res.disc_radius.size if res.disc_radius is not None else res.frames.sph_position.shape[1]
    return V.measure_runup(res), wall, int(n)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="only H / d = 0.3 at d / r = 10")
    ap.add_argument("--sph", type=float, nargs="+", metavar="D_OVER_DP",
                    help="instead: SPH water at H / d = 0.3 at these d / dp (the d/r column "
                    "then shows sqrt(pi) d / dp, and 'discs' the particles)")  # fmt: skip
    args = ap.parse_args()
    points: list[tuple[str, dict[str, Any]]] = []
    skipped: list[str] = []
    if args.sph:
        points = [(f"SPH, d/dp = {n:g}", {"model": "sph", "depth_over_dp": n, "wave_height": 0.3})
                  for n in args.sph]  # fmt: skip
    for n in RESOLUTIONS if not (args.quick or args.sph) else RESOLUTIONS[:1]:
        if args.sph:
            break
        for h, r_lab in V.SYNOLAKIS_LAB:
            if args.quick and h != 0.3:
                continue
            if not resolvable(r_lab, n):
                skipped.append(
                    f"H/d = {h:g} at d/r = {n:g}: lab R = {r_lab * n:.2f} r, under one disc "
                    "diameter (2 r): not resolvable, not run"
                )
                continue
            if n > RESOLUTIONS[0] and h not in LAB_AT_20:
                skipped.append(
                    f"H/d = {h:g} at d/r = {n:g}: lab R = {r_lab * n:.2f} r, resolvable but "
                    "not run (its longer flume would take the benchmark past 15 minutes)"
                )
                continue
            points.append(("polydisperse", {"depth_over_radius": n, "wave_height": float(h)}))
    if not (args.quick or args.sph):
        for label, kw in VARIANTS:
            points.append((label, {"depth_over_radius": 10.0, "wave_height": 0.3, **kw}))

    head = (
        "| fill | d/r | H/d nominal | H/d target | H/d measured | R/d measured | R/d law | "
        "R/d lab | error vs lab | R/d lab at measured H | wall s | discs |"
    )
    print(head)
    print("|" + " --- |" * 12)
    with tempfile.TemporaryDirectory() as tmp:
        # Compile (or load) the kernels first, so that no row's wall time includes it.
        if args.sph:
            warm = V.solitary_beach(model="sph", depth_over_dp=5.0)
            warm["run"].update(duration=0.01)
        else:
            warm = V.solitary_beach(10.0)
            warm["run"].update(duration=0.01, turn_on={"skip": True})
        tsunami2d.simulate(warm, pathlib.Path(tmp) / "warm.h5")
    total = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for label, kw in points:
            m, wall, n_discs = run_point(kw, pathlib.Path(tmp))
            # The reference is the laboratory point that was run (its nominal H / d);
            # the measured wave height is compared with the lab's trend in its own column.
            r_lab = V.lab_runup(kw["wave_height"])
            r_law = V.synolakis_law(kw["wave_height"])
            err = m.runup / r_lab - 1.0 if math.isfinite(r_lab) else math.nan
            print(
                f"| {label} | {m.depth_over_radius:.1f} | {kw['wave_height']:g} | "
                f"{m.target_height:.3f} | "
                f"{m.wave_height:.3f} | {m.runup:.3f} | {r_law:.3f} | {r_lab:.3f} | "
                f"{100 * err:+.0f} % | {V.lab_runup(m.wave_height):.3f} | {wall:.1f} | "
                f"{n_discs} |",
                flush=True,
            )
    print(f"\ntotal {time.perf_counter() - total:.0f} s")
    print(
        "d/r and H/d are relative to the settled depth d (twice the water's centre-of-mass "
        "height over the flat stretch): 'H/d target' is the piston's wave over that d, 'nominal' "
        "the laboratory point run. R is the rise of the contact line above its rest reading; "
        "the law (Synolakis' non-breaking law) and the lab figure are at the nominal H/d."
    )
    for s in skipped:
        print(s)


if __name__ == "__main__":
    main()
