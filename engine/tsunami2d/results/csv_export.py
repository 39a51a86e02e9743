"""Every time series of a result as CSV files, in the scene's units, units in the headers.

:func:`write_csv` writes one file per record, each a header row (``name (unit)``) and one row
per sample; an empty cell is a value that was not defined (a dry gauge: NaN in the file):

* ``runup_<shore>.csv``: ``time (s)``, ``elevation``, ``inundation``;
* ``gauges.csv``: ``time (s)`` and one column per gauge, ``elevation at x = <x> <unit>``;
* ``wall_<element>.csv``: ``time (s)``, ``force_x``, ``force_y``, ``force_normal``,
  ``force_tangential``, ``moment`` (per unit width; interval means where the file says so,
  docs/results-format.md "Wall loads");
* ``wall_<element>_peaks.csv``: each interval's step peaks, each at its own time;
* ``wall_<element>_pressure.csv``: ``time (s)`` and the push on each height bin of the face;
* ``energy.csv``: ``time (s)``, the six terms and ``balance_error``.

Reads a :class:`~tsunami2d.results.reader.Result`; imports nothing above the results layer.
"""

from __future__ import annotations

import csv
import math
import os
import pathlib
import re
from collections.abc import Sequence

import numpy as np

from tsunami2d.core.units import UnitSystem, symbol
from tsunami2d.results.reader import Result

__all__ = ["write_csv"]


def _safe(name: str) -> str:
    """A shore's or element's name as part of a file name."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_") or "unnamed"


def _cell(value: float) -> str:
    v = float(value)
    return "" if math.isnan(v) else repr(v)


def _number(v: float) -> str:
    """A position for a header: 1000, not 1e+03 or 1000.0."""
    return np.format_float_positional(float(v), precision=6, unique=True, trim="-")


def _write(path: pathlib.Path, header: Sequence[str], columns: Sequence[np.ndarray]) -> None:
    n = min((len(c) for c in columns), default=0)
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(header)
        for k in range(n):
            w.writerow([_cell(c[k]) for c in columns])
    os.replace(tmp, path)


def write_csv(
    result: Result, out_dir: str | os.PathLike[str], *, units: str | None = None
) -> list[pathlib.Path]:
    """Write every time series of ``result`` as CSV into ``out_dir`` (created if missing) and
    return the paths, in the order above. ``units``: "SI" or "US"; default the scene's own
    (``result.units``). Times are in s. Writes nothing, and returns ``[]``, for a result that
    recorded no time series."""
    asked = units or result.units or "SI"
    if asked not in ("SI", "US"):
        raise ValueError(f"units must be 'SI' or 'US', not {units!r}")
    system: UnitSystem = "US" if asked == "US" else "SI"
    r = result.in_units(system)
    L, F, M, E = (symbol(d, system) for d in ("length", "force_per_width", "moment_per_width",
                                              "energy"))  # fmt: skip
    out = pathlib.Path(out_dir)
    files: list[tuple[str, list[str], list[np.ndarray]]] = []

    for shore, ru in sorted(r.runup.items()):
        files.append((f"runup_{_safe(shore)}.csv",
                      ["time (s)", f"elevation ({L})", f"inundation ({L})"],
                      [ru.time, ru.elevation, ru.inundation]))  # fmt: skip
    g = r.gauges
    if g is not None and len(g.time):
        n = g.elevation.shape[1]
        x = [g.x[k] if k < len(g.x) else math.nan for k in range(n)]
        head = ["time (s)"] + [
            f"elevation at x = {_number(xk)} {L} ({L})" if math.isfinite(xk)
            else f"elevation at gauge {k + 1} ({L})"
            for k, xk in enumerate(x)
        ]  # fmt: skip
        files.append(("gauges.csv", head, [g.time] + [g.elevation[:, k] for k in range(n)]))
    for name, w in sorted(r.walls.items()):
        base = f"wall_{_safe(name)}"
        files.append((f"{base}.csv",
                      ["time (s)", f"force_x ({F})", f"force_y ({F})", f"force_normal ({F})",
                       f"force_tangential ({F})", f"moment ({M})"],
                      [w.time, w.force[:, 0], w.force[:, 1], w.force_nt[:, 0], w.force_nt[:, 1],
                       w.moment]))  # fmt: skip
        if w.peaks is not None:
            p = w.peaks
            files.append((f"{base}_peaks.csv",
                          ["time_normal (s)", f"peak_normal ({F})",
                           f"moment_at_peak_normal ({M})", "time_horizontal (s)",
                           f"peak_horizontal ({F})", "time_moment (s)", f"peak_moment ({M})"],
                          [p.time_normal, p.normal, p.moment_at_normal, p.time_horizontal,
                           p.horizontal, p.time_moment, p.moment]))  # fmt: skip
        if w.pressure is not None and w.pressure_bin_edges is not None:
            e = w.pressure_bin_edges
            bins = w.pressure.shape[1]
            head = ["time (s)"] + [
                f"push on y = {_number(e[k])} to {_number(e[k + 1])} {L} ({F})"
                if k + 1 < len(e) else f"push on bin {k + 1} ({F})"
                for k in range(bins)
            ]  # fmt: skip
            files.append((f"{base}_pressure.csv", head,
                          [w.time] + [w.pressure[:, k] for k in range(bins)]))  # fmt: skip
    en = r.energy
    if en is not None and len(en.time):
        terms = ("kinetic", "potential", "elastic", "dissipated", "input", "removed")
        head = ["time (s)"] + [f"{t} ({E})" for t in terms] + [f"balance_error ({E})"]
        values = [en.time] + [getattr(en, t) for t in terms] + [en.balance_error]
        files.append(("energy.csv", head, values))

    if files:
        out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, header, columns in files:
        path = out / name
        _write(path, header, [np.asarray(c, dtype=np.float64) for c in columns])
        written.append(path)
    return written
