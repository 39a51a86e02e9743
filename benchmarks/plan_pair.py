"""The frictional and the frictionless plan side by side in one process, on the LAMMPS-comparison
bed (benchmarks/vs_lammps.py): microseconds per step of ``Stepper.advance`` (list rebuilds
included), blocks of the two plans alternated, and their ratio.

    NUMBA_NUM_THREADS=2 OMP_WAIT_POLICY=ACTIVE python benchmarks/plan_pair.py --discs 10000

The issue's target is frictionless >= 1.5x faster than frictional. vs_lammps.py measures it too,
in fresh processes 5 s each between LAMMPS runs; here both steppers live in one process and
the blocks are short, so a drift of the machine's speed hits both plans alike. Run it alone: it
is a wall-clock figure.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import vs_lammps as vl  # noqa: E402


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--discs", type=int, default=10_000)
    p.add_argument("--blocks", type=int, default=5, help="timed blocks per plan")
    a = p.parse_args()
    import numba

    bed = vl.tiled(vl.settled_tile(quiet=True), a.discs)
    steppers = {}
    for fric in (True, False):
        s = vl.make_stepper(bed, fric)
        vl.start(s)
        vl.advance(s, 200)  # load the kernels, build the lists, leave the start behind
        steppers[fric] = s
    steps = max(50, int(2e7 / bed.n))  # about 0.3-0.5 s a block
    us: dict[bool, list[float]] = {True: [], False: []}
    for _ in range(a.blocks):
        for fric in (True, False):
            t0 = time.perf_counter()
            vl.advance(steppers[fric], steps)
            us[fric].append((time.perf_counter() - t0) / steps * 1e6)
    ratios = [f / nf for f, nf in zip(us[True], us[False], strict=True)]
    print(f"{bed.n} discs, {numba.get_num_threads()} threads, {a.blocks} x {steps} steps per plan")
    for fric, name in ((True, "frictional"), (False, "frictionless")):
        t = us[fric]
        print(
            f"  {name:12s} {statistics.median(t):8.1f} us/step median, {min(t):8.1f} min "
            f"({bed.n / min(t):.2f} Mps/s), {steppers[fric].rebuilds} rebuilds"
        )
    print(
        f"  frictional / frictionless per pair of blocks: median {statistics.median(ratios):.3f}, "
        f"min {min(ratios):.3f}; of the minima {min(us[True]) / min(us[False]):.3f}"
    )


if __name__ == "__main__":
    main()
