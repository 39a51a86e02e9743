"""PNG figures (and a movie) of a Tsunami2D :class:`~tsunami2d.results.reader.Result`.

matplotlib is optional (``pip install tsunami2d[plot]``) and imported only when
:func:`plot_result` or :func:`write_movie` is called. Figures are drawn with the object-oriented
API on an Agg canvas, so calling this never changes the pyplot backend of the caller.

Snapshots: every role in its own colour (water, rock, slide, impactor, the elements, SPH water)
with one legend, or the water coloured by speed or, for SPH water, by pressure, on one colour
scale for every panel; the panels in a grid, at evenly spaced round times or at the times asked
for. Gauges: one small panel each, titled with the gauge's position. Axes are in the scene's
unit system (or the one asked for); times in s.
"""

from __future__ import annotations

import importlib.util
import math
import os
import pathlib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from tsunami2d.results.reader import Frames, Result

__all__ = [
    "COLOR_MODES",
    "PlotOptionError",
    "check_movie_path",
    "plot_result",
    "snapshot_frames",
    "write_movie",
]

FT = 0.3048  # m
LBF = 4.4482216152605  # N
LBF_PER_FT = LBF / FT  # N/m, = 14.593902937...
FT_LBF = LBF * FT  # J
PSF = LBF / FT**2  # Pa

#: Colours of the disc roles (codes of ``particles/discs/role``), the elements and SPH water.
ROLE_COLOURS = {
    0: "#3b82c4",  # water: blue
    1: "#7a4a23",  # rock: dark brown
    2: "#e0a12e",  # slide: amber
    3: "#d03a2f",  # impactor: red
}
_OTHER_COLOUR = "#404040"
ELEMENT_FACE = "#b8b8b8"
ELEMENT_EDGE = "#4d4d4d"
SPH_COLOUR = "#1f9e9a"  # SPH water: teal, apart from the disc water's blue

#: What ``color`` may ask for: each role in its colour, or the water by speed or by pressure.
COLOR_MODES = ("body", "speed", "pressure")

#: The design check's names of the instant its pressure profile is taken at, for a title.
_INSTANTS = {
    "min_sliding_factor": "the smallest sliding safety factor",
    "peak_horizontal_force": "the largest horizontal force",
}


class PlotOptionError(ValueError):
    """An option that cannot work with this result (a snapshot time outside the recorded
    frames, pressure colouring without SPH water...); the message says what to choose instead.
    ``option`` names it as the command line does ("times", "color", "movie")."""

    def __init__(self, message: str, option: str) -> None:
        super().__init__(message)
        self.option = option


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
    stress: float
    stress_unit: str

    @property
    def speed_unit(self) -> str:
        return f"{self.length_unit}/s"


_SI = _Display(1.0, "m", 1.0, "N/m", 1.0, "N·m/m", 1.0, "J", 1.0, "Pa")
_US = _Display(
    1 / FT,
    "ft",
    1 / LBF_PER_FT,
    "lbf/ft",
    1 / LBF,
    "lbf·ft/ft",
    1 / FT_LBF,
    "ft·lbf",
    1 / PSF,
    "psf",
)


def _display(result: Result, units: str | None) -> _Display:
    system = (units or result.units or "SI").upper()
    if system not in ("SI", "US"):
        raise ValueError(f"units must be 'SI' or 'US', not {units!r}")
    return _US if system == "US" else _SI


def _num(value: float, sig: int = 3) -> str:
    """A number for a person: ``sig`` significant digits, positional (1000, not 1e+03), with
    thousands separators from 10,000 on; scientific only below 0.001 or from 1e9 on."""
    v = float(value)
    if not math.isfinite(v):
        return str(v)
    if v == 0.0:
        return "0"
    mag = math.floor(math.log10(abs(v)))
    if mag < -3 or mag >= 9:
        return f"{v:.{sig}g}"
    decimals = max(0, sig - 1 - mag)
    v = round(v, sig - 1 - mag)
    if v == 0.0:
        return "0"
    text = f"{v:,.{decimals}f}" if abs(v) >= 10000 else f"{v:.{decimals}f}"
    return text.rstrip("0").rstrip(".") if "." in text else text


