"""SPH dam break (Marrone 2011 set-up): accuracy against experiments, cost and throughput.

    NUMBA_THREADING_LAYER=omp nice -n 19 python benchmarks/sph_dam_break.py --h-over-dp 20 40

For each resolution: particle counts, neighbours per particle, front RMS error against
Martin & Moyce, P1 impact-time error and plateau against Buchner, energy balance, deepest
wall penetration, steps, wall time; then fluid particle-steps/s in developed flow on 1 and 2
threads (alternating, several repeats, min and median). --hydrostatic adds the wall thrust of
the hydrostatic tank (H = 0.5 m, 1.5 s) at the same resolutions.
"""

from __future__ import annotations

import argparse
import copy
import math
import os
import statistics
import sys
import time

# Before numba starts OpenMP: on this shared 2-core machine the default active (spinning) wait
# stalls every parallel region on a descheduled thread (measured: 2 threads 10-50x slower than
# 1 while another job ran). --omp-wait active restores it.
if "--omp-wait" in sys.argv:
    os.environ["OMP_WAIT_POLICY"] = sys.argv[sys.argv.index("--omp-wait") + 1].upper()
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numba  # noqa: E402
import numpy as np  # noqa: E402

from tsunami2d.analysis import validation_sph as cases  # noqa: E402


def throughput(model: cases.SphModel, threads: list[int], repeats: int, steps: int) -> None:
    """Print particle-steps/s of `steps` steps from the same state per thread count."""
    res: dict[int, list[float]] = {n: [] for n in threads}
    for _ in range(repeats):
        for n in threads:  # alternate thread counts so that machine noise hits both alike
            numba.set_num_threads(n)
            m = copy.deepcopy(model)
            m.run_seconds = 0.0
            m.particle_steps = 0
            m.step(steps)
            res[n].append(m.particle_steps_per_second())
    for n in threads:
        v = res[n]
        print(
            f"  {n} thread(s): particle-steps/s min {min(v) / 1e6:.2f} M, "
            f"median {statistics.median(v) / 1e6:.2f} M, max {max(v) / 1e6:.2f} M "
            f"({repeats} x {steps} steps, rebuilds included)"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--h-over-dp", type=int, nargs="+", default=[20, 40])
    ap.add_argument("--tau-end", type=float, default=7.0)
    ap.add_argument("--threads", type=int, default=1, help="threads of the accuracy run")
    ap.add_argument("--omp-wait", choices=["passive", "active"], default="passive")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--hydrostatic", action="store_true")
    ap.add_argument("--slip", choices=["free", "no"], default="free",
                    help="wall condition of the viscous term (the accuracy run)")  # fmt: skip
    ap.add_argument("--throughput-only", action="store_true", help="skip the accuracy run")
    ap.add_argument("--tau-dev", type=float, default=1.0, help="t sqrt(g/H) of the timed state")
    a = ap.parse_args()
    numba.set_num_threads(min(a.threads, numba.config.NUMBA_NUM_THREADS))
    print(f"OMP_WAIT_POLICY={os.environ['OMP_WAIT_POLICY']}, {os.cpu_count()} CPUs")
    t0 = time.perf_counter()
    tiny = cases.dam_break(h_over_dp=5)
    tiny.step(2)
    tiny.quad_loads()
    print(f"compile (or cache load) time: {time.perf_counter() - t0:.2f} s")
    for r in a.h_over_dp:
        m = cases.dam_break(h_over_dp=r, slip=a.slip)
        if a.throughput_only:
            print(f"H/dp = {r}: {m.n_fluid} fluid, {m.n_wall} wall particles")
            dev = cases.dam_break(h_over_dp=r)
            dev.advance_to(a.tau_dev * math.sqrt(0.6 / 9.81))
            print(
                f"  timed from t sqrt(g/H) = {a.tau_dev}, "
                f"{dev.neighbours_per_particle():.1f} neighbours per fluid particle (within 2h)"
            )
            throughput(
                dev, [1, 2] if numba.config.NUMBA_NUM_THREADS >= 2 else [1], a.repeats, a.steps
            )
            numba.set_num_threads(min(a.threads, numba.config.NUMBA_NUM_THREADS))
            continue
        print(
            f"H/dp = {r}: {m.n_fluid} fluid, {m.n_wall} wall particles, "
            f"{m.neighbours_per_particle():.1f} neighbours per fluid particle (within 2h)"
        )
        t1 = time.perf_counter()
        res = cases.run_dam_break(m, tau_end=a.tau_end)
        wall = time.perf_counter() - t1
        rms = cases.front_rms(res["tau"], res["z"])
        ti = cases.impact_tau(res["tau"], res["p1"])
        sel = (res["tau"] > 3.5) & (res["tau"] < 5.0)
        b = res["balance"]
        print(f"  front RMS error (Z = x/2H, vs Martin & Moyce): {rms:.4f}")
        print(
            f"  P1 impact t sqrt(g/H): {ti:.3f} (Buchner {cases.BUCHNER_P1_IMPACT_TAU}, "
            f"error {100 * (ti / cases.BUCHNER_P1_IMPACT_TAU - 1):+.1f} %)"
        )
        print(
            f"  P1 plateau p/(rho g H), t sqrt(g/H) in [3.5, 5]: {np.mean(res['p1'][sel]):.3f} "
            f"(Buchner {cases.BUCHNER_P1_PLATEAU})"
        )
        print(f"  energy balance drift max |E/E0 - 1|: {np.max(np.abs(b / b[0] - 1)):.2e}")
        print(f"  deepest wall penetration: {np.max(res['pen']) / m.params.dp:.2f} dp")
        print(
            f"  {m.n_steps} steps to t sqrt(g/H) = {a.tau_end}, {m.n_rebuilds} list builds, "
            f"wall time {wall:.1f} s on {numba.get_num_threads()} thread(s), "
            f"{m.particle_steps_per_second() / 1e6:.2f} M particle-steps/s (sampling excluded)"
        )
        dev = cases.dam_break(h_over_dp=r)
        dev.advance_to(a.tau_dev * math.sqrt(0.6 / 9.81))  # developed flow: surge under way
        throughput(dev, [1, 2] if numba.config.NUMBA_NUM_THREADS >= 2 else [1], a.repeats, a.steps)
        numba.set_num_threads(min(a.threads, numba.config.NUMBA_NUM_THREADS))
        if a.hydrostatic:
            hs = cases.hydrostatic_tank(h_over_dp=r)
            hs.advance_to(1.5)
            loads = hs.quad_loads()
            ref = 1000.0 * 9.81 * 0.5**2 / 2.0
            e = hs.energies()
            print(
                f"  hydrostatic tank H = 0.5 m, H/dp = {r}, t = 1.5 s: left-wall thrust / "
                f"(rho g H^2/2) = {-loads[0, 0] / ref:.4f}, KE/PE = {e.kinetic / e.potential:.2e}"
            )


if __name__ == "__main__":
    main()
