"""Coupling of the engine's particle models: SPH water with the disc model's solid discs."""

from __future__ import annotations

from tsunami2d.coupling.sph_discs import SphDiscCoupling

__all__ = ["SphDiscCoupling"]