def plot_result(
    result: Result,
    out_dir: str | os.PathLike[str],
    *,
    n_snapshots: int = 8,
    times: Sequence[float] | None = None,
    units: str | None = None,
    color: str | None = None,
) -> list[pathlib.Path]:
    """Write PNG figures of ``result`` into ``out_dir`` and return their paths.

    Figures (each only if its data were recorded): ``snapshots.png`` (a grid of frames, every
    role in its own colour with a legend), ``runup.png`` (run-up elevation and inundation vs
    time per shore, maxima marked), ``wall_forces.png`` (normal force and moment vs time per
    wall, peaks marked), ``wall_pressure.png`` (the design check's pressure profile),
    ``gauges.png`` (one small panel per gauge) and ``energy.png``.

    Snapshots: at most ``n_snapshots`` frames at evenly spaced times (round ones, 0, 10, 20 ...
    s, where the frames fall on them), or the frames nearest ``times`` (s). ``color``:
    ``"body"`` (each role its colour), ``"speed"`` (water, discs or SPH, by speed) or
    ``"pressure"`` (SPH water by pressure); default speed for SPH water, body otherwise.

    ``units``: ``"SI"`` (m, N/m, N·m/m, J, Pa) or ``"US"`` (ft, lbf/ft, lbf·ft/ft, ft·lbf,
    psf) for the axes; default ``result.units``, the system the scene was written in.

    Raises :class:`PlotOptionError` for an option this result cannot satisfy (a time outside
    the frames, pressure without SPH water) before anything is written.
    """
    figure_cls, canvas_cls = _matplotlib()
    disp = _display(result, units)
    if n_snapshots < 1:
        raise ValueError("n_snapshots must be at least 1")
    view = None
    if times is not None and (result.frames is None or len(result.frames) == 0):
        raise PlotOptionError("the result has no frames (outputs.frames was not set)", "times")
    if result.frames is not None and len(result.frames) > 0:
        idx = snapshot_frames(result.frames, n_snapshots, times)
        view = _FrameView.build(result, result.frames, idx, disp, color)

    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written: list[pathlib.Path] = []

    def save(fig: Figure, name: str) -> None:
        canvas_cls(fig)
        path = out / name
        fig.savefig(path, dpi=120)
        written.append(path)

    if view is not None:
        save(_snapshots(figure_cls, view), "snapshots.png")
    if result.runup:
        save(_runup(figure_cls, result, disp), "runup.png")
    if result.walls:
        save(_walls(figure_cls, result, disp), "wall_forces.png")
        checks = _design_checks(result)
        if checks:
            save(_pressure(figure_cls, checks, disp), "wall_pressure.png")
    if result.gauges is not None and len(result.gauges.time) > 0:
        save(_gauges(figure_cls, result, disp), "gauges.png")
    if result.energy is not None and len(result.energy.time) > 0:
        save(_energy(figure_cls, result, disp), "energy.png")
    return written


def _matplotlib() -> tuple[Any, Any]:
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError as exc:
        raise ImportError(
            "plot_result needs matplotlib; install it with: pip install 'tsunami2d[plot]'"
        ) from exc
    return Figure, FigureCanvasAgg


# -- snapshots -----------------------------------------------------------------------------

#: Round steps between snapshot times (times 10^k): 0, 10, 20 ... s rather than 0, 8.6, 17 ...
_NICE_STEPS = (1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 7.5, 8.0)


def _frame_interval(time: np.ndarray) -> float:
    d = np.diff(time)
    d = d[d > 0]
    return float(np.median(d)) if len(d) else 0.0


def _nice_step(raw: float) -> float:
    mag = 10.0 ** math.floor(math.log10(raw))
    for m in (*_NICE_STEPS, 10.0):
        if m * mag >= raw * (1.0 - 1e-9):
            return m * mag
    return 10.0 * mag  # pragma: no cover - 10.0 above always matches


