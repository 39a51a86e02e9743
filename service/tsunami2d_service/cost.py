"""What a run will write and how long it will take: the result-size model and the wording of
the two limits admission checks after the disc and step counts (:mod:`.scenes`).

The size is counted from the engine's HDF5 layout (docs/results-format.md) and the JSON
summaries the service writes next to it (:mod:`.outputs`); the run time is the engine's own
estimate (:func:`tsunami2d.estimate`, its throughput model in ``tsunami2d.run.cost``).
"""

from __future__ import annotations

import math
from typing import Any

#: The engine's time series (``tsunami2d.results.writer``): datasets ``step`` (int64), ``time``
#: (float64) and ``value``, chunked; value chunks of about 1 MiB and at most 4096 rows, index
#: chunks of 1024 rows. HDF5 allocates a chunk whole on disk, so a short series costs one chunk.
#: ``tests/service/test_limits.py`` checks this model against the files of a real run.
CHUNK_BYTES = 1 << 20
CHUNK_MAX_ROWS = 4096
INDEX_CHUNK_ROWS = 1024
#: One number in the service's JSON summaries: a float's repr and its comma, at most.
JSON_NUMBER_BYTES = 24
#: Per particle, the static arrays of the file (radius, mass: float64; body, role: int32).
STATIC_BYTES_PER_PARTICLE = 24
#: Everything else: HDF5 metadata, the scene, plan and summary texts, summary.json.
FIXED_BYTES = 256 * 1024
GIB = 1024**3


