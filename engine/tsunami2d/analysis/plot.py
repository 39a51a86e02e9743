"""PNG figures of a Tsunami2D :class:`~tsunami2d.results.reader.Result`.

matplotlib is optional (``pip install tsunami2d[plot]``) and imported only when
:func:`plot_result` is called. Figures are drawn with the object-oriented API on an Agg canvas,
so calling this never changes the pyplot backend of the caller.
"""

from __future__ import annotations

import math
import os
import pathlib
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from tsunami2d.results.reader import Frames, Result

__all__ = ["plot_result"]

FT = 0.3048  # m
LBF = 4.4482216152605  # N
LBF_PER_FT = LBF / FT  # N/m, = 14.593902937...
FT_LBF = LBF * FT  # J

ROLE_COLOURS = {
    0: "#2f7fc1",  # water
    1: "#8b5a2b",  # rock
    2: "#b08050",  # slide
    3: "#7f7f7f",  # impactor
}
_OTHER_COLOUR = "#404040"


@dataclass(frozen=True)
class _Display:
    """Display unit system: multiply SI values by the factor to get the labelled unit."""

    length: float
    length_unit: str
    force: float
    force_unit: str
    moment: float
    moment_unit: str
    energy: float
    energy_unit: str


_SI = _Display(1.0, "m", 1.0, "N/m", 1.0, "N·m/m", 1.0, "J")
_US = _Display(1 / FT, "ft", 1 / LBF_PER_FT, "lbf/ft", 1 / LBF, "lbf·ft/ft", 1 / FT_LBF, "ft·lbf")


def plot_result(
    result: Result,
    out_dir: str | os.PathLike[str],
    *,
    n_snapshots: int = 8,
    units: str | None = None,
) -> list[pathlib.Path]:
    """Write PNG figures of ``result`` into ``out_dir`` and return their paths.

    Figures (each only if its data were recorded): ``snapshots.png`` (``n_snapshots`` frames at
    evenly spread times, discs coloured by role, elements as grey polygons), ``runup.png``
    (run-up elevation and inundation vs time per shore, maxima marked), ``wall_forces.png``
    (normal force and moment vs time per wall, peaks marked), ``gauges.png`` and ``energy.png``.

    ``units``: ``"SI"`` (m, N/m, N·m/m, J) or ``"US"`` (ft, lbf/ft, lbf·ft/ft, ft·lbf) for the
    axes; default ``result.units``, the system the scene was written in.
    """
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError as exc:
        raise ImportError(
            "plot_result needs matplotlib; install it with: pip install 'tsunami2d[plot]'"
        ) from exc

    system = (units or result.units or "SI").upper()
    if system not in ("SI", "US"):
        raise ValueError(f"units must be 'SI' or 'US', not {units!r}")
    disp = _US if system == "US" else _SI
    if n_snapshots < 1:
        raise ValueError("n_snapshots must be at least 1")

    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written: list[pathlib.Path] = []

    def save(fig: Figure, name: str) -> None:
        FigureCanvasAgg(fig)
        path = out / name
        fig.savefig(path, dpi=120)
        written.append(path)

    if result.frames is not None and len(result.frames) > 0:
        save(_snapshots(Figure, result, result.frames, n_snapshots, disp), "snapshots.png")
    if result.runup:
        save(_runup(Figure, result, disp), "runup.png")
    if result.walls:
        save(_walls(Figure, result, disp), "wall_forces.png")
        checks = _design_checks(result)
        if checks:
            save(_pressure(Figure, checks, disp), "wall_pressure.png")
    if result.gauges is not None and len(result.gauges.time) > 0:
        save(_gauges(Figure, result, disp), "gauges.png")
    if result.energy is not None and len(result.energy.time) > 0:
        save(_energy(Figure, result, disp), "energy.png")
    return written


# -- snapshots -----------------------------------------------------------------------------


def _frame_indices(n_frames: int, n_snapshots: int) -> np.ndarray:
    k = min(n_snapshots, n_frames)
    return np.unique(np.linspace(0, n_frames - 1, k).round().astype(int))


def _disc_radii(result: Result, n_discs: int, span: float) -> np.ndarray:
    r = result.disc_radius
    if r is not None and len(r) == n_discs:
        return np.asarray(r, dtype=np.float64)
    if r is not None and len(r) > 0:
        return np.full(n_discs, float(np.nanmean(r)))
    return np.full(n_discs, 0.003 * span if span > 0 else 0.01)


