"""Prescribed kinematics of a scene as tables the compiled step loop interpolates: tilt, fault
offset, element translation and rotation histories, base shaking."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tsunami2d.scene.schema import (
    Fault,
    Motion,
    Rotation,
    Scene,
    Tilt,
)

F64 = NDArray[np.float64]

#: Samples of a smooth step or ramp over its duration.
RAMP_SAMPLES = 201


# -- kinematics ---------------------------------------------------------------------------------
def ramp(t: F64, start: float, duration: float, shape: str) -> tuple[F64, F64]:
    """Fraction 0..1 of a ramp and its rate (1/s) at times t: linear, or the smooth step
    3 s^2 - 2 s^3 (zero rate at both ends). The rate is that of the ramp from its start to its
    end, both included (the linear ramp's is 1 / duration there)."""
    s = np.clip((t - start) / duration, 0.0, 1.0)
    inside = (t >= start) & (t <= start + duration)
    if shape == "linear":
        return s, np.where(inside, 1.0 / duration, 0.0)
    return 3 * s**2 - 2 * s**3, np.where(inside, 6 * s * (1 - s) / duration, 0.0)


def _ramp_times(start: float, duration: float) -> F64:
    """Table times of a ramp: its samples, t = 0, and one row just before its start and one
    just after its end. The step loop interpolates the table linearly, the displacement and the
    rate alike: with those two rows the linear ramp's rate steps from 0 to 1 / duration (and
    back) where its displacement bends, as the rate of a piecewise-linear displacement does.
    Without them, it rose over the first sample interval and fell over the last, and the
    element's velocity disagreed with its motion there (the work booked for it too)."""
    eps = max(1e-9 * duration, 8.0 * float(np.spacing(abs(start) + duration)))
    samples = start + duration * np.linspace(0.0, 1.0, RAMP_SAMPLES)
    return np.concatenate([[0.0, start - eps], samples, [start + duration + eps]])


def history(rows: F64, quantity: str) -> tuple[F64, F64, F64, F64, F64]:
    """(t, dx, dy, vx, vy) of a motion table (SI), starting from rest at the origin.
    Velocities and accelerations are integrated with the trapezoid rule on the table resampled
    10 times finer (exact for a piecewise-linear velocity)."""
    t = rows[:, 0]
    if quantity == "displacement":
        v = np.stack([np.gradient(rows[:, k], t) for k in (1, 2)], axis=1)
        return t, rows[:, 1], rows[:, 2], v[:, 0], v[:, 1]
    fine = np.unique(np.concatenate([np.linspace(t[k], t[k + 1], 11) for k in range(t.size - 1)]))
    cols = [np.interp(fine, t, rows[:, k]) for k in (1, 2)]

    def integral(f: F64) -> F64:
        return np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(fine))])

    if quantity == "velocity":
        vel = cols
    else:
        vel = [integral(a) for a in cols]
    disp = [integral(v) for v in vel]
    return fine, disp[0], disp[1], vel[0], vel[1]


def _held_after(t: F64, dx: F64, dy: F64, vx: F64, vy: F64) -> tuple[F64, F64, F64, F64, F64]:
    """The history with a row just after its last one, at rest where it ended: beyond a table
    the step loop holds its last row, so the element stays put, and its velocity must be zero
    too. Without it, a displacement table that ends mid-motion kept its last segment's slope
    as the element's velocity for the rest of the run (0.0058 m/s for a cosine push),
    while the element did not move."""
    if vx[-1] == 0.0 and vy[-1] == 0.0:
        return t, dx, dy, vx, vy
    eps = max(1e-9 * float(t[-1] - t[0]), 8.0 * float(np.spacing(abs(t[-1]))))
    return (np.append(t, t[-1] + eps), np.append(dx, dx[-1]), np.append(dy, dy[-1]),
            np.append(vx, 0.0), np.append(vy, 0.0))  # fmt: skip


@dataclass
class Kinematics:
    """Element motion tables (see the module docstring) and base shaking, SI."""

    elements: NDArray[np.int64]
    start: NDArray[np.int64]
    table: F64
    pivot: F64
    base: F64 | None


def build_kinematics(scene: Scene, element_names: list[str], roles: list[str],
                     centres: F64) -> Kinematics | None:  # fmt: skip
    """Motion tables of an SI scene's tilts, faults and motion histories, and its base
    shaking; None if it has none."""
    sources: dict[int, list[tuple[F64, F64, F64, F64, F64, F64, F64]]] = {}
    pivot = centres.copy()
    pivot_of: dict[int, tuple[float, float]] = {}
    base = None
    for d in scene.disturbances:
        if isinstance(d, Tilt):
            names = d.elements or [n for n, r in zip(element_names, roles, strict=True)
                                   if r == "base"]  # fmt: skip
            t = _ramp_times(d.start, d.duration)
            f, rate = ramp(t, d.start, d.duration, d.shape)
            a = math.radians(d.angle)
            zero = np.zeros_like(t)
            for n in names:
                e = element_names.index(n)
                if e in pivot_of and pivot_of[e] != (d.pivot[0], d.pivot[1]):
                    raise ValueError(f"element {n!r} tilts about two pivots; give one tilt")
                pivot_of[e] = (d.pivot[0], d.pivot[1])
                pivot[e] = d.pivot
                sources.setdefault(e, []).append((t, zero, zero, a * f, zero, zero, a * rate))
        elif isinstance(d, Fault):
            t = _ramp_times(d.start, d.rise_time)
            f, rate = ramp(t, d.start, d.rise_time, d.shape)
            zero = np.zeros_like(t)
            ox, oy = d.offset
            for n in d.elements:
                sources.setdefault(element_names.index(n), []).append(
                    (t, ox * f, oy * f, zero, ox * rate, oy * rate, zero)
                )
        elif isinstance(d, Motion):
            assert d.table is not None
            t, dx, dy, vx, vy = history(np.asarray(d.table, dtype=float), d.quantity)
            t, dx, dy, vx, vy = _held_after(t, dx, dy, vx, vy)
            zero = np.zeros_like(t)
            for n in d.elements:
                sources.setdefault(element_names.index(n), []).append(
                    (t, dx, dy, zero, vx, vy, zero)
                )
        elif isinstance(d, Rotation):
            angles = np.asarray(d.table, dtype=float)
            t = angles[:, 0]
            theta = np.radians(angles[:, 1])
            omega = np.gradient(theta, t)
            zero = np.zeros_like(t)
            for n in d.elements:
                e = element_names.index(n)
                if e in pivot_of and pivot_of[e] != (d.pivot[0], d.pivot[1]):
                    raise ValueError(f"element {n!r} turns about two pivots; give one")
                pivot_of[e] = (d.pivot[0], d.pivot[1])
                pivot[e] = d.pivot
                sources.setdefault(e, []).append((t, zero, zero, theta, zero, zero, omega))
        elif d.kind == "base_acceleration":
            assert d.table is not None
            base = np.asarray(d.table, dtype=float)
    if not sources and base is None:
        return None
    elements = np.array(sorted(sources), np.int64)
    rows: list[F64] = []
    start = [0]
    for e in elements:
        src = sources[int(e)]
        times = np.unique(np.concatenate([s[0] for s in src]))
        cols = [np.zeros_like(times) for _ in range(6)]
        for s in src:
            for k in range(6):
                cols[k] += np.interp(times, s[0], s[k + 1])
        rows.append(np.stack([times, *cols], axis=1))
        start.append(start[-1] + times.size)
    table = np.concatenate(rows) if rows else np.zeros((1, 7))
    return Kinematics(elements, np.array(start, np.int64), table, pivot, base)