def snapshot_frames(
    frames: Frames, n_snapshots: int = 8, times: Sequence[float] | None = None
) -> np.ndarray:
    """Indices of the frames to show, in time order.

    With ``times`` (s): the frame nearest each (a time more than half a frame interval outside
    the recorded frames raises :class:`PlotOptionError`); duplicates are shown once. Without:
    at most ``n_snapshots`` frames at evenly spaced times, round ones (0, 10, 20 ... s) where
    the frames fall on them, else spread evenly from the first frame to the last.
    """
    t = np.asarray(frames.time, dtype=np.float64)
    nf = len(t)
    if nf == 0:
        raise PlotOptionError("the result has no frames (outputs.frames was not set)", "times")
    t0, t1 = float(t[0]), float(t[-1])
    dt = _frame_interval(t)
    if times is not None:
        asked = [float(x) for x in times]
        if not asked:
            raise PlotOptionError("no snapshot time given", "times")
        tol = 0.5 * dt if dt > 0 else 1e-9 * max(1.0, abs(t0))
        every = f" every {_num(dt, 4)} s" if dt > 0 else ""
        chosen = []
        for x in asked:
            if not (math.isfinite(x) and t0 - tol <= x <= t1 + tol):
                raise PlotOptionError(
                    f"no frame near t = {_num(x, 4)} s: the frames span {_num(t0, 4)} to "
                    f"{_num(t1, 4)} s{every}; choose times in that span",
                    "times",
                )
            chosen.append(int(np.argmin(np.abs(t - x))))
        return np.unique(chosen)
    if n_snapshots < 1:
        raise ValueError("n_snapshots must be at least 1")
    if n_snapshots >= nf:
        return np.arange(nf)
    if n_snapshots == 1:
        return np.array([0])
    span = t1 - t0
    if span > 0:
        step = _nice_step(span / (n_snapshots - 1))
        start = math.ceil(t0 / step - 1e-9) * step
        targets = start + step * np.arange(int(math.floor((t1 - start) / step + 1e-9)) + 1)
        idx = np.array([int(np.argmin(np.abs(t - x))) for x in targets], dtype=np.int64)
        # Frames a few steps off the round times count as on them (an adaptive step's
        # frames fall on the first step after each interval).
        on_frames = np.all(np.abs(t[idx] - targets) <= max(1e-3 * step, 0.02 * dt))
        enough = len(np.unique(idx)) >= max(2, n_snapshots - n_snapshots // 4)
        if on_frames and enough:
            return np.unique(idx)
    wanted = np.linspace(t0, t1, n_snapshots)
    return np.unique([int(np.argmin(np.abs(t - x))) for x in wanted])


def _spacing(points: np.ndarray) -> float:
    """Typical distance to the nearest neighbour among ``points`` (n, 2): the median over up
    to 64 of them, against all (an SPH particle's spacing, which the file does not give the
    reader)."""
    p = points[np.all(np.isfinite(points), axis=1)]
    if len(p) < 2:
        return 0.0
    sample = p[np.linspace(0, len(p) - 1, min(64, len(p))).astype(int)]
    nearest = []
    for q in sample:
        d = np.hypot(p[:, 0] - q[0], p[:, 1] - q[1])
        d = d[d > 0]
        if len(d):
            nearest.append(float(d.min()))
    return float(np.median(nearest)) if nearest else 0.0


def _grid_shape(n: int, aspect: float) -> tuple[int, int]:
    """(rows, columns) for ``n`` panels of height/width ``aspect``: a figure about 0.62 as high
    as wide, few empty cells, and more than one column from two panels on."""
    if n <= 1:
        return (1, 1)
    best: tuple[float, int, int] | None = None
    for cols in range(2, min(n, 4) + 1):
        rows = math.ceil(n / cols)
        panel_w = 14.0 / cols
        height = rows * (aspect * panel_w + 0.8) + 0.9
        score = abs(math.log(height / 14.0 / 0.62)) + 0.15 * (rows * cols - n)
        if best is None or score < best[0]:
            best = (score, rows, cols)
    assert best is not None
    return best[1], best[2]


@dataclass
class _FrameView:
    """What every drawn frame shares: the panel's bounds, the particles' sizes and colours and
    one colour scale (display units)."""

    result: Result
    frames: Frames
    idx: np.ndarray
    disp: _Display
    mode: str  # "body", "speed" or "pressure"
    bounds: tuple[float, float, float, float]
    disc_diam: np.ndarray
    disc_rgba: np.ndarray
    disc_valued: np.ndarray  # discs coloured by value (the water, in "speed" mode)
    roles: list[int]
    sph_diam: float
    vmin: float
    vmax: float
    value_label: str

    @property
    def n_discs(self) -> int:
        return int(self.frames.position.shape[1])

    @property
    def has_sph(self) -> bool:
        return self.frames.sph_position is not None and self.frames.sph_position.shape[1] > 0

    @property
    def has_elements(self) -> bool:
        c = self.frames.element_corners
        return c is not None and c.shape[1] > 0

    @property
    def aspect(self) -> float:
        x0, x1, y0, y1 = self.bounds
        return (y1 - y0) / max(x1 - x0, 1e-12)

    @classmethod
    def build(cls, result: Result, frames: Frames, idx: np.ndarray, disp: _Display,
              color: str | None, scale_frames: np.ndarray | None = None) -> _FrameView:  # fmt: skip
        from matplotlib.colors import to_rgba_array

        n_discs = int(frames.position.shape[1])
        has_sph = frames.sph_position is not None and frames.sph_position.shape[1] > 0
        roles = result.disc_role
        role_arr = (
            np.asarray(roles, dtype=np.int64)
            if roles is not None and len(roles) == n_discs
            else np.zeros(n_discs, dtype=np.int64)
        )
        water_discs = role_arr == 0
        speed_ok = (has_sph and frames.sph_velocity is not None) or (
            n_discs > 0 and frames.velocity is not None and bool(water_discs.any())
        )
        if color is None:
            mode = "speed" if has_sph and frames.sph_velocity is not None else "body"
        elif color in COLOR_MODES:
            mode = color
        else:
            raise PlotOptionError(
                f"color must be one of {', '.join(COLOR_MODES)}, not {color!r}", "color"
            )
        if mode == "pressure" and (not has_sph or frames.sph_pressure is None):
            raise PlotOptionError(
                "colouring by pressure needs SPH water (disc water carries no pressure); "
                "choose speed or body",
                "color",
            )
        if mode == "speed" and not speed_ok:
            raise PlotOptionError(
                "colouring by speed needs the water's velocities, which this result did not "
                "record (no water, or outputs.frames.velocity = false); choose body",
                "color",
            )

        L = disp.length
        radii = _disc_radii(result, frames, n_discs)
        r_max = float(np.nanmax(radii)) if n_discs else 0.0
        sph_diam = _spacing(frames.sph_position[idx[0]]) if has_sph else 0.0  # type: ignore[index]
        bounds = _bounds(frames, idx, max(r_max, 0.5 * sph_diam))
        palette = to_rgba_array([ROLE_COLOURS[k] for k in range(4)] + [_OTHER_COLOUR])
        rgba = palette[np.where((role_arr >= 0) & (role_arr < 4), role_arr, 4)]
        valued = water_discs & (mode == "speed") & (frames.velocity is not None)

        vmin, vmax, label = 0.0, 1.0, ""
        scale = idx if scale_frames is None else scale_frames
        if mode != "body":
            values = [
                v
                for i in scale
                for v in (
                    _sph_values(frames, int(i), mode, disp),
                    _disc_speed(frames, int(i), valued, disp),
                )  # fmt: skip
                if v is not None and v.size
            ]
            allv = np.concatenate(values) if values else np.zeros(1)
            allv = allv[np.isfinite(allv)]
            if allv.size == 0:
                allv = np.zeros(1)
            hi = float(np.percentile(allv, 99.5)) if allv.size > 200 else float(allv.max())
            if mode == "speed":
                vmin, vmax = 0.0, max(hi, 1e-12)
                water = "SPH water" if has_sph else "water"
                label = f"{water} speed ({disp.speed_unit})"
            else:
                lo = float(np.percentile(allv, 0.5)) if allv.size > 200 else float(allv.min())
                vmin, vmax = min(0.0, lo), max(hi, min(0.0, lo) + 1e-12)
                label = f"SPH water pressure ({disp.stress_unit})"
        present = sorted({int(r) for r in np.unique(role_arr[~valued])}) if n_discs else []
        return cls(result=result, frames=frames, idx=idx, disp=disp, mode=mode,
                   bounds=tuple(b * L for b in bounds),  # type: ignore[arg-type]
                   disc_diam=2.0 * radii * L, disc_rgba=rgba, disc_valued=valued,
                   roles=present, sph_diam=sph_diam * L, vmin=vmin, vmax=vmax,
                   value_label=label)  # fmt: skip

    @property
    def extend(self) -> str:
        """The colour bar's open ends: values beyond the scale are drawn in its end colour."""
        return "both" if self.mode == "pressure" else "max"

    def cmap(self) -> str:
        return "plasma" if self.mode == "pressure" else "viridis"

    def draw(self, ax: Axes, i: int) -> Any:
        """Draw frame ``i`` into ``ax``; returns the collection coloured by value, if any."""
        from matplotlib.collections import EllipseCollection, PolyCollection
        from matplotlib.colors import Normalize

        fr, L = self.frames, self.disp.length
        norm = Normalize(self.vmin, self.vmax)
        mappable = None
        if self.has_elements:
            assert fr.element_corners is not None
            ax.add_collection(PolyCollection(
                list(fr.element_corners[i] * L), facecolors=ELEMENT_FACE,
                edgecolors=ELEMENT_EDGE, linewidths=0.6, zorder=1,
            ))  # fmt: skip

        def discs(xy: np.ndarray, diam: np.ndarray, **kw: Any) -> EllipseCollection:
            coll = EllipseCollection(diam, diam, np.zeros(len(xy)), units="xy", offsets=xy,
                                     offset_transform=ax.transData, edgecolors="none",
                                     zorder=2, **kw)  # fmt: skip
            ax.add_collection(coll)
            return coll

        if self.n_discs:
            pos = fr.position[i]
            ok = np.all(np.isfinite(pos), axis=1)
            solid = ok & ~self.disc_valued
            if solid.any():
                discs(pos[solid] * L, self.disc_diam[solid], facecolors=self.disc_rgba[solid])
            wet = ok & self.disc_valued
            speed = _disc_speed(fr, i, self.disc_valued, self.disp)
            if wet.any() and speed is not None:
                mappable = discs(pos[wet] * L, self.disc_diam[wet], cmap=self.cmap(), norm=norm)
                mappable.set_array(speed[ok[self.disc_valued]])
        if self.has_sph:
            assert fr.sph_position is not None
            pos = fr.sph_position[i]
            ok = np.all(np.isfinite(pos), axis=1)
            diam = np.full(int(ok.sum()), self.sph_diam)
            if self.mode == "body":
                discs(pos[ok] * L, diam, facecolors=SPH_COLOUR)
            else:
                values = _sph_values(fr, i, self.mode, self.disp)
                assert values is not None
                mappable = discs(pos[ok] * L, diam, cmap=self.cmap(), norm=norm)
                mappable.set_array(values[ok])
        x0, x1, y0, y1 = self.bounds
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.set_aspect("equal", adjustable="box")
        return mappable

    def legend_handles(self) -> list[Any]:
        from matplotlib.patches import Patch

        names = self.result.role_names
        handles: list[Any] = [
            Patch(color=ROLE_COLOURS.get(r, _OTHER_COLOUR),
                  label=names[r] if 0 <= r < len(names) else f"role {r}")
            for r in self.roles
        ]  # fmt: skip
        if self.has_sph and self.mode == "body":
            handles.append(Patch(color=SPH_COLOUR, label="SPH water"))
        if self.has_elements:
            handles.append(Patch(facecolor=ELEMENT_FACE, edgecolor=ELEMENT_EDGE, label="elements"))
        return handles


def _disc_speed(frames: Frames, i: int, valued: np.ndarray, disp: _Display) -> np.ndarray | None:
    """Speeds (display units) of the discs coloured by value in frame ``i`` (finite ones)."""
    if frames.velocity is None or not valued.any():
        return None
    pos = frames.position[i][valued]
    v = frames.velocity[i][valued]
    ok = np.all(np.isfinite(pos), axis=1)
    return np.asarray(np.hypot(v[ok, 0], v[ok, 1]) * disp.length)


def _sph_values(frames: Frames, i: int, mode: str, disp: _Display) -> np.ndarray | None:
    """Speed or pressure (display units) of every SPH particle in frame ``i``."""
    if frames.sph_position is None:
        return None
    if mode == "pressure" and frames.sph_pressure is not None:
        return np.asarray(frames.sph_pressure[i] * disp.stress)
    if mode == "speed" and frames.sph_velocity is not None:
        v = frames.sph_velocity[i]
        return np.asarray(np.hypot(v[:, 0], v[:, 1]) * disp.length)
    return None


def _disc_radii(result: Result, frames: Frames, n_discs: int) -> np.ndarray:
    r = result.disc_radius
    if r is not None and len(r) == n_discs:
        return np.asarray(r, dtype=np.float64)
    if r is not None and len(r) > 0:
        return np.full(n_discs, float(np.nanmean(r)))
    span = 0.0
    if n_discs:
        p = frames.position[0]
        p = p[np.all(np.isfinite(p), axis=1)]
        span = float(np.ptp(p[:, 0])) if len(p) else 0.0
    return np.full(n_discs, 0.003 * span if span > 0 else 0.01)


def _bounds(frames: Frames, idx: np.ndarray, radius: float) -> tuple[float, float, float, float]:
    """The panel's extent (m): the elements and the particles of the frames shown, the few
    particles thrown far (spray) left out (the 0.2 % farthest each way, from 500 particles)."""
    parts = [frames.position[idx].reshape(-1, 2)]
    if frames.sph_position is not None:
        parts.append(frames.sph_position[idx].reshape(-1, 2))
    p = np.concatenate(parts)
    p = p[np.all(np.isfinite(p), axis=1)]
    boxes = []
    if len(p) >= 500:
        lo, hi = np.percentile(p, 0.2, axis=0), np.percentile(p, 99.8, axis=0)
        boxes.append((lo[0] - radius, hi[0] + radius, lo[1] - radius, hi[1] + radius))
    elif len(p):
        lo, hi = p.min(axis=0), p.max(axis=0)
        boxes.append((lo[0] - radius, hi[0] + radius, lo[1] - radius, hi[1] + radius))
    if frames.element_corners is not None and frames.element_corners.shape[1] > 0:
        c = frames.element_corners[idx].reshape(-1, 2)
        c = c[np.all(np.isfinite(c), axis=1)]
        if len(c):
            boxes.append((c[:, 0].min(), c[:, 0].max(), c[:, 1].min(), c[:, 1].max()))
    if not boxes:
        return (0.0, 1.0, 0.0, 1.0)
    b = np.array(boxes, dtype=np.float64)
    x0, x1, y0, y1 = b[:, 0].min(), b[:, 1].max(), b[:, 2].min(), b[:, 3].max()
    pad = 0.03 * max(x1 - x0, y1 - y0, 1e-9)
    return (float(x0 - pad), float(x1 + pad), float(y0 - pad), float(y1 + pad))


def _snapshots(figure_cls: type[Figure], view: _FrameView) -> Figure:
    n = len(view.idx)
    rows, cols = _grid_shape(n, view.aspect)
    panel_w = 14.0 / cols if cols > 1 else 10.0
    panel_h = float(np.clip(view.aspect * panel_w, 0.8, 9.0))
    extra = 1.1 if view.mode != "body" else 0.6
    fig = figure_cls(figsize=(cols * panel_w, rows * (panel_h + 0.8) + extra),
                     layout="constrained")  # fmt: skip
    axes = fig.subplots(rows, cols, squeeze=False, sharex=True, sharey=True)
    u = view.disp.length_unit
    mappable = None
    for k, ax in enumerate(axes.flat):
        r, c = divmod(k, cols)
        if k >= n:
            ax.set_axis_off()
            continue
        i = int(view.idx[k])
        mappable = view.draw(ax, i) or mappable
        ax.set_title(f"t = {_num(float(view.frames.time[i]))} s", fontsize=10)
        bottom = r == rows - 1 or k + cols >= n  # nothing drawn below this panel
        ax.tick_params(labelsize=8, labelbottom=bottom, labelleft=c == 0)
        if bottom:
            ax.set_xlabel(f"x ({u})", fontsize=9)
        if c == 0:
            ax.set_ylabel(f"y ({u})", fontsize=9)
    if mappable is not None:  # before the legend: the layout then keeps room for both
        fig.colorbar(mappable, ax=axes.ravel().tolist(), location="bottom", shrink=0.5,
                     aspect=40, label=view.value_label, extend=view.extend)  # fmt: skip
    handles = view.legend_handles()
    if handles:
        fig.legend(handles=handles, loc="outside upper center", ncols=len(handles),
                   fontsize=9, frameon=False)  # fmt: skip
    return fig


def check_movie_path(path: str | os.PathLike[str]) -> pathlib.Path:
    """``path`` as a movie :func:`write_movie` can write (a .gif, or a .mp4 where imageio-ffmpeg
    is installed); raises :class:`PlotOptionError` otherwise."""
    out = pathlib.Path(path)
    kind = out.suffix.lower()
    if kind not in (".gif", ".mp4"):
        raise PlotOptionError(f"a movie is a .mp4 or .gif file, not {out.name!r}", "movie")
    if kind == ".mp4" and importlib.util.find_spec("imageio_ffmpeg") is None:
        raise PlotOptionError(
            "an .mp4 movie needs imageio-ffmpeg (pip install imageio-ffmpeg, whose wheel "
            "ships ffmpeg); or write a .gif",
            "movie",
        )
    return out


def write_movie(
    result: Result,
    path: str | os.PathLike[str],
    *,
    units: str | None = None,
    color: str | None = None,
    fps: float = 10.0,
) -> pathlib.Path:
    """Render every frame of ``result`` to a video at ``path`` and return it: ``.gif``
    (Pillow, which matplotlib brings) or ``.mp4`` (needs ``pip install imageio-ffmpeg``, whose
    wheel ships ffmpeg). Each frame is stamped with its simulated time; ``units`` and
    ``color`` as for :func:`plot_result`, one colour scale for the whole video."""
    figure_cls, canvas_cls = _matplotlib()
    out = check_movie_path(path)
    frames = result.frames
    if frames is None or len(frames) == 0:
        raise PlotOptionError(
            "the result has no frames to animate (outputs.frames was not set)", "movie"
        )
    ffmpeg: Any = None
    if out.suffix.lower() == ".mp4":
        import imageio_ffmpeg

        ffmpeg = imageio_ffmpeg
    from PIL import Image  # matplotlib's own dependency

    disp = _display(result, units)
    every = np.arange(len(frames))
    view = _FrameView.build(result, frames, every, disp, color, scale_frames=every)
    width_px = 1280 if ffmpeg is not None else 800
    dpi = 100
    h_in = float(np.clip(view.aspect * width_px / dpi * 0.9, 2.0, 9.0)) + 0.9
    height_px = int(round(h_in * dpi / 16.0)) * 16  # a multiple of 16 for the video codec
    fig = figure_cls(figsize=(width_px / dpi, height_px / dpi), dpi=dpi, layout="constrained")
    canvas = canvas_cls(fig)
    ax = fig.subplots()
    u = disp.length_unit
    images: list[Any] = []
    writer = None
    dt = _frame_interval(np.asarray(frames.time, dtype=np.float64))
    decimals = 1 + max(0, min(6, math.ceil(-math.log10(dt) - 1e-9))) if dt > 0 else 3
    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        for k, i in enumerate(every):
            ax.cla()
            mappable = view.draw(ax, int(i))
            ax.set_xlabel(f"x ({u})")
            ax.set_ylabel(f"y ({u})")
            stamp = f"t = {float(frames.time[i]):.{decimals}f} s"
            ax.text(0.01, 0.98, stamp, transform=ax.transAxes,
                    ha="left", va="top", fontsize=12, family="monospace",
                    bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "none"})  # fmt: skip
            if k == 0:
                handles = view.legend_handles()
                if handles:
                    fig.legend(handles=handles, loc="outside upper center",
                               ncols=len(handles), fontsize=9, frameon=False)  # fmt: skip
                if mappable is not None:
                    fig.colorbar(mappable, ax=ax, location="bottom", shrink=0.5, aspect=40,
                                 label=view.value_label, extend=view.extend)  # fmt: skip
            canvas.draw()
            if k == 0:
                fig.set_layout_engine("none")  # the first frame's layout for every frame
            rgb = np.asarray(canvas.buffer_rgba())[..., :3].copy()
            if ffmpeg is not None:
                if writer is None:
                    size = (rgb.shape[1], rgb.shape[0])
                    writer = ffmpeg.write_frames(os.fspath(out), size, fps=fps,
                                                 macro_block_size=16)  # fmt: skip
                    writer.send(None)
                writer.send(rgb.tobytes())
            else:
                images.append(Image.fromarray(rgb).convert("P", palette=Image.Palette.ADAPTIVE))
    finally:
        if writer is not None:
            writer.close()
    if ffmpeg is None:
        images[0].save(out, save_all=True, append_images=images[1:],
                       duration=int(round(1000.0 / fps)), loop=0)  # fmt: skip
    return out