def _bounds(
    frames: Frames, idx: np.ndarray, radius_max: float
) -> tuple[float, float, float, float]:
    xs: list[np.ndarray] = []
    ys: list[np.ndarray] = []
    pos = frames.position[idx].reshape(-1, 2)
    xs.append(pos[:, 0])
    ys.append(pos[:, 1])
    if frames.sph_position is not None:
        sph = frames.sph_position[idx].reshape(-1, 2)
        xs.append(sph[:, 0])
        ys.append(sph[:, 1])
    if frames.element_corners is not None:
        corners = frames.element_corners[idx].reshape(-1, 2)
        xs.append(corners[:, 0])
        ys.append(corners[:, 1])
    x = np.concatenate(xs)
    y = np.concatenate(ys)
    x = x[np.isfinite(x)]
    y = y[np.isfinite(y)]
    if x.size == 0 or y.size == 0:
        return (0.0, 1.0, 0.0, 1.0)
    x0, x1 = float(x.min()) - radius_max, float(x.max()) + radius_max
    y0, y1 = float(y.min()) - radius_max, float(y.max()) + radius_max
    pad = 0.02 * max(x1 - x0, y1 - y0, 1e-9)
    return (x0 - pad, x1 + pad, y0 - pad, y1 + pad)


def _snapshots(
    figure_cls: type[Figure], result: Result, frames: Frames, n_snapshots: int, disp: _Display
) -> Figure:
    from matplotlib.collections import EllipseCollection, PolyCollection
    from matplotlib.patches import Patch

    idx = _frame_indices(len(frames), n_snapshots)
    n_discs = frames.position.shape[1]
    span0 = 0.0
    if n_discs:
        finite = frames.position[idx[0]]
        finite = finite[np.all(np.isfinite(finite), axis=1)]
        if len(finite):
            span0 = float(np.ptp(finite[:, 0]))
    radii = _disc_radii(result, n_discs, span0)
    r_max = float(np.nanmax(radii)) if n_discs else 0.0
    x0, x1, y0, y1 = _bounds(frames, idx, r_max)
    L = disp.length
    width_in = 10.0
    aspect = (y1 - y0) / max(x1 - x0, 1e-12)
    panel_h = float(np.clip(width_in * aspect, 0.7, 6.0))
    fig = figure_cls(figsize=(width_in, len(idx) * (panel_h + 0.55) + 0.4), layout="constrained")
    axes = fig.subplots(len(idx), 1, squeeze=False)[:, 0]

    roles = result.disc_role
    if roles is not None and len(roles) == n_discs:
        role_arr = np.asarray(roles, dtype=np.int64)
    else:
        role_arr = np.zeros(n_discs, dtype=np.int64)
    from matplotlib.colors import to_rgba_array

    palette = to_rgba_array([ROLE_COLOURS[k] for k in range(4)] + [_OTHER_COLOUR])
    colours = palette[np.where((role_arr >= 0) & (role_arr < 4), role_arr, 4)]
    diam = 2.0 * radii * L

    for ax, i in zip(axes, idx, strict=True):
        if frames.element_corners is not None and frames.element_corners.shape[1] > 0:
            polys = PolyCollection(
                list(frames.element_corners[i] * L),
                facecolors="0.65",
                edgecolors="0.35",
                linewidths=0.5,
                zorder=1,
            )
            ax.add_collection(polys)
        if n_discs:
            pos = frames.position[i]
            ok = np.all(np.isfinite(pos), axis=1)
            discs = EllipseCollection(
                diam[ok],
                diam[ok],
                np.zeros(int(ok.sum())),
                units="xy",
                offsets=pos[ok] * L,
                offset_transform=ax.transData,
                facecolors=colours[ok],
                edgecolors="none",
                zorder=2,
            )
            ax.add_collection(discs)
        if frames.sph_position is not None:
            _sph_particles(ax, frames, i, L, disp, last=i == idx[-1])
        ax.set_xlim(x0 * L, x1 * L)
        ax.set_ylim(y0 * L, y1 * L)
        ax.set_aspect("equal", adjustable="box")
        ax.set_title(f"t = {frames.time[i]:.3g} s", fontsize=10)
        ax.set_ylabel(f"y ({disp.length_unit})")
        ax.tick_params(labelsize=8)
    axes[-1].set_xlabel(f"x ({disp.length_unit})")

    present = sorted({int(r) for r in np.unique(role_arr)}) if n_discs else []
    handles: list[Any] = [
        Patch(
            color=ROLE_COLOURS.get(r, _OTHER_COLOUR),
            label=result.role_names[r] if 0 <= r < len(result.role_names) else f"role {r}",
        )
        for r in present
    ]
    if frames.element_corners is not None and frames.element_corners.shape[1] > 0:
        handles.append(Patch(facecolor="0.65", edgecolor="0.35", label="elements"))
    if handles:
        axes[0].legend(handles=handles, loc="upper right", fontsize=7, ncol=len(handles))
    return fig


