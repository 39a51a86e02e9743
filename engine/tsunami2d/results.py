"""HDF5 result files of a Tsunami2D run: the engine's writer and everyone else's reader.

Contract
--------
* One run writes one HDF5 file laid out after the H5MD 1.1 conventions (``/h5md`` root group,
  time-dependent groups holding ``step``, ``time`` and ``value`` datasets). The full layout is
  documented in ``docs/results-format.md``.
* **All numbers are SI** (m, s, kg, N, J; per unit width where the model is 2-D: N/m, N·m/m),
  whatever unit system the scene was written in. Every dataset carries a ``unit`` attribute
  (``"1"`` for dimensionless numbers, indices and text). The scene is stored verbatim (its own
  units) in ``/parameters/scene``; ``/parameters`` attribute ``units`` says which system that was.
* Data are appended while the run proceeds. The file is written as ``<path>.partial`` and only
  renamed (atomically, :func:`os.replace`) to ``<path>`` by :meth:`ResultWriter.close`; so a file at
  the final name is always closed and complete in structure. Root attribute ``status`` is
  ``"complete"``, ``"incomplete"`` (an error stopped the run; see ``diagnosis``) or
  ``"cancelled"``; a ``.partial`` file whose writer never closed it has ``status = "running"``
  and reads back as ``"incomplete"``.
* Only what a scene asks for is recorded; anything not recorded is simply absent from the file
  and reads back as ``None`` (or an empty dict / list).
* :func:`open_result` loads everything into numpy arrays and closes the file; the returned
  :class:`Result` and its parts are frozen dataclasses.
"""

from __future__ import annotations

import json
import math
import os
import pathlib
import time as _time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from datetime import datetime, timezone
from types import TracebackType
from typing import Any

import h5py
import numpy as np
from numpy.typing import DTypeLike, NDArray

__all__ = [
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "ROLE_NAMES",
    "STATUSES",
    "Energy",
    "Frames",
    "Gauges",
    "Result",
    "ResultWriter",
    "Runup",
    "TimeSeries",
    "WallForces",
    "WallPeaks",
    "open_result",
    "partial_path",
]

FORMAT_NAME = "tsunami2d-result"
"""Value of the root attribute ``format``."""
FORMAT_VERSION = 1
"""Value of the root attribute ``format_version``; bumped on incompatible layout changes."""
H5MD_VERSION = (1, 1)
STATUSES = ("complete", "incomplete", "cancelled")
"""Final values of the root attribute ``status``."""
ROLE_NAMES = ("water", "rock", "slide", "impactor")
"""Meaning of ``particles/discs/role`` (index -> name) unless the file says otherwise."""
PARTIAL_SUFFIX = ".partial"

_RUNNING = "running"
# Superblock v2 (HDF5 1.8 format): a file whose writer died can still be opened, unlike the
# v1.10+ format, which marks files "open for write" until closed properly.
_LIBVER = ("v108", "v108")
_BLOCK_BYTES = 1 << 20  # append buffer / chunk target size per time series
_MAX_BLOCK_ROWS = 4096
_INDEX_CHUNK = 1024
_DEFAULT_UNITS = {
    "radius": "m",
    "mass": "kg",
    "x": "m",
    "y": "m",
    "body": "1",
    "role": "1",
    "id": "1",
    "index": "1",
}
_STR_DTYPE = h5py.string_dtype(encoding="utf-8")

FloatArray = NDArray[np.floating[Any]]


def partial_path(path: str | os.PathLike[str]) -> pathlib.Path:
    """Return the name a result is written under until it is closed: ``<path>.partial``."""
    return pathlib.Path(f"{os.fspath(path)}{PARTIAL_SUFFIX}")


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    if isinstance(obj, (set, frozenset, tuple)):
        return list(obj)
    raise TypeError(f"cannot store {type(obj).__name__} in a result file: {obj!r}")


def _dumps(obj: Any) -> str:
    return json.dumps(obj, default=_json_default)


def _clean_path(path: str) -> str:
    clean = path.strip("/")
    if not clean or any(not part for part in clean.split("/")):
        raise ValueError(f"invalid group path {path!r}")
    return clean


def _attr_value(value: Any) -> Any:
    """Convert a Python value into something h5py stores as an attribute."""
    if isinstance(value, (str, bool, int, float, np.generic)):
        return value
    if value is None or isinstance(value, Mapping):
        return _dumps(value)
    arr = np.asarray(value)
    if arr.dtype.kind in "biuf":
        return arr
    if arr.dtype.kind == "U":
        return arr.astype(object) if arr.size else _dumps(value)
    return _dumps(value)


def _write_text(group: h5py.Group, name: str, text: str) -> None:
    if name in group:
        del group[name]
    ds = group.create_dataset(name, data=text, dtype=_STR_DTYPE)
    ds.attrs["unit"] = "1"