# -- time series ---------------------------------------------------------------------------


def _readable_ticks(ax: Axes) -> None:
    """Large or small values as "×10⁶" over the axis, not "1e6"."""
    ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 5), useMathText=True)


def _mark_peak(ax: Axes, t: float, v: float, colour: str, unit: str) -> None:
    """A dot on the peak, labelled with its value and time ("238 ft at t = 59.4 s")."""
    if not (math.isfinite(t) and math.isfinite(v)):
        return
    ax.plot([t], [v], marker="o", color=colour, markersize=5, zorder=3)
    x0, x1 = ax.get_xlim()
    right = x1 > x0 and (t - x0) / (x1 - x0) > 0.75  # label to the left, inside the axes
    ax.annotate(
        f"{_num(v)} {unit} at t = {_num(t)} s",
        (t, v),
        textcoords="offset points",
        xytext=(-5, 5) if right else (5, 5),
        ha="right" if right else "left",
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
        _mark_peak(ax_e, r.time_of_max_elevation, r.max_elevation * L, colour, u)
        _mark_peak(ax_i, r.time_of_max_inundation, r.max_inundation * L, colour, u)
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
        fu, mu = disp.force_unit, disp.moment_unit
        px, py = (float(c) * disp.length for c in w.moment_point)
        about = (f", about ({_num(px, 4)}, {_num(py, 4)}) {disp.length_unit}"
                 if math.isfinite(px) and math.isfinite(py) else "")  # fmt: skip
        ax_f.plot(w.time, fn, color=colour, label=f"{name}{mean}")
        ax_m.plot(w.time, m, color=colour, label=f"{name}{mean}{about}")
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
    ax_f.set_title("Normal force on the wall's face (per unit width)")
    ax_m.set_ylabel(f"moment ({disp.moment_unit})")
    ax_m.set_title("Moment on the wall (per unit width, counter-clockwise positive)")
    ax_m.set_xlabel("time (s)")
    for ax in (ax_f, ax_m):
        ax.margins(y=0.15)
        ax.grid(True, alpha=0.3)
        ax.axhline(0.0, color="0.5", linewidth=0.6)
        ax.legend(fontsize=8)
        _readable_ticks(ax)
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
        instant = str(p.get("instant", ""))
        why = _INSTANTS.get(instant, instant.replace("_", " "))
        ax.set_title(f"{name}: pressure at t = {_num(float(p['time']))} s\n"
                     f"the instant of {why}", fontsize=9)  # fmt: skip
        ax.grid(True, alpha=0.3)
    return fig


def _gauges(figure_cls: type[Figure], result: Result, disp: _Display) -> Figure:
    """One small panel per gauge, in order of x, on shared axes, each titled with its x."""
    g = result.gauges
    assert g is not None
    L, u = disp.length, disp.length_unit
    n = g.elevation.shape[1]
    x = np.array([g.x[k] if k < len(g.x) else math.nan for k in range(n)], dtype=np.float64)
    order = sorted(range(n), key=lambda k: (not math.isfinite(x[k]), x[k]))
    cols = 1 if n <= 5 else 2 if n <= 12 else 3
    rows = max(1, math.ceil(n / cols))
    fig = figure_cls(figsize=(9.0 if cols == 1 else 5.0 * cols, 0.9 + 1.55 * rows),
                     layout="constrained")  # fmt: skip
    axes = fig.subplots(rows, cols, squeeze=False, sharex=True, sharey=True)
    dry = False
    for k, ax in enumerate(axes.flat):
        r, c = divmod(k, cols)
        if k >= n:
            ax.set_axis_off()
            continue
        j = order[k]
        eta = g.elevation[:, j] * L
        dry = dry or bool(np.isnan(eta).any())
        ax.plot(g.time, eta, color="C0", linewidth=0.9)
        ax.axhline(0.0, color="0.5", linewidth=0.6)
        where = f"x = {_num(x[j] * L, 4)} {u}" if math.isfinite(x[j]) else f"gauge {j + 1}"
        ax.set_title(where, fontsize=9, loc="left")
        ax.grid(True, alpha=0.3)
        ax.tick_params(labelsize=8, labelbottom=r == rows - 1 or k + cols >= n,
                       labelleft=c == 0)  # fmt: skip
    fig.suptitle("Wave gauges: free-surface elevation above still water"
                 + (" (gaps: the gauge was dry)" if dry else ""), fontsize=11)  # fmt: skip
    fig.supxlabel("time (s)", fontsize=10)
    fig.supylabel(f"elevation ({u})", fontsize=10)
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
    _readable_ticks(ax)
    return fig