def _sph_particles(ax: Axes, frames: Frames, i: int, L: float, disp: _Display,
                   last: bool) -> None:  # fmt: skip
    """SPH water of frame ``i`` as points coloured by speed (one scale for every snapshot),
    with a colour bar under the last panel."""
    assert frames.sph_position is not None
    pos = frames.sph_position[i] * L
    vel = frames.sph_velocity
    speed = np.hypot(vel[i][:, 0], vel[i][:, 1]) * L if vel is not None else np.zeros(len(pos))
    vmax = float(np.nanmax(np.hypot(vel[..., 0], vel[..., 1]))) * L if vel is not None else 1.0
    # About one point per particle spacing across the panel (10 in wide, 72 points per inch).
    size = max(0.5, (720.0 / max(np.sqrt(len(pos)) * 2.0, 1.0)) ** 2 * 0.05)
    sc = ax.scatter(pos[:, 0], pos[:, 1], c=speed, s=size, cmap="viridis", vmin=0.0,
                    vmax=max(vmax, 1e-12), linewidths=0, zorder=2)  # fmt: skip
    if last:
        ax.figure.colorbar(sc, ax=ax, orientation="horizontal", fraction=0.05, pad=0.25,
                           label=f"SPH water speed ({disp.length_unit}/s)")  # fmt: skip


# -- time series ---------------------------------------------------------------------------


def _mark_peak(ax: Axes, t: float, v: float, colour: str, fmt: str) -> None:
    if not (math.isfinite(t) and math.isfinite(v)):
        return
    ax.plot([t], [v], marker="o", color=colour, markersize=5, zorder=3)
    ax.annotate(
        fmt.format(v=v, t=t),
        (t, v),
        textcoords="offset points",
        xytext=(5, 5),
        fontsize=8,
        color=colour,
    )


def _peak_index(values: np.ndarray, absolute: bool) -> int | None:
    v = np.abs(values) if absolute else values
    finite = np.isfinite(v)
    if not finite.any():
        return None
    return int(np.argmax(np.where(finite, v, -np.inf)))


def _runup(figure_cls: type[Figure], result: Result, disp: _Display) -> Figure:
    fig = figure_cls(figsize=(9, 6), layout="constrained")
    ax_e, ax_i = fig.subplots(2, 1, sharex=True)
    L, u = disp.length, disp.length_unit
    for k, (shore, r) in enumerate(sorted(result.runup.items())):
        colour = f"C{k % 10}"
        ax_e.plot(r.time, r.elevation * L, color=colour, label=shore)
        ax_i.plot(r.time, r.inundation * L, color=colour, label=shore)
        _mark_peak(
            ax_e,
            r.time_of_max_elevation,
            r.max_elevation * L,
            colour,
            "{v:.3g} " + u + " @ {t:.3g} s",
        )
        _mark_peak(
            ax_i,
            r.time_of_max_inundation,
            r.max_inundation * L,
            colour,
            "{v:.3g} " + u + " @ {t:.3g} s",
        )
    ax_e.set_ylabel(f"run-up elevation ({u})")
    ax_e.set_title("Run-up above still-water level")
    ax_i.set_ylabel(f"inundation ({u})")
    ax_i.set_title("Inundation beyond the initial shoreline")
    ax_i.set_xlabel("time (s)")
    for ax in (ax_e, ax_i):
        ax.margins(y=0.15)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    return fig


def _walls(figure_cls: type[Figure], result: Result, disp: _Display) -> Figure:
    fig = figure_cls(figsize=(9, 6), layout="constrained")
    ax_f, ax_m = fig.subplots(2, 1, sharex=True)
    for k, (name, w) in enumerate(sorted(result.walls.items())):
        colour = f"C{k % 10}"
        fn = w.force_nt[:, 0] * disp.force
        m = w.moment * disp.moment
        mean = " (interval mean)" if w.averaged else ""
        ax_f.plot(w.time, fn, color=colour, label=f"{name}{mean}")
        ax_m.plot(w.time, m, color=colour, label=f"{name}{mean}")
        fu = "{v:.4g} " + disp.force_unit + " @ {t:.3g} s"
        mu = "{v:.4g} " + disp.moment_unit + " @ {t:.3g} s"
        # Marked: the step-resolution peaks where recorded (the largest push, the largest |M|),
        # else the extremes of the samples.
        marked = [(ax_f, w.time, fn, True, fu), (ax_m, w.time, m, True, mu)]
        if w.peaks is not None:
            # Each interval's largest step load, at its step: the impacts the means smooth.
            pn = w.peaks.normal * disp.force
            pm = w.peaks.moment * disp.moment
            ax_f.plot(w.peaks.time_normal, pn, color=colour, linewidth=0.6, alpha=0.45,
                      label=f"{name} (step peak)")  # fmt: skip
            ax_m.plot(w.peaks.time_moment, pm, color=colour, linewidth=0.6, alpha=0.45,
                      label=f"{name} (step peak)")  # fmt: skip
            marked = [(ax_f, w.peaks.time_normal, pn, False, fu),
                      (ax_m, w.peaks.time_moment, pm, True, mu)]  # fmt: skip
        for ax, t, v, absolute, fmt in marked:
            i = _peak_index(v, absolute=absolute)
            if i is not None:
                _mark_peak(ax, float(t[i]), float(v[i]), colour, fmt)
    ax_f.set_ylabel(f"normal force ({disp.force_unit})")
    ax_f.set_title("Normal force on wall face (per unit width)")
    ax_m.set_ylabel(f"moment ({disp.moment_unit})")
    ax_m.set_title("Moment about the stated point (per unit width)")
    ax_m.set_xlabel("time (s)")
    for ax in (ax_f, ax_m):
        ax.margins(y=0.15)
        ax.grid(True, alpha=0.3)
        ax.axhline(0.0, color="0.5", linewidth=0.6)
        ax.legend(fontsize=8)
    return fig


