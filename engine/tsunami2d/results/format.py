"""The result file's format: its name and version, statuses, role names, the .partial name
of a file being written, and the small helpers the writer and the reader share."""

from __future__ import annotations

import json
import os
import pathlib
from collections.abc import Mapping
from datetime import datetime, timezone
from typing import Any

import h5py
import numpy as np
from numpy.typing import NDArray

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
