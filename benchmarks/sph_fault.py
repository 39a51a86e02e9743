"""A rapid fault uplift under still SPH water against linear potential theory (Hammack 1973).

    python benchmarks/sph_fault.py --h-over-dp 10 20

The scene is tsunami2d.analysis.validation_sph.fault_uplift_scene. Water is 0.1 m deep. A bed
segment 5 h wide rises by 0.1 h in 0.1 of its width's transit time at sqrt(g h). Gauges
stand 5 h and 10 h to the right of its centre.

For each gauge the script prints:
- the SPH crest and its time;
- the crest and time of uplift_linear_theory, with the errors;
- the crest's speed between the two gauges, against sqrt(g h) and the linear theory's;
- particles and wall time.

Issue 23's reference case 3.
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

import numpy as np

import tsunami2d
from tsunami2d.analysis import validation_sph as V

G = 9.80665


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--h-over-dp", type=int, nargs="+", default=[10])
    a = p.parse_args()
    h, b, up = 0.1, 0.5, 0.01
    c = math.sqrt(G * h)
    rise = 0.1 * b / c
    for hdp in a.h_over_dp:
        sc = V.fault_uplift_scene(depth=h, h_over_dp=hdp)
        with tempfile.TemporaryDirectory() as d:
            out = Path(d) / "fault.h5"
            t0 = time.perf_counter()
            s = tsunami2d.simulate(sc, out)
            wall = time.perf_counter() - t0
            g = tsunami2d.open_result(out).gauges
            assert g is not None
        xc = 0.5 * 40 * h
        crest_t = []
        theory_t = []
        for k, xg in enumerate(g.x):
            e = g.elevation[:, k]
            i = int(np.nanargmax(e))
            tt = np.linspace(0.5 * (xg - xc) / c, 1.5 * (xg - xc) / c, 401)
            lin = V.uplift_linear_theory(xg - xc, tt, h, b, up, rise)
            j = int(np.argmax(lin))
            crest_t.append(g.time[i])
            theory_t.append(tt[j])
            dh = 100 * (e[i] / lin[j] - 1)
            dt = 100 * (g.time[i] / tt[j] - 1)
            print(f"H/dp {hdp}, x - xc = {xg - xc:.2f} m: SPH crest {1e3 * e[i]:.3f} mm at "
                  f"{g.time[i]:.3f} s; linear theory {1e3 * lin[j]:.3f} mm at {tt[j]:.3f} s "
                  f"({dh:+.1f} %, {dt:+.1f} %)")  # fmt: skip
        dx = float(g.x[1] - g.x[0])
        print(f"  crest speed {dx / (crest_t[1] - crest_t[0]):.4f} m/s; linear theory "
              f"{dx / (theory_t[1] - theory_t[0]):.4f}; sqrt(g h) {c:.4f}  "
              f"({s.n_sph_particles} particles, {wall:.1f} s)")  # fmt: skip


if __name__ == "__main__":
    main()