def _design_checks(result: Result) -> dict[str, dict[str, Any]]:
    """Per wall, the design-check pressure profile at its critical instant (from the run's
    summary), where one was computed."""
    recs = result.summary.get("recorders", {}) if isinstance(result.summary, dict) else {}
    out = {}
    for key, rec in recs.items():
        if not key.startswith("walls/") or not isinstance(rec, dict):
            continue
        d = rec.get("design_check") or {}
        p = d.get("pressure_at_critical_sliding") if isinstance(d, dict) else None
        if p and p.get("pressure"):
            out[key.split("/", 1)[1]] = p
    return out


def _pressure(figure_cls: type[Figure], checks: dict[str, dict[str, Any]],
              disp: _Display) -> Figure:  # fmt: skip
    """Pressure on each wall's face by height at the critical instant of the sliding check."""
    fig = figure_cls(figsize=(4.5 * len(checks), 5), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(checks)))
    for ax, (name, p) in zip(axes, sorted(checks.items()), strict=True):
        edges = np.asarray(p["bin_edges"], dtype=float) * disp.length
        pressure = np.asarray(p["pressure"], dtype=float) * disp.force / disp.length
        ax.barh(edges[:-1], pressure, height=np.diff(edges), align="edge", color="C0")
        ax.set_ylabel(f"elevation ({disp.length_unit})")
        ax.set_xlabel(f"pressure ({'psf' if disp.length_unit == 'ft' else 'Pa'})")
        ax.set_title(f"{name}: t = {float(p['time']):.3g} s ({p['instant']})", fontsize=9)
        ax.grid(True, alpha=0.3)
    return fig


def _gauges(figure_cls: type[Figure], result: Result, disp: _Display) -> Figure:
    g = result.gauges
    assert g is not None
    fig = figure_cls(figsize=(9, 4.5), layout="constrained")
    ax = fig.subplots()
    L, u = disp.length, disp.length_unit
    n = g.elevation.shape[1]
    for k in range(n):
        x = g.x[k] if k < len(g.x) else math.nan
        ax.plot(g.time, g.elevation[:, k] * L, color=f"C{k % 10}", label=f"x = {x * L:.3g} {u}")
    ax.set_xlabel("time (s)")
    ax.set_ylabel(f"free-surface elevation ({u})")
    ax.set_title("Wave gauges")
    ax.grid(True, alpha=0.3)
    if 0 < n <= 12:
        ax.legend(fontsize=8, ncol=min(n, 4))
    return fig


def _energy(figure_cls: type[Figure], result: Result, disp: _Display) -> Figure:
    e = result.energy
    assert e is not None
    fig = figure_cls(figsize=(9, 4.5), layout="constrained")
    ax = fig.subplots()
    E, u = disp.energy, disp.energy_unit
    ax.plot(e.time, e.kinetic * E, label="kinetic")
    ax.plot(e.time, (e.potential - e.potential[0]) * E, label="potential − potential(t₀)")
    ax.plot(e.time, e.elastic * E, label="elastic")
    ax.plot(e.time, e.dissipated * E, label="dissipated (cumulative)")
    if np.any(e.removed > 0):  # discs taken out at the domain's edge took it with them
        ax.plot(e.time, e.removed * E, label="left the domain (kinetic, cumulative)")
    ax.plot(e.time, e.input * E, label="input (cumulative)")
    ax.plot(e.time, e.balance_error * E, "k--", linewidth=1, label="balance error")
    ax.set_xlabel("time (s)")
    ax.set_ylabel(f"energy ({u})")
    ax.set_title("Energy budget")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return fig
