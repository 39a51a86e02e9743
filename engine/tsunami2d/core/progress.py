"""What a progress callback receives: the same record for every phase and particle model."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class Progress:
    """What a progress callback receives."""

    # "compile" (kernels compiling or loading from the cache; time, end_time, steps 0), "fill"
    # (a fluid fill settling), "turn-on" or "dynamic"
    phase: str
    time: float  # simulated time of the phase, s
    end_time: float  # s
    steps: int
    wall: float  # s since the start of simulate
    fraction: float  # 0..1 of the whole analysis (turn-on counted as its first 10 %)
