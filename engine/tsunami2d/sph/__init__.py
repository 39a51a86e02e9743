"""Weakly compressible SPH water (delta-SPH-like WCSPH, Adami walls), self-contained.

2D, SI units, per unit width. Public API:
- SphParams, SphModel, Energies, SphWatchdogError (model.py),
- sound_speed, fill_polygon (setup.py),
- wendland_w, wendland_f (kernel.py).
See docs/sph.md for the formulation and its validation.
"""

from __future__ import annotations

from tsunami2d.sph.kernel import wendland_f, wendland_w
from tsunami2d.sph.model import Energies, SphModel, SphParams, SphWatchdogError
from tsunami2d.sph.setup import fill_polygon, sound_speed

__all__ = [
    "Energies",
    "SphModel",
    "SphParams",
    "SphWatchdogError",
    "fill_polygon",
    "sound_speed",
    "wendland_f",
    "wendland_w",
]
