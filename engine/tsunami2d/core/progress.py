"""What a progress callback receives: the same record for every phase and particle model."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class Progress:
    """What a progress callback receives."""

    phase: str  # "fill" (a fluid fill settling), "turn-on" or "dynamic"
    time: float  # simulated time of the phase, s
    end_time: float  # s
    steps: int
    wall: float  # s since the start of simulate
    fraction: float  # 0..1 of the whole analysis (turn-on counted as its first 10 %)
