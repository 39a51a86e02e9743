"""The figures of a finished run, SI, as simulate returns them for disc and SPH water alike."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass
class RunSummary:
    """Figures of a finished run (SI)."""

    status: str
    path: str | None
    n_discs: int
    n_elements: int
    dt: float
    dt_critical: float
    steps: int
    turn_on_steps: int
    turn_on_time: float
    wall_time: float
    compile_time: float
    particle_steps_per_second: float
    rebuilds: int
    removed_discs: int
    threads: str = ""  # threads and threading layer the kernels ran on, and why
    n_sph_particles: int = 0  # SPH water particles (model "sph"), else 0
    recorders: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)