class TimeSeries:
    """An H5MD time-dependent group: datasets ``step`` (int64), ``time`` (float64, s) and ``value``.

    ``value`` has shape ``(n_samples,) + value_shape`` and carries the ``unit`` given to
    :meth:`ResultWriter.time_series`. Appends are buffered in memory in blocks of about 1 MiB
    (one sample per block for large frames) and written with one resize per block, so 10^5
    appends stay fast; the datasets on disk always hold exactly the samples written so far
    (no padding to trim). Buffers are written by :meth:`ResultWriter.flush` and
    :meth:`ResultWriter.close` (and every ``flush_interval`` seconds by the writer).
    """

    def __init__(
        self,
        writer: ResultWriter,
        group: h5py.Group,
        *,
        unit: str,
        value_shape: tuple[int, ...],
        dtype: DTypeLike,
    ) -> None:
        self._writer = writer
        self.path: str = group.name.lstrip("/")
        self.unit = unit
        self.value_shape = tuple(int(n) for n in value_shape)
        self.dtype = np.dtype(dtype)
        sample_bytes = max(1, math.prod(self.value_shape) * self.dtype.itemsize)
        self._block = max(1, min(_MAX_BLOCK_ROWS, _BLOCK_BYTES // sample_bytes))
        self._step_ds = group.create_dataset(
            "step", shape=(0,), maxshape=(None,), dtype=np.int64, chunks=(_INDEX_CHUNK,)
        )
        self._step_ds.attrs["unit"] = "1"
        self._time_ds = group.create_dataset(
            "time", shape=(0,), maxshape=(None,), dtype=np.float64, chunks=(_INDEX_CHUNK,)
        )
        self._time_ds.attrs["unit"] = "s"
        self._value_ds = group.create_dataset(
            "value",
            shape=(0, *self.value_shape),
            maxshape=(None, *self.value_shape),
            dtype=self.dtype,
            chunks=(self._block, *self.value_shape) if all(self.value_shape) else None,
        )
        self._value_ds.attrs["unit"] = unit
        self._steps = np.empty(self._block, dtype=np.int64)
        self._times = np.empty(self._block, dtype=np.float64)
        self._values = np.empty((self._block, *self.value_shape), dtype=self.dtype)
        self._n_buffered = 0
        self._n_written = 0

    def __len__(self) -> int:
        return self._n_written + self._n_buffered

    def append(self, step: int, time: float, value: float | np.ndarray) -> None:
        """Append one sample: integer time step, time in s, value in this series' unit.

        ``value`` must have exactly ``value_shape`` (a plain number when ``value_shape == ()``).
        """
        if self._writer.closed:
            raise RuntimeError(f"cannot append to {self.path!r}: the result file is closed")
        if np.shape(value) != self.value_shape:
            raise ValueError(
                f"{self.path}: value of shape {np.shape(value)} appended to a series of "
                f"value shape {self.value_shape}"
            )
        i = self._n_buffered
        self._steps[i] = step
        self._times[i] = time
        self._values[i] = value
        self._n_buffered = i + 1
        if self._n_buffered == self._block:
            self._write_buffer()
        self._writer._maybe_autoflush()

    def _write_buffer(self) -> None:
        n = self._n_buffered
        if n == 0:
            return
        start, stop = self._n_written, self._n_written + n
        self._step_ds.resize((stop,))
        self._step_ds[start:stop] = self._steps[:n]
        self._time_ds.resize((stop,))
        self._time_ds[start:stop] = self._times[:n]
        self._value_ds.resize((stop, *self.value_shape))
        self._value_ds[start:stop] = self._values[:n]
        self._n_written = stop
        self._n_buffered = 0


class ResultWriter:
    """Writes one run's results, incrementally, to ``<path>.partial``; renamed to ``path`` on close.

    Parameters
    ----------
    path:
        Final file name (``.h5`` recommended). Data go to ``<path>.partial`` until :meth:`close`.
    scene_json:
        The scene exactly as given (JSON text, in the scene's own units).
    units:
        ``"SI"`` or ``"US"``: the unit system the scene was written in. Data are always SI.
    engine_version:
        Version string of the engine writing the file.
    plan:
        The run plan (time step, durations, output intervals ...), stored as JSON.
    metadata:
        Free-form JSON-serialisable dict (user, job id ...).
    flush_interval:
        Seconds between automatic flushes triggered by appends (``None``: only explicit flushes).

    Use as a context manager: leaving the ``with`` block normally closes with status
    ``"complete"``; an exception closes with ``"incomplete"`` and ``diagnosis=repr(exc)``
    (``"cancelled"`` for :class:`KeyboardInterrupt`) and propagates.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        scene_json: str,
        units: str,
        engine_version: str,
        plan: dict[str, Any],
        metadata: dict[str, Any] | None = None,
        flush_interval: float | None = 10.0,
    ) -> None:
        if units not in ("SI", "US"):
            raise ValueError(f"units must be 'SI' or 'US', not {units!r}")
        if not isinstance(scene_json, str):
            raise TypeError("scene_json must be the scene's JSON text (str)")
        try:
            json.loads(scene_json)
        except json.JSONDecodeError as exc:
            raise ValueError(f"scene_json is not valid JSON: {exc}") from exc
        plan_json = _dumps(plan)
        metadata_json = _dumps(metadata if metadata is not None else {})

        self.path = pathlib.Path(path)
        self.partial_path = partial_path(path)
        self._series: dict[str, TimeSeries] = {}
        self._closed = False
        self._flush_interval = flush_interval
        self._last_flush = _time.monotonic()

        created = _now()
        self._file = h5py.File(self.partial_path, "w", libver=_LIBVER)
        f = self._file
        try:
            f.attrs["format"] = FORMAT_NAME
            f.attrs["format_version"] = FORMAT_VERSION
            f.attrs["status"] = _RUNNING
            f.attrs["created"] = created
            h5md = f.create_group("h5md")
            h5md.attrs["version"] = np.array(H5MD_VERSION, dtype=np.int32)
            h5md.create_group("author").attrs["name"] = "Tsunami2D user"
            creator = h5md.create_group("creator")
            creator.attrs["name"] = "tsunami2d"
            creator.attrs["version"] = engine_version
            params = f.create_group("parameters")
            params.attrs["units"] = units
            params.attrs["engine_version"] = engine_version
            params.attrs["created"] = created
            _write_text(params, "scene", scene_json)
            _write_text(params, "plan", plan_json)
            _write_text(params, "metadata", metadata_json)
            f.flush()
        except BaseException:
            f.close()
            raise

    # -- state -----------------------------------------------------------------------------
    @property
    def closed(self) -> bool:
        """True once :meth:`close` has run."""
        return self._closed

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError(f"result file {self.path} is already closed")

    def _group(self, path: str) -> h5py.Group:
        clean = _clean_path(path)
        group = self._file.require_group(clean)
        parts = clean.split("/")
        if parts[0] == "particles" and len(parts) >= 2:
            # H5MD: every particles group has a box; the 2-D domain is open (no periodicity).
            particles = self._file[f"particles/{parts[1]}"]
            if "box" not in particles:
                box = particles.create_group("box")
                box.attrs["dimension"] = 2
                box.attrs["boundary"] = np.array(["none", "none"], dtype=object)
        return group

    # -- static data -----------------------------------------------------------------------
    def write_static(
        self,
        group: str,
        datasets: Mapping[str, Any],
        units: Mapping[str, str] | None = None,
        attrs: Mapping[str, Any] | None = None,
    ) -> None:
        """Write time-independent arrays (and group attributes) under ``group``.

        ``units`` maps dataset name -> unit string (SI, e.g. ``"m"``, ``"kg"``). Without an
        entry, well-known names get their unit (radius m, mass kg, x/y m, body/role/id/index 1),
        integer and boolean arrays get ``"1"``, and other floating arrays raise ``ValueError``.
        ``attrs`` values are scalars, strings, numeric lists/arrays, or anything JSON-able
        (stored as JSON text). Existing datasets of the same name are replaced.
        """
        self._check_open()
        g = self._group(group)
        units = units or {}
        for name, data in datasets.items():
            arr = np.asarray(data)
            if arr.dtype.kind in "UO":
                self.write_strings(group, name, [str(v) for v in arr.ravel()])
                continue
            unit = units.get(name) or _DEFAULT_UNITS.get(name)
            if unit is None:
                if arr.dtype.kind in "biu":
                    unit = "1"
                else:
                    raise ValueError(f"{group}/{name}: give its unit in units={{{name!r}: ...}}")
            if name in g:
                del g[name]
            ds = g.create_dataset(name, data=arr)
            ds.attrs["unit"] = unit
        for key, value in (attrs or {}).items():
            g.attrs[key] = _attr_value(value)

    def set_attrs(self, group: str, **attrs: Any) -> None:
        """Set attributes of ``group`` (created if needed); values as for ``write_static``."""
        self.write_static(group, {}, attrs=attrs)

    def write_strings(self, group: str, name: str, values: Sequence[str]) -> None:
        """Write a 1-D UTF-8 string dataset ``group/name`` (e.g. element or body names)."""
        self._check_open()
        g = self._group(group)
        if name in g:
            del g[name]
        items = [str(v) for v in values]
        ds = g.create_dataset(name, shape=(len(items),), dtype=_STR_DTYPE)
        if items:
            ds[...] = np.array(items, dtype=object)
        ds.attrs["unit"] = "1"

    def time_series(
        self,
        path: str,
        *,
        unit: str,
        value_shape: tuple[int, ...] = (),
        dtype: DTypeLike = np.float64,
    ) -> TimeSeries:
        """Return the time series at ``path`` (created on first call; same object afterwards).

        ``unit`` is the SI unit of ``value`` (``"m"``, ``"N/m"``, ``"J"`` ...); each sample has
        shape ``value_shape``. Calling again with a different unit/shape/dtype raises.
        """
        self._check_open()
        clean = _clean_path(path)
        existing = self._series.get(clean)
        if existing is not None:
            if (
                existing.unit != unit
                or existing.value_shape != tuple(value_shape)
                or existing.dtype != np.dtype(dtype)
            ):
                raise ValueError(
                    f"time series {clean!r} already exists with unit {existing.unit!r}, "
                    f"value shape {existing.value_shape}, dtype {existing.dtype}"
                )
            return existing
        if clean in self._file:
            raise ValueError(f"{clean!r} already exists in the file and is not a time series")
        series = TimeSeries(
            self, self._group(clean), unit=unit, value_shape=tuple(value_shape), dtype=dtype
        )
        self._series[clean] = series
        return series

    def write_summary(self, summary: Mapping[str, Any]) -> None:
        """Store the run summary under ``/summary``: nested dicts become subgroups, other values
        attributes; the whole dict is also stored as JSON text in attribute ``json`` (which is
        what :func:`open_result` reads). Values are SI. Replaces an earlier summary."""
        self._check_open()
        text = _dumps(summary)
        if "summary" in self._file:
            del self._file["summary"]
        g = self._file.create_group("summary")
        _write_attr_tree(g, summary)
        g.attrs["json"] = text

    # -- lifecycle -------------------------------------------------------------------------
    def _maybe_autoflush(self) -> None:
        if (
            self._flush_interval is not None
            and _time.monotonic() - self._last_flush >= self._flush_interval
        ):
            self.flush()

    def flush(self) -> None:
        """Write all buffered samples and flush the HDF5 file to disk (no-op once closed)."""
        if self._closed:
            return
        for series in self._series.values():
            series._write_buffer()
        self._file.flush()
        self._last_flush = _time.monotonic()

    def close(self, status: str = "complete", diagnosis: str | None = None) -> pathlib.Path:
        """Flush, record ``status``/``diagnosis``/``finished`` (ISO time) as root attributes,
        close the file and atomically rename ``<path>.partial`` to ``path``.

        Returns the final path. Calling it again does nothing and returns the same path.
        """
        if self._closed:
            return self.path
        if status not in STATUSES:
            raise ValueError(f"status must be one of {STATUSES}, not {status!r}")
        error: Exception | None = None
        try:
            self.flush()
        except Exception as exc:  # still close and rename what was written
            error = exc
            status = "incomplete"
            note = f"writing the last samples failed: {exc!r}"
            diagnosis = f"{diagnosis}; {note}" if diagnosis else note
        try:
            self._file.attrs["status"] = status
            if diagnosis is not None:
                self._file.attrs["diagnosis"] = diagnosis
            self._file.attrs["finished"] = _now()
        finally:
            self._file.close()
            self._closed = True
        os.replace(self.partial_path, self.path)
        if error is not None:
            raise error
        return self.path

    def __enter__(self) -> ResultWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if self._closed:
            return
        if exc is None:
            self.close()
            return
        status = "cancelled" if isinstance(exc, KeyboardInterrupt) else "incomplete"
        try:
            self.close(status=status, diagnosis=repr(exc))
        except Exception:  # never mask the exception that stopped the run
            pass


def _write_attr_tree(group: h5py.Group, tree: Mapping[str, Any]) -> None:
    for key, value in tree.items():
        name = str(key)
        if isinstance(value, Mapping) and "/" not in name and name not in (".", ".."):
            _write_attr_tree(group.create_group(name), value)
        else:
            group.attrs[name] = _attr_value(value)


# =========================================================================================
# Reader
# =========================================================================================


def _argpeak(values: np.ndarray, *, absolute: bool) -> int | None:
    """Index of the largest value (with ``absolute`` the largest magnitude); None if no value is
    finite. NaNs are ignored."""
    v = np.abs(values) if absolute else np.asarray(values)
    finite = np.isfinite(v)
    if not finite.any():
        return None
    return int(np.argmax(np.where(finite, v, -np.inf)))


def _peak(time: np.ndarray, values: np.ndarray, *, absolute: bool) -> tuple[float, float]:
    """(largest value, its time); with ``absolute`` the largest magnitude. NaNs are ignored."""
    i = _argpeak(values, absolute=absolute)
    if i is None:
        return (math.nan, math.nan)
    v = float(values[i])
    return (abs(v) if absolute else v, float(time[i]))


def _trapezoid(values: np.ndarray, time: np.ndarray) -> float:
    """Trapezoid-rule integral of ``values`` over ``time`` (exact for piecewise-linear data)."""
    if len(time) < 2:
        return 0.0
    y = np.asarray(values, dtype=np.float64)
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(np.asarray(time, dtype=np.float64))))


def _interval_mean_integral(
    time: np.ndarray, means: np.ndarray, t_start: float | None, t_end: float | None
) -> float:
    """Integral over [t_start, t_end] of a series whose row k > 0 is the mean over
    (time[k-1], time[k]] (row 0 an instant, of no duration)."""
    if len(time) < 2:
        return 0.0
    a = float(time[0]) if t_start is None else float(t_start)
    b = float(time[-1]) if t_end is None else float(t_end)
    lo = np.clip(time[:-1], a, b)
    hi = np.clip(time[1:], a, b)
    return float(np.sum(means[1:] * (hi - lo)))


def _window_integral(
    time: np.ndarray, values: np.ndarray, t_start: float | None, t_end: float | None
) -> float:
    if len(time) < 2:
        return 0.0
    t0 = float(time[0]) if t_start is None else max(float(t_start), float(time[0]))
    t1 = float(time[-1]) if t_end is None else min(float(t_end), float(time[-1]))
    if t1 <= t0:
        return 0.0
    inside = (time > t0) & (time < t1)
    t = np.concatenate(([t0], time[inside], [t1]))
    y = np.concatenate(
        ([np.interp(t0, time, values)], values[inside], [np.interp(t1, time, values)])
    )
    return _trapezoid(y, t)


@dataclass(frozen=True, eq=False)
class Runup:
    """Run-up on one shore. ``time`` (s); ``elevation`` (m) of the run-up tip above the still-water
    level; ``inundation`` (m), horizontal distance of the tip beyond the initial shoreline;
    ``still_water_level`` (m, y of the still water surface); ``shoreline_x`` (m)."""

    time: np.ndarray
    elevation: np.ndarray
    inundation: np.ndarray
    still_water_level: float
    shoreline_x: float

    @property
    def max_elevation(self) -> float:
        """Largest run-up elevation (m); NaN if nothing was recorded."""
        return _peak(self.time, self.elevation, absolute=False)[0]

    @property
    def time_of_max_elevation(self) -> float:
        """Time (s) of :attr:`max_elevation` (first occurrence)."""
        return _peak(self.time, self.elevation, absolute=False)[1]

    @property
    def max_inundation(self) -> float:
        """Largest inundation distance (m)."""
        return _peak(self.time, self.inundation, absolute=False)[0]

    @property
    def time_of_max_inundation(self) -> float:
        """Time (s) of :attr:`max_inundation` (first occurrence)."""
        return _peak(self.time, self.inundation, absolute=False)[1]


@dataclass(frozen=True, eq=False)
class Gauges:
    """Free-surface gauges: ``time`` (nt,) s, ``x`` (ng,) m, ``elevation`` (nt, ng) m of the free
    surface above still water (NaN where the gauge is dry)."""

    time: np.ndarray
    x: np.ndarray
    elevation: np.ndarray


@dataclass(frozen=True, eq=False)
class WallPeaks:
    """The largest loads at any step of each sample interval, per unit width: row k is the
    interval ending at the wall's k-th sample (row 0, the first sample's instant).

    ``normal`` (nt,) N/m, the largest push into the face, at ``time_normal`` (nt,) s, and
    ``moment_at_normal`` (nt,) N·m/m, the moment at that step; ``horizontal`` (nt,) N/m, the
    F_x of largest magnitude (signed), at ``time_horizontal``; ``moment`` (nt,) N·m/m, the moment
    of largest magnitude (signed), at ``time_moment``.
    """

    time_normal: np.ndarray
    normal: np.ndarray
    moment_at_normal: np.ndarray
    time_horizontal: np.ndarray
    horizontal: np.ndarray
    time_moment: np.ndarray
    moment: np.ndarray


@dataclass(frozen=True, eq=False)
class WallForces:
    """Fluid/rock load on one element (wall), per unit width.

    ``time`` (nt,) s; ``force`` (nt, 2) N/m, x and y resultant; ``force_nt`` (nt, 2) N/m, normal
    and tangential to the face (normal along ``face_normal``); ``moment`` (nt,) N·m/m about
    ``moment_point`` ([x, y] m); ``face_normal`` ([nx, ny], unit vector); ``pressure``
    (nt, nbins) N/m, the normal push on each height bin of the face (divide by the bin height
    for a pressure in Pa), with ``pressure_bin_edges`` (nbins + 1,) m; None if not recorded.

    With ``averaged`` (the wall group's attribute ``averaging = "interval_mean"``, written by
    the engine's wall recorder) row k > 0 of these series is the mean over the steps of the
    sample interval (t_(k-1), t_k], and row 0 the instant t_0: their integral is the impulse the
    integrator applied, and the step-resolution peaks are in ``peaks``. Files without it hold
    the load at the sample instants only.
    """

    time: np.ndarray
    force: np.ndarray
    force_nt: np.ndarray
    moment: np.ndarray
    moment_point: np.ndarray
    face_normal: np.ndarray
    pressure: np.ndarray | None = None
    pressure_bin_edges: np.ndarray | None = None
    averaged: bool = False
    peaks: WallPeaks | None = None

    @property
    def peak_normal(self) -> tuple[float, float]:
        """(largest normal force in N/m, its time in s): at step resolution when ``peaks`` were
        recorded (the largest push), else the largest |normal force| of the samples."""
        if self.peaks is not None:
            return _peak(self.peaks.time_normal, self.peaks.normal, absolute=False)
        return _peak(self.time, self.force_nt[:, 0], absolute=True)

    @property
    def moment_at_peak_normal(self) -> float:
        """Moment (N·m/m) at the step of :attr:`peak_normal` (at the nearest sample for files
        without ``peaks``); NaN if no load was recorded."""
        if self.peaks is not None:
            k = _argpeak(self.peaks.normal, absolute=False)
            return math.nan if k is None else float(self.peaks.moment_at_normal[k])
        k = _argpeak(self.force_nt[:, 0], absolute=True)
        return math.nan if k is None else float(self.moment[k])

    @property
    def peak_horizontal(self) -> tuple[float, float]:
        """(max |fx| in N/m, its time in s), at step resolution when ``peaks`` were recorded."""
        if self.peaks is not None:
            return _peak(self.peaks.time_horizontal, self.peaks.horizontal, absolute=True)
        return _peak(self.time, self.force[:, 0], absolute=True)

    @property
    def peak_moment(self) -> tuple[float, float]:
        """(max |moment| in N·m/m, its time in s), at step resolution when recorded."""
        if self.peaks is not None:
            return _peak(self.peaks.time_moment, self.peaks.moment, absolute=True)
        return _peak(self.time, self.moment, absolute=True)

    @property
    def impulse_normal(self) -> float:
        """Time integral of the (signed) normal force over the record, N·s/m (exact sum of the
        steps' forces for ``averaged`` series, trapezoid rule on samples otherwise)."""
        return self.impulse("normal")

    @property
    def impulse_horizontal(self) -> float:
        """Time integral of the (signed) horizontal force fx, N·s/m."""
        return self.impulse("x")

    def impulse(
        self,
        component: str = "normal",
        t_start: float | None = None,
        t_end: float | None = None,
    ) -> float:
        """Impulse (N·s/m) of one component over ``[t_start, t_end]`` s (default: whole record).

        ``component``: ``"normal"``, ``"tangential"``, ``"x"``/``"horizontal"`` or
        ``"y"``/``"vertical"``. ``averaged`` series are integrated as the interval means they
        are (constant over each interval); samples of older files as linear between samples.
        """
        columns = {
            "normal": self.force_nt[:, 0],
            "tangential": self.force_nt[:, 1],
            "x": self.force[:, 0],
            "horizontal": self.force[:, 0],
            "y": self.force[:, 1],
            "vertical": self.force[:, 1],
        }
        if component not in columns:
            raise ValueError(f"component must be one of {sorted(columns)}, not {component!r}")
        t = np.asarray(self.time, dtype=np.float64)
        v = np.asarray(columns[component], dtype=np.float64)
        if self.averaged:
            return _interval_mean_integral(t, v, t_start, t_end)
        return _window_integral(t, v, t_start, t_end)


@dataclass(frozen=True, eq=False)
class Energy:
    """Energy budget in J, all arrays (nt,) against ``time`` (s).

    ``kinetic``, ``potential`` (gravity, datum as chosen by the engine), ``elastic`` (stored in
    contacts), ``dissipated`` (cumulative, damping and friction), ``input`` (cumulative work
    done on the system by prescribed motions/loads).
    """

    time: np.ndarray
    kinetic: np.ndarray
    potential: np.ndarray
    elastic: np.ndarray
    dissipated: np.ndarray
    input: np.ndarray

    @property
    def total(self) -> np.ndarray:
        """Mechanical energy kinetic + potential + elastic (J)."""
        return self.kinetic + self.potential + self.elastic

    @property
    def balance_error(self) -> np.ndarray:
        """total + dissipated - input, relative to its first value (J); ~0 when the books close."""
        b = self.total + self.dissipated - self.input
        return b - b[0] if len(b) else b


@dataclass(frozen=True, eq=False)
class Frames:
    """Snapshots: ``time`` (nf,) s, ``step`` (nf,), disc ``position`` (nf, n_discs, 2) m,
    ``velocity`` (nf, n_discs, 2) m/s or None, ``element_corners`` (nf, n_elements, 4, 2) m
    or None."""

    time: np.ndarray
    step: np.ndarray
    position: np.ndarray
    velocity: np.ndarray | None
    element_corners: np.ndarray | None

    def __len__(self) -> int:
        return len(self.time)

    def nearest(self, t: float) -> int:
        """Index of the frame closest to time ``t`` (s)."""
        if len(self.time) == 0:
            raise IndexError("no frames recorded")
        return int(np.argmin(np.abs(self.time - t)))


@dataclass(frozen=True, eq=False)
class Result:
    """Everything in one result file, as numpy arrays in SI units.

    ``status`` is ``"complete"``, ``"incomplete"`` or ``"cancelled"`` (``diagnosis`` says why
    when not complete). ``units`` is the unit system the scene was written in (``scene`` keeps
    the scene's own units; all arrays are SI). Groups that were not recorded are ``None`` or
    empty. ``disc_role`` indexes ``role_names``; ``disc_body`` indexes ``body_names``.
    """

    path: pathlib.Path
    status: str
    diagnosis: str | None
    units: str
    engine_version: str
    created: str | None
    finished: str | None
    scene: dict[str, Any]
    plan: dict[str, Any]
    metadata: dict[str, Any]
    summary: dict[str, Any]
    runup: dict[str, Runup]
    gauges: Gauges | None
    walls: dict[str, WallForces]
    energy: Energy | None
    frames: Frames | None
    disc_radius: np.ndarray | None
    disc_mass: np.ndarray | None
    disc_role: np.ndarray | None
    disc_body: np.ndarray | None
    role_names: tuple[str, ...]
    body_names: list[str]
    element_names: list[str]

    @property
    def complete(self) -> bool:
        """True when the run finished normally."""
        return self.status == "complete"

    def __repr__(self) -> str:
        parts = [f"status={self.status!r}", f"units={self.units!r}"]
        if self.diagnosis:
            parts.append(f"diagnosis={self.diagnosis!r}")
        if self.frames is not None:
            parts.append(f"frames={len(self.frames)}")
        if self.disc_radius is not None:
            parts.append(f"discs={len(self.disc_radius)}")
        if self.runup:
            parts.append(f"runup={sorted(self.runup)}")
        if self.walls:
            parts.append(f"walls={sorted(self.walls)}")
        if self.gauges is not None:
            parts.append(f"gauges={len(self.gauges.x)}")
        if self.energy is not None:
            parts.append("energy")
        return f"Result({os.fspath(self.path)!r}, {', '.join(parts)})"


# -- reading helpers -----------------------------------------------------------------------


def _text(value: Any) -> str:
    if isinstance(value, bytes):
        return value.decode("utf-8")
    if isinstance(value, np.ndarray) and value.shape == ():
        return _text(value[()])
    return str(value)


def _read_text(group: h5py.Group, name: str) -> str | None:
    obj = group.get(name)
    if isinstance(obj, h5py.Dataset):
        return _text(obj.asstr()[()])
    if name in group.attrs:
        return _text(group.attrs[name])
    return None


def _read_json(group: h5py.Group | None, name: str) -> dict[str, Any]:
    if group is None:
        return {}
    text = _read_text(group, name)
    if text is None or text == "":
        return {}
    value = json.loads(text)
    return value if isinstance(value, dict) else {"value": value}


def _read_strings(group: h5py.Group | None, name: str) -> list[str]:
    if group is None:
        return []
    obj = group.get(name)
    if not isinstance(obj, h5py.Dataset):
        return []
    return [_text(v) for v in np.atleast_1d(obj.asstr()[()])]


def _subgroup(parent: h5py.Group | None, name: str) -> h5py.Group | None:
    if parent is None:
        return None
    obj = parent.get(name)
    return obj if isinstance(obj, h5py.Group) else None


def _static(group: h5py.Group | None, name: str) -> np.ndarray | None:
    if group is None:
        return None
    obj = group.get(name)
    return np.asarray(obj[()]) if isinstance(obj, h5py.Dataset) else None


def _attr_float(group: h5py.Group, name: str) -> float:
    if name not in group.attrs:
        return math.nan
    return float(np.asarray(group.attrs[name]).reshape(-1)[0])


def _attr_vector(group: h5py.Group, name: str, size: int) -> np.ndarray:
    if name not in group.attrs:
        return np.full(size, np.nan)
    return np.asarray(group.attrs[name], dtype=np.float64).reshape(-1)


@dataclass(frozen=True)
class _Series:
    step: np.ndarray
    time: np.ndarray
    value: np.ndarray

    def head(self, n: int) -> _Series:
        return _Series(self.step[:n], self.time[:n], self.value[:n])


def _read_series(parent: h5py.Group | None, name: str) -> _Series | None:
    group = _subgroup(parent, name)
    if group is None or "value" not in group or "time" not in group:
        return None
    value = np.asarray(group["value"][()])
    time = np.asarray(group["time"][()], dtype=np.float64)
    step = (
        np.asarray(group["step"][()], dtype=np.int64)
        if "step" in group
        else np.arange(len(time), dtype=np.int64)
    )
    n = min(len(value), len(time), len(step))  # tolerate a writer that stopped mid-sample
    return _Series(step[:n], time[:n], value[:n])


def _aligned(
    series: Mapping[str, _Series | None],
) -> tuple[dict[str, _Series], np.ndarray, np.ndarray] | None:
    present = {k: s for k, s in series.items() if s is not None}
    if not present:
        return None
    n = min(len(s.time) for s in present.values())
    present = {k: s.head(n) for k, s in present.items()}
    first = next(iter(present.values()))
    return present, first.time, first.step


def _nan_like(n: int, shape: tuple[int, ...] = ()) -> np.ndarray:
    return np.full((n, *shape), np.nan)


def _read_runup(f: h5py.File) -> dict[str, Runup]:
    out: dict[str, Runup] = {}
    root = _subgroup(_subgroup(f, "observables"), "runup")
    if root is None:
        return out
    for shore, group in root.items():
        if not isinstance(group, h5py.Group):
            continue
        got = _aligned(
            {
                "elevation": _read_series(group, "elevation"),
                "inundation": _read_series(group, "inundation"),
            }
        )
        if got is None:
            continue
        s, t, _ = got
        out[shore] = Runup(
            time=t,
            elevation=s["elevation"].value if "elevation" in s else _nan_like(len(t)),
            inundation=s["inundation"].value if "inundation" in s else _nan_like(len(t)),
            still_water_level=_attr_float(group, "still_water_level"),
            shoreline_x=_attr_float(group, "shoreline_x"),
        )
    return out


def _read_gauges(f: h5py.File) -> Gauges | None:
    group = _subgroup(_subgroup(f, "observables"), "gauges")
    series = _read_series(group, "elevation")
    if series is None:
        return None
    elevation = series.value.reshape(len(series.time), -1)
    x = _static(group, "x")
    x = np.full(elevation.shape[1], np.nan) if x is None else x.astype(np.float64).reshape(-1)
    return Gauges(time=series.time, x=x, elevation=elevation)


def _read_walls(f: h5py.File) -> dict[str, WallForces]:
    out: dict[str, WallForces] = {}
    root = _subgroup(_subgroup(f, "observables"), "walls")
    if root is None:
        return out
    for name, group in root.items():
        if not isinstance(group, h5py.Group):
            continue
        got = _aligned(
            {k: _read_series(group, k) for k in ("force", "force_nt", "moment")},
        )
        if got is None:
            continue
        s, t, _ = got
        n = len(t)
        bins = _read_series(group, "pressure")
        edges = group.attrs.get("pressure_bin_edges")
        pressure = None
        if bins is not None and edges is not None and len(bins.value) >= n:
            pressure = np.asarray(bins.value)[:n].reshape(n, -1)
        out[name] = WallForces(
            time=t,
            force=s["force"].value.reshape(n, 2) if "force" in s else _nan_like(n, (2,)),
            force_nt=s["force_nt"].value.reshape(n, 2) if "force_nt" in s else _nan_like(n, (2,)),
            moment=s["moment"].value.reshape(n) if "moment" in s else _nan_like(n),
            moment_point=_attr_vector(group, "moment_point", 2),
            face_normal=_attr_vector(group, "face_normal", 2),
            pressure=pressure,
            pressure_bin_edges=None if pressure is None else np.asarray(edges, dtype=float),
            averaged=str(group.attrs.get("averaging", "")) == "interval_mean",
            peaks=_read_wall_peaks(group, n),
        )
    return out


def _read_wall_peaks(group: h5py.Group, n: int) -> WallPeaks | None:
    """The step peaks of a wall (rows aligned with its n samples), or None if not recorded."""
    names = ("peak_normal", "moment_at_peak_normal", "peak_horizontal", "peak_moment")
    got = {k: _read_series(group, k) for k in names}
    if any(v is None or len(v.time) < n for v in got.values()):
        return None
    pn, mn, ph, pm = (got[k].head(n) for k in names)  # type: ignore[union-attr]
    return WallPeaks(
        time_normal=pn.time, normal=pn.value.reshape(n), moment_at_normal=mn.value.reshape(n),
        time_horizontal=ph.time, horizontal=ph.value.reshape(n),
        time_moment=pm.time, moment=pm.value.reshape(n),
    )  # fmt: skip


_ENERGY_TERMS = ("kinetic", "potential", "elastic", "dissipated", "input")


def _read_energy(f: h5py.File) -> Energy | None:
    group = _subgroup(_subgroup(f, "observables"), "energy")
    got = _aligned({k: _read_series(group, k) for k in _ENERGY_TERMS})
    if got is None:
        return None
    s, t, _ = got
    terms = {k: (s[k].value.reshape(len(t)) if k in s else _nan_like(len(t))) for k in s}
    for k in _ENERGY_TERMS:
        terms.setdefault(k, _nan_like(len(t)))
    return Energy(time=t, **terms)


def _read_frames(f: h5py.File) -> Frames | None:
    particles = _subgroup(f, "particles")
    discs = _subgroup(particles, "discs")
    elements = _subgroup(particles, "elements")
    got = _aligned(
        {
            "position": _read_series(discs, "position"),
            "velocity": _read_series(discs, "velocity"),
            "corners": _read_series(elements, "corners"),
        }
    )
    if got is None:
        return None
    s, t, step = got

    def matching(key: str) -> np.ndarray | None:
        series = s.get(key)
        if series is None or not np.array_equal(series.step, step):
            return None
        return series.value

    position = matching("position")
    if position is None:
        position = np.empty((len(t), 0, 2))
    return Frames(
        time=t,
        step=step,
        position=position,
        velocity=matching("velocity"),
        element_corners=matching("corners"),
    )


def _open_h5(path: pathlib.Path) -> tuple[h5py.File, bool]:
    """Open read-only; returns (file, opened_despite_lock)."""
    try:
        return h5py.File(path, "r"), False
    except BlockingIOError:
        # Another process holds it open for writing (a run in progress): read what was flushed.
        try:
            return h5py.File(path, "r", locking=False), True
        except OSError as exc:
            raise ValueError(
                f"{path} is being written by a running engine and cannot be read yet: {exc}"
            ) from exc
    except OSError as exc:
        if not h5py.is_hdf5(path):
            raise ValueError(f"{path} is not a Tsunami2D result (not an HDF5 file)") from exc
        raise ValueError(f"cannot open Tsunami2D result {path}: {exc}") from exc


def open_result(path: str | os.PathLike[str], *, load_frames: bool = True) -> Result:
    """Read a Tsunami2D result file into memory and close it.

    ``path`` may be the final file or a ``.partial`` one; if ``path`` does not exist but
    ``<path>.partial`` does (a run in progress or one that died), that is read, and the status
    says ``"incomplete"``. ``load_frames=False`` skips the (possibly large) frame arrays.

    Raises ``FileNotFoundError`` if there is no such file and ``ValueError`` if the file is not
    a Tsunami2D result.
    """
    p = pathlib.Path(path)
    if not p.exists():
        alt = partial_path(p)
        if not alt.exists():
            raise FileNotFoundError(f"no Tsunami2D result at {p} (nor {alt.name})")
        p = alt
    if p.is_dir():
        raise ValueError(f"{p} is a directory, not a Tsunami2D result file")
    f, locked = _open_h5(p)
    with f:
        creator = _subgroup(_subgroup(f, "h5md"), "creator")
        if creator is None or _text(creator.attrs.get("name", "")) != "tsunami2d":
            raise ValueError(
                f"{p} is an HDF5 file but not a Tsunami2D result (no /h5md/creator "
                "with name 'tsunami2d')"
            )
        status = _text(f.attrs.get("status", _RUNNING))
        diagnosis = _text(f.attrs["diagnosis"]) if "diagnosis" in f.attrs else None
        if status not in STATUSES:
            status = "incomplete"
            if diagnosis is None:
                diagnosis = (
                    "the writer has not closed this file (run still in progress, or it "
                    "stopped abruptly); data end at the last flush"
                )
        elif locked and diagnosis is None:
            diagnosis = "read while another process had the file open"

        params = _subgroup(f, "parameters")
        units = _text(params.attrs.get("units", "SI")) if params is not None else "SI"
        engine_version = _text(
            params.attrs["engine_version"]
            if params is not None and "engine_version" in params.attrs
            else creator.attrs.get("version", "")
        )
        summary_group = _subgroup(f, "summary")
        summary = (
            json.loads(_text(summary_group.attrs["json"]))
            if summary_group is not None and "json" in summary_group.attrs
            else {}
        )

        particles = _subgroup(f, "particles")
        discs = _subgroup(particles, "discs")
        elements = _subgroup(particles, "elements")
        role_names: tuple[str, ...] = ROLE_NAMES
        if discs is not None and "role_names" in discs.attrs:
            raw = discs.attrs["role_names"]
            role_names = tuple(_text(v) for v in np.atleast_1d(raw))

        return Result(
            path=p,
            status=status,
            diagnosis=diagnosis,
            units=units,
            engine_version=engine_version,
            created=_text(f.attrs["created"]) if "created" in f.attrs else None,
            finished=_text(f.attrs["finished"]) if "finished" in f.attrs else None,
            scene=_read_json(params, "scene"),
            plan=_read_json(params, "plan"),
            metadata=_read_json(params, "metadata"),
            summary=summary if isinstance(summary, dict) else {"value": summary},
            runup=_read_runup(f),
            gauges=_read_gauges(f),
            walls=_read_walls(f),
            energy=_read_energy(f),
            frames=_read_frames(f) if load_frames else None,
            disc_radius=_static(discs, "radius"),
            disc_mass=_static(discs, "mass"),
            disc_role=_static(discs, "role"),
            disc_body=_static(discs, "body"),
            role_names=role_names,
            body_names=_read_strings(params, "body_names"),
            element_names=_read_strings(elements, "names"),
        )
