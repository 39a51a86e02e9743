"""Gravity turn-on of a disc system: steps under the turn-on's damping until the kinetic energy is
a small fraction of the potential and the overlaps are small. The run's turn-on and the settled
fills (tsunami2d.setup.fill) both call :func:`turn_on`."""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from tsunami2d.core.errors import TurnOnFailed
from tsunami2d.core.progress import Progress
from tsunami2d.dem.stepper import Stepper
from tsunami2d.dem.watchdog import MAX_OVERLAP, watchdog
from tsunami2d.scene.schema import Scene

#: Steps per turn-on chunk (energy ratio and overlap are checked between chunks).
TURN_ON_CHUNK = 50


def turn_on(
    si: Scene,
    s: Stepper,
    domain: tuple[float, float, float, float],
    progress: Callable[[Progress], None] | None,
    should_stop: Callable[[], bool] | None,
    wall0: float,
    warnings: list[str],
    phase: str = "turn-on",
    share: float = 0.1,
    min_steps: int = 0,
) -> tuple[int, float, bool]:
    """Gravity turn-on; returns (steps, simulated time, stopped by should_stop). Progress is
    reported as ``phase``, as the first ``share`` of the whole analysis. It does not finish
    before ``min_steps`` (a loose fill starts at rest: its KE/PE is small before it falls)."""
    to = si.run.turn_on
    free = s.free.astype(bool)
    if not free.any():
        s.advance(1, stop_before_drift=True)
        return 1, s.dt, False
    y0 = float((s.y - s.r).min())
    n_max = max(1, int(math.ceil(to.max_time / s.dt)))
    # A scene generated or given with overlaps is relaxed here: the watchdog only stops a
    # turn-on whose overlaps grow beyond those it started with.
    limit = max(MAX_OVERLAP, 1.1 * s.max_overlap()[0], 1.1 * s.max_element_overlap()[0])
    steps = 0
    ratio = math.inf
    ratio0 = math.nan
    overlap = 0.0
    fraction = 0.0
    while steps < n_max:
        k = min(TURN_ON_CHUNK, n_max - steps)
        s.advance(k, stop_before_drift=True)
        steps += k
        t = steps * s.dt
        watchdog(s, domain, t, "turn-on", limit=limit)
        free = s.free.astype(bool)
        ke = s.kinetic_energy()
        pe = float(np.sum((s.y[free] - y0) / s.inv_m[free]) * s.model.gravity)
        ratio = abs(ke) / max(pe, 1e-300)
        overlap = s.max_overlap()[0]
        if progress is not None:
            # Progress moves with time and with the energy ratio's fall (on a log scale) from
            # its first value to the target, whichever is further; it never goes back.
            if not math.isfinite(ratio0) and ratio > 0:
                ratio0 = ratio
            settled = 0.0
            if math.isfinite(ratio0) and ratio0 > to.energy_ratio and ratio > 0:
                settled = math.log(ratio0 / ratio) / math.log(ratio0 / to.energy_ratio)
            fraction = max(fraction, min(1.0, max(t / to.max_time, settled)))
            progress(
                Progress(phase, t, to.max_time, steps, time.perf_counter() - wall0,
                         share * fraction)
            )  # fmt: skip
        if should_stop is not None and should_stop():
            return steps, t, True
        settled = ratio < to.energy_ratio and overlap <= to.max_overlap
        if settled and steps >= max(2 * TURN_ON_CHUNK, min_steps):
            return steps, t, False
    if overlap > to.max_overlap:
        raise TurnOnFailed(
            f"turn-on did not settle in {to.max_time} s: overlaps still reach {overlap:.3g} of "
            f"the smaller radius (limit run.turn_on.max_overlap = {to.max_overlap})",
            {
                "phase": "turn-on",
                "quantity": "overlap / radius",
                "value": overlap,
                "limit": to.max_overlap,
                "time": steps * s.dt,
                "time_step": s.dt,
                "fix": "stiffen the materials, or raise run.turn_on.max_time",
            },
        )
    warnings.append(
        f"turn-on reached max_time {to.max_time} s with KE/PE = {ratio:.3g} "
        f"(target {to.energy_ratio:g}); the model may not be fully at rest"
    )
    return steps, steps * s.dt, False
