"""The engine's writer of a result file: time series appended in blocks, static arrays,
the summary; written as ``.partial`` and renamed on close (see the package docstring)."""

from __future__ import annotations

import json
import math
import os
import pathlib
import time as _time
from collections.abc import Mapping, Sequence
from types import TracebackType
from typing import Any

import h5py
import numpy as np
from numpy.typing import DTypeLike

from tsunami2d.results.format import (
    _BLOCK_BYTES,
    _DEFAULT_UNITS,
    _INDEX_CHUNK,
    _LIBVER,
    _MAX_BLOCK_ROWS,
    _RUNNING,
    _STR_DTYPE,
    FORMAT_NAME,
    FORMAT_VERSION,
    H5MD_VERSION,
    STATUSES,
    _attr_value,
    _clean_path,
    _dumps,
    _now,
    _write_text,
    partial_path,
)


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
