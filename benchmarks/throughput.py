"""Throughput of the engine: particle-steps per second on a bed of discs in a box.

Prints, side by side in one run: for each size (default 1e3, 1e4, 1e5; add 1e6 with --sizes),
frictionless and frictional, with 1 and 2 threads: particle-steps/s, ns per particle-step,
contacts per disc, and the ratio 2 threads / 1 thread; plus the cold JIT compile time (empty
cache, in a subprocess) and the warm start time (cached kernels).

    python benchmarks/throughput.py [--sizes 1000 10000 100000 1000000] [--steps 200]
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import time

import numba
import numpy as np

from tsunami2d.dem.stepper import Stepper
from tsunami2d.planning.terms import make_plan
from tsunami2d.scene import parse_scene
from tsunami2d.setup.model import build_model
from tsunami2d.setup.timestep import critical_time_step


def bed_scene(n: int, friction: float) -> dict:
    """A box 4:1 wide, filled by a hexagonal packing of ~n touching discs of radius 0.5 m."""
    r = 0.5
    area = n * 2.0 * math.sqrt(3.0) * r * r * 1.04
    h = math.sqrt(area / 4.0)
    w = 4.0 * h
    t = 2.0
    # Stiff enough that the deepest contacts overlap ~1 % of r under the bed's weight.
    rows = h / (math.sqrt(3.0) * r)
    weight = 1000.0 * math.pi * r * r * 9.80665
    kn = 2.0 * 100.0 * rows * weight / r
    mat = {"density": 1000.0, "normal_stiffness": kn, "friction_angle": friction}
    return {
        "materials": {"disc": mat, "wall": {**mat, "normal_stiffness": 10 * kn}},
        "bodies": [
            {
                "name": "bed",
                "material": "disc",
                "role": "water",
                "fill": {
                    "polygon": [[0, 0], [w, 0], [w, h], [0, h]],
                    "radius": r,
                    "packing": "hex",
                },
            }
        ],
        "elements": [
            {
                "name": "floor",
                "material": "wall",
                "corners": [[-t, -t], [w + t, -t], [w + t, 0], [-t, 0]],
            },
            {
                "name": "left",
                "material": "wall",
                "corners": [[-t, 0], [0, 0], [0, 2 * h], [-t, 2 * h]],
            },
            {
                "name": "right",
                "material": "wall",
                "corners": [[w, 0], [w + t, 0], [w + t, 2 * h], [w, 2 * h]],
            },
        ],
        "damping": {"local": {"normal": 0.1, "shear": 0.1}},
        "run": {"duration": 1.0},
    }


def measure(n: int, friction: float, threads: int, steps: int) -> dict:
    sc = parse_scene(bed_scene(n, friction))
    model = build_model(sc)
    dtc, _ = critical_time_step(model)
    numba.set_num_threads(threads)
    s = Stepper(model, make_plan(sc), 0.2 * dtc)
    s.advance(200)  # let contacts form (not timed)
    t0 = time.perf_counter()
    s.advance(steps)
    wall = time.perf_counter() - t0
    i = np.repeat(np.arange(s.n), np.diff(s.pairs.row_start))
    j = s.pairs.pair_j
    gap2 = (s.x[j] - s.x[i]) ** 2 + (s.y[j] - s.y[i]) ** 2 - (s.r[i] + s.r[j]) ** 2
    in_contact = int(np.count_nonzero(gap2 < 0.0))
    return {
        "n": model.n_discs,
        "pss": model.n_discs * steps / wall,
        "wall": wall,
        "ns": 1e9 * wall / (model.n_discs * steps),
        "contacts_per_disc": 2.0 * in_contact / model.n_discs,
    }


def _subprocess_time(cache_dir: str) -> float:
    code = (
        "import time; t=time.perf_counter(); import sys; sys.path.insert(0, 'benchmarks');"
        "from throughput import measure; measure(500, 20.0, 1, 5); measure(500, 0.0, 1, 5);"
        "print(time.perf_counter()-t)"
    )
    env = {**os.environ, "NUMBA_CACHE_DIR": cache_dir}
    out = subprocess.run(
        [sys.executable, "-c", code],
        env=env,
        capture_output=True,
        text=True,
        check=True,
        cwd=os.path.dirname(os.path.dirname(__file__)) or ".",
    )
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 10000, 100000])
    ap.add_argument("--steps", type=int, default=0, help="timed steps (default: ~2e7 / n)")
    ap.add_argument("--no-compile", action="store_true", help="skip the cold-compile timing")
    args = ap.parse_args()
    print(
        f"numba {numba.__version__}, threading layer will be reported after first use; "
        f"{os.cpu_count()} cores"
    )
    if not args.no_compile:
        with tempfile.TemporaryDirectory() as d:
            cold = _subprocess_time(d)
            warm = _subprocess_time(d)
        print(
            f"cold start (empty cache, compile all kernels): {cold:.1f} s; "
            f"warm start (cached): {warm:.1f} s"
        )
    print(
        f"{'discs':>9} {'friction':>8} {'thr':>3} {'Mps/s':>8} {'ns/ps':>7} "
        f"{'contacts/disc':>13} {'2thr/1thr':>9}"
    )
    for n in args.sizes:
        steps = args.steps or max(20, int(2e7 / n))
        for fric in (0.0, 26.6):
            one = measure(n, fric, 1, steps)
            two = measure(n, fric, 2, steps)
            for thr, m in ((1, one), (2, two)):
                ratio = f"{two['pss'] / one['pss']:.2f}" if thr == 2 else ""
                print(
                    f"{m['n']:>9} {'yes' if fric else 'no':>8} {thr:>3} "
                    f"{m['pss'] / 1e6:>8.2f} {m['ns']:>7.1f} {m['contacts_per_disc']:>13.2f} "
                    f"{ratio:>9}",
                    flush=True,
                )
    print(f"threading layer: {numba.threading_layer()}")


if __name__ == "__main__":
    main()