def series_bytes(rows: int, value_bytes: int) -> int:
    """Bytes on disk of one time series of ``rows`` samples of ``value_bytes`` bytes each."""
    if rows <= 0:
        return 0
    chunk = max(1, min(CHUNK_MAX_ROWS, CHUNK_BYTES // max(1, value_bytes)))
    value = -(-rows // chunk) * chunk * value_bytes
    index = 2 * -(-rows // INDEX_CHUNK_ROWS) * INDEX_CHUNK_ROWS * 8
    return value + index


def _counts(si: Any, est: Any) -> tuple[int, int]:
    """(samples, frames) the run will record, as the engine's loops take them."""
    o = si.outputs
    steps = int(est.dynamic_steps)
    if est.n_sph_particles:
        # The SPH loop records at t = 0, at the first step at or after each multiple of the
        # interval, and (samples only) at the end.
        samples = int(min(si.run.duration / o.sample_interval + 1e-9, steps)) + 2
        frames = (
            int(min(si.run.duration / o.frames.interval + 1e-9, steps)) + 1
            if o.frames is not None
            else 0
        )
        return samples, frames
    # The disc loop: every k-th step, k the interval in whole steps, and the last step.
    k = _every(o.sample_interval, est.dt, steps)
    samples = steps // k + 1 + (1 if steps % k else 0)
    frames = 0
    if o.frames is not None:
        frames = steps // _every(o.frames.interval, est.dt, steps) + 1
    return samples, frames


def _every(interval: float, dt: float, steps: int) -> int:
    """An interval (s) in whole steps of ``dt`` (s), as the disc loop rounds it; beyond the
    run's ``steps`` it is one sample at the start (and inf / dt must not reach round())."""
    ratio = interval / dt
    if not ratio <= steps:
        return steps + 1
    return max(1, round(ratio))


def result_size(si: Any, est: Any) -> dict[str, int]:
    """Bytes a job of the SI scene ``si`` writes, from its engine estimate ``est``: the HDF5
    file's frames and time series, the JSON summaries of the series, and the fixed part.
    Returns ``frames``, ``samples``, ``frame_bytes`` (all frames), ``series_bytes`` (time
    series and their JSON) and ``total`` (bytes)."""
    o = si.outputs
    n = int(est.n_discs + est.n_sph_particles)
    samples, frames = _counts(si, est)
    if est.n_sph_particles:  # position, velocity, pressure, density
        frame_values = [16 * n, 16 * n, 8 * n, 8 * n]
    else:  # position, velocity (unless switched off)
        frame_values = [16 * n] + ([16 * n] if o.frames is not None and o.frames.velocity else [])
    frame_values.append(64 * int(est.n_elements))  # element corners
    frame_bytes = sum(series_bytes(frames, v) for v in frame_values) if frames else 0
    values: list[int] = [8, 8] * len(o.runup)  # elevation, inundation
    numbers = 3 * len(o.runup)  # the JSON: time, elevation, inundation
    if o.gauges is not None:
        values.append(8 * len(o.gauges.x))
        numbers += 1 + len(o.gauges.x)
    for w in o.walls:  # force, force_nt, moment, pressure, four step peaks
        values += [16, 16, 8, 8 * w.pressure_bins, 8, 8, 8, 8]
        numbers += 8
    if o.energy:
        values += [8] * 6
        numbers += 8
    series = sum(series_bytes(samples, v) for v in values) + samples * numbers * JSON_NUMBER_BYTES
    total = frame_bytes + series + STATIC_BYTES_PER_PARTICLE * n + FIXED_BYTES
    return {
        "frames": frames,
        "samples": samples,
        "frame_bytes": frame_bytes,
        "series_bytes": series,
        "total": total,
    }


def size_text(n: float) -> str:
    """A byte count for a person: "812 KiB", "3.1 MiB", "13.2 GiB"."""
    for unit, scale in (("GiB", GIB), ("MiB", 1024**2), ("KiB", 1024)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{int(n)} B"


def seconds_text(s: float) -> str:
    """A duration for a person: "40 s", "12 min", "5.5 h", "4.6 days"."""
    if not math.isfinite(s):
        return "forever"
    if s < 90:
        return f"{s:.0f} s"
    if s < 5400:
        return f"{s / 60:.0f} min"
    if s < 48 * 3600:
        return f"{s / 3600:.1f} h"
    return f"{s / 86400:.3g} days"


def result_size_detail(
    si: Any, size: dict[str, int], limit: int, particles: str
) -> tuple[str, list[Any]]:
    """The detail of a result over ``limit`` bytes and the scene field to change (its
    location under the scene): the frames' interval when frames are most of it, else the
    sample interval, each with the interval that would fit; else run.duration."""
    o = si.outputs
    frames_part, series = size["frame_bytes"], size["series_bytes"]
    fixed = size["total"] - frames_part - series
    head = (
        f"the result would be about {size_text(size['total'])} ({size['frames']:,} frames of "
        f"{particles}: {size_text(frames_part)}; {size['samples']:,} samples of the time series "
        f"and their JSON: {size_text(series)}); this service keeps at most "
        f"{size_text(limit)} per job (TSUNAMI2D_MAX_RESULT_BYTES)"
    )
    duration = si.run.duration
    if o.frames is not None and frames_part >= series and limit > fixed + series:
        per_frame = frames_part / max(size["frames"], 1)
        fit = max(1, int((limit - fixed - series) / per_frame) - 1)
        return (
            f"{head}; set outputs.frames.interval to at least {duration / fit:.3g} s (it is "
            f"{o.frames.interval:.3g} s in SI), record frames without velocity, or shorten "
            "run.duration",
            ["outputs", "frames", "interval"],
        )
    per_sample = series / max(size["samples"], 1)
    budget = limit - fixed - frames_part
    if budget > 2 * per_sample:
        fit = max(1, int(budget / per_sample) - 1)
        return (
            f"{head}; set outputs.sample_interval to at least {duration / fit:.3g} s (it is "
            f"{o.sample_interval:.3g} s in SI), record fewer gauges, walls or shores, or "
            "shorten run.duration",
            ["outputs", "sample_interval"],
        )
    return (
        f"{head}; shorten run.duration, record fewer outputs, or use fewer particles",
        ["run", "duration"],
    )
