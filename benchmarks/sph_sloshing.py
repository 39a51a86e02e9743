"""SPH sloshing: the first-mode period of a closed tank against linear theory, and its cost.

    python benchmarks/sph_sloshing.py --depth-over-length 0.5 0.1 --h-over-dp 20 40

For each tank (L = 1 m, depth h = ratio x L) and resolution, runs the scene of
tsunami2d.analysis.validation_sph.sloshing_scene (released from the mode's shape, amplitude
4 % of h, 3.5 linear periods) through tsunami2d.simulate and prints the period measured from
the wall gauges' zero crossings, linear theory's (omega^2 = g k tanh(k h), k = pi / L), the
error, particles, steps and wall time. The issue's target: within 2 % at H/dp = 40.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

import tsunami2d
from tsunami2d.analysis import validation_sph as V


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--depth-over-length", type=float, nargs="+", default=[0.5, 0.1])
    p.add_argument("--h-over-dp", type=int, nargs="+", default=[20, 40])
    a = p.parse_args()
    for ratio in a.depth_over_length:
        for hdp in a.h_over_dp:
            with tempfile.TemporaryDirectory() as d:
                out = Path(d) / "slosh.h5"
                t0 = time.perf_counter()
                s = tsunami2d.simulate(V.sloshing_scene(ratio, hdp), out=out)
                wall = time.perf_counter() - t0
                r = tsunami2d.open_result(out)
                assert r.gauges is not None
                period = V.sloshing_period(
                    np.asarray(r.gauges.time), np.asarray(r.gauges.elevation)
                )
            ref = V.linear_sloshing_period(1.0, ratio)
            print(f"h/L = {ratio:g}, H/dp = {hdp}: period {period:.4f} s, linear {ref:.4f} s, "
                  f"error {100 * (period / ref - 1):+.2f} %; {s.n_sph_particles} particles, "
                  f"{s.steps} steps, {wall:.1f} s", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
