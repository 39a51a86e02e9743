"""How good is `tsunami2d estimate`? Calibrate this machine, then predict and run examples.

    python benchmarks/estimate_check.py

Prints, per scene, the predicted and measured wall time and their ratio, and the predicted and
actual turn-on steps. Run it on a quiet machine (nothing else on the cores).
"""

from __future__ import annotations

import json
import pathlib
import time

import tsunami2d
from tsunami2d.run.cost import calibrate

EXAMPLES = pathlib.Path(__file__).resolve().parents[1] / "examples"
SCENES = (
    "earthquake_reservoir.json",
    "breakwater.json",
    "fault_offset.json",
    "submarine_landslide.json",
    "reservoir_rockfall.json",
)


def main() -> None:
    t0 = time.perf_counter()
    c = calibrate()
    print(f"calibrated in {time.perf_counter() - t0:.1f} s: c0 = {c['c0']:.3g} s/step, "
          f"c1 = {c['c1']:.3g} s/particle-step")  # fmt: skip
    for name in SCENES:
        e = tsunami2d.estimate(str(EXAMPLES / name))
        t1 = time.perf_counter()
        s = tsunami2d.simulate(str(EXAMPLES / name))
        wall = time.perf_counter() - t1
        row = {
            "scene": name,
            "discs": s.n_discs,
            "predicted_s": round(e.expected_wall_time, 2),
            "measured_s": round(wall, 2),
            "ratio": round(e.expected_wall_time / wall, 3),
            "turn_on_predicted": e.expected_turn_on_steps,
            "turn_on_actual": s.turn_on_steps,
            "rebuilds": s.rebuilds,
        }
        print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
