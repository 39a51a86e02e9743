"""Unit systems at the edge of the engine.

Contract: the engine computes in SI (m, kg, s, N). A scene may be written in US customary units
(ft, lbf, s, pcf as in the paper); :func:`to_si` converts every dimensioned field once, when the
scene is loaded, and results record the unit system the scene was written in. Each dimensioned
scene field declares its dimension with ``Annotated[float, Dim("length")]``; this module owns the
factors, so no other module multiplies by 0.3048.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

UnitSystem = Literal["SI", "US"]

FOOT = 0.3048  # m, exact
POUND_FORCE = 4.4482216152605  # N, exact
SLUG = POUND_FORCE / FOOT  # kg (lbf s^2 / ft)

#: SI value of one US unit of each dimension, and the symbols of both systems.
US_TO_SI: dict[str, float] = {
    "length": FOOT,
    "velocity": FOOT,
    "acceleration": FOOT,
    "force": POUND_FORCE,
    "stiffness": POUND_FORCE / FOOT,  # lbf/ft -> N/m
    "stress": POUND_FORCE / FOOT**2,  # psf -> Pa
    "unit_weight": POUND_FORCE / FOOT**3,  # pcf -> N/m^3
    "density": SLUG / FOOT**3,  # slug/ft^3 -> kg/m^3
    "mass": SLUG,  # slug -> kg (a disc's, per its thickness)
    "force_per_width": POUND_FORCE / FOOT,  # lbf/ft -> N/m
    "moment_per_width": POUND_FORCE,  # lbf ft/ft -> N m/m
    "impulse_per_width": POUND_FORCE / FOOT,  # lbf s/ft -> N s/m
    "energy": POUND_FORCE * FOOT,  # ft lbf -> J
    "time": 1.0,
    "angle": 1.0,
    "ratio": 1.0,
    "rate": 1.0,  # 1/s
}

SYMBOLS: dict[str, tuple[str, str]] = {
    "length": ("m", "ft"),
    "velocity": ("m/s", "ft/s"),
    "acceleration": ("m/s^2", "ft/s^2"),
    "force": ("N", "lbf"),
    "stiffness": ("N/m", "lbf/ft"),
    "stress": ("Pa", "psf"),
    "unit_weight": ("N/m^3", "pcf"),
    "density": ("kg/m^3", "slug/ft^3"),
    "mass": ("kg", "slug"),
    "force_per_width": ("N/m", "lbf/ft"),
    "moment_per_width": ("N m/m", "lbf ft/ft"),
    "impulse_per_width": ("N s/m", "lbf s/ft"),
    "energy": ("J", "ft lbf"),
    "time": ("s", "s"),
    "angle": ("deg", "deg"),
    "ratio": ("-", "-"),
    "rate": ("1/s", "1/s"),
}

STANDARD_GRAVITY = {"SI": 9.80665, "US": 32.174}


@dataclass(frozen=True)
class Dim:
    """Marks a scene field (or every number inside a nested list field) with its dimension."""

    name: str

    def __post_init__(self) -> None:
        if self.name not in US_TO_SI:
            raise ValueError(f"unknown dimension {self.name!r}")


def factor(dimension: str, system: UnitSystem) -> float:
    """SI value of one unit of ``dimension`` in ``system`` (1.0 for SI)."""
    return 1.0 if system == "SI" else US_TO_SI[dimension]


def symbol(dimension: str, system: UnitSystem) -> str:
    """Printable unit symbol of ``dimension`` in ``system``."""
    si, us = SYMBOLS[dimension]
    return si if system == "SI" else us


def from_si(value: Any, dimension: str, system: UnitSystem) -> Any:
    """Convert an SI value (scalar or numpy array) to ``system`` for display."""
    return value / factor(dimension, system)


def scale_numbers(value: Any, f: float) -> Any:
    """Multiply every number inside nested lists/tuples by ``f`` (None passes through)."""
    if value is None or isinstance(value, bool):
        return value
    if isinstance(value, int | float):
        return value * f
    if isinstance(value, list | tuple):
        return type(value)(scale_numbers(v, f) for v in value)
    return value
