"""Solid discs in SPH water: buoyancy, drag and momentum against their references, and cost.

    python benchmarks/sph_solids.py --float 4 8 16 --sink 8

--float D/dp ...: a disc of 600 kg/m^3 set on still water (tank 6 D x 3 D, D = 0.1 m) floats;
    its mean draught over 0.5-1.5 s against Archimedes' (validation_solids.floating_disc).
--sink D/dp ...: a disc of 1500 kg/m^3 (D = 0.1 m) sinks from rest in a tank 0.5 m wide and
    2 m deep; its speed once steady (the mean over the last 0.6 s of 2.2 s) against the drag
    law with the subcritical cylinder's C_D = 1.2 (0.80 m/s), and the C_D that speed implies.
Each line gives particles, steps and wall time (one thread: the coupling is serial Python
around the kernels).
"""

from __future__ import annotations

import argparse
import math
import time

import numba
import numpy as np

from tsunami2d.analysis import validation_solids as V


def floating(ratios: list[float]) -> None:
    print("floating disc, density 600 kg/m^3, D = 0.1 m: mean draught vs Archimedes")
    for k in ratios:
        t0 = time.perf_counter()
        f = V.floating_disc(dp=0.1 / k, diameter_over_dp=k)
        wall = time.perf_counter() - t0
        print(f"  D/dp {k:5.1f}: draught {f.draught:.5f} m vs {f.expected:.5f} m, error "
              f"{100 * f.error:+.2f} %  ({f.particles} particles, {f.steps} steps, "
              f"{wall:.1f} s)")  # fmt: skip


def sinking(ratios: list[float], t_end: float = 2.2) -> None:
    r, ratio = 0.05, 1.5
    law = V.drag_law_speed(r, ratio)
    print(f"sinking disc, density 1500 kg/m^3, D = 0.1 m: steady speed vs the drag law "
          f"(C_D = {V.CYLINDER_DRAG}: {law:.3f} m/s)")  # fmt: skip
    for k in ratios:
        t0 = time.perf_counter()
        c = V.disc_in_tank(0.5, 2.0, 2 * r / k, (0.25, 2.0 - 3 * r, r), ratio * 1000.0, 2.0)
        m = c.sph
        ts, vs = [], []
        while m.t < t_end:
            c.step()
            ts.append(m.t)
            vs.append(-c.state()["v"][0, 1])
        c.check()
        wall = time.perf_counter() - t0
        t, v = np.array(ts), np.array(vs)
        steady = float(np.mean(v[t > t_end - 0.6]))
        cd = math.pi * r * V.G * (ratio - 1.0) / steady**2
        print(f"  D/dp {k:5.1f}: steady {steady:.3f} m/s ({100 * (steady / law - 1):+.1f} % of "
              f"the law; C_D = {cd:.2f}), c0 = {m.params.c0:.1f} m/s  ({m.n_fluid} particles, "
              f"{m.n_steps} steps, {wall:.1f} s)")  # fmt: skip


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--float", type=float, nargs="*", default=[4, 8, 16], dest="floats")
    p.add_argument("--sink", type=float, nargs="*", default=[8])
    a = p.parse_args()
    numba.set_num_threads(1)
    if a.floats:
        floating(a.floats)
    if a.sink:
        sinking(a.sink)


if __name__ == "__main__":
    main()
