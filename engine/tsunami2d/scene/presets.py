"""Accuracy presets: resolution, time-step factor and water stiffness chosen from the study.

A scene may set ``run.accuracy`` to ``"draft"``, ``"standard"`` or ``"fine"`` instead of hand
picking them. The preset fills in only what the scene leaves out, and explicit values win:

* the radius of every water fill given without one: depth / ``depth_over_radius``, with the
  depth the vertical extent of that fill's polygon;
* ``run.safety_factor`` when not given;
* the coating stiffness of a material used only by water and given no stiffness: the one
  whose numerical sound speed 2 r sqrt(k_contact / m) is ``sound_ratio`` sqrt(g h), h the
  deepest water fill using it.

The errors each preset gave on the reference cases (docs/accuracy.md) are in ``expected``,
and :func:`tsunami2d.estimate` reports them before a run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

PRESET_NAMES = ("draft", "standard", "fine")


@dataclass(frozen=True)
class Preset:
    """One accuracy level (dimensionless inputs)."""

    name: str
    depth_over_radius: float  # water depth / disc radius
    safety_factor: float  # time step / critical time step
    sound_ratio: float  # numerical sound speed / sqrt(g h)
    expected: dict[str, str] = field(default_factory=dict)  # case -> error seen, from the study


# Errors as measured by benchmarks/accuracy_cost.py (docs/accuracy_sweep.md), each at the
# stated resolution; the dam-break column is 2 a deep, so a / r is half the preset's h / r.
# The disc water's error does not fall steadily with resolution (docs/accuracy.md): the
# presets buy resolution of the geometry and the wave, not a guaranteed error.
PRESETS: dict[str, Preset] = {
    "draft": Preset(
        "draft",
        10.0,
        0.2,
        20.0,
        {
            "hydrostatics": "wall thrust 14-15 % low (fluid water, h / r = 10, 2 seeds)",
            "ritter": "contour-speed + dam-depth error 0.51 (h0 / r = 10)",
            "dam_break": "front RMS worse than 1.1 a (measured at a / r = 10; 5 not run)",
        },
    ),
    "standard": Preset(
        "standard",
        20.0,
        0.2,
        20.0,
        {
            "hydrostatics": "wall thrust 2-10 % low (fluid water, h / r = 20, 4 seeds)",
            "ritter": "contour-speed + dam-depth error 0.42 (h0 / r = 20)",
            "dam_break": "front RMS 1.1 a (a / r = 10)",
        },
    ),
    "fine": Preset(
        "fine",
        40.0,
        0.2,
        20.0,
        {
            "hydrostatics": "wall thrust within 3 % (fluid water, h / r = 40, 2 seeds)",
            "ritter": "contour-speed + dam-depth error 0.50 (h0 / r = 40: the contour runs "
            "32 % fast)",
            "dam_break": "front RMS 0.15 a (a / r = 20)",
        },
    ),
}


def coating_stiffness(
    density: float,
    radius: float,
    depth: float,
    sound_ratio: float,
    gravity: float,
    thickness: float = 1.0,
) -> float:
    """Normal stiffness of a water disc's coating (N/m) giving a numerical sound speed
    c = 2 r sqrt(k_c / m) of ``sound_ratio`` sqrt(g h) for discs of ``radius`` (m) and
    ``density`` (kg/m^3) in water ``depth`` (m) deep. Two coatings act in series, so the
    contact spring is k_c = k / 2 and the coating is twice the contact spring."""
    m = density * math.pi * radius * radius * thickness
    c = sound_ratio * math.sqrt(gravity * depth)
    return 2.0 * m * (c / (2.0 * radius)) ** 2


def fill_depth(polygon: Any) -> float:
    """Vertical extent of a fill polygon (its length unit)."""
    ys = [float(p[1]) for p in polygon]
    return max(ys) - min(ys)


def apply_preset(data: dict[str, Any], gravity: float) -> dict[str, Any]:
    """Fill in what ``run.accuracy`` decides in a scene dict (SI, as dumped by pydantic with
    ``exclude_unset`` for the fields a preset may set); returns the dict."""
    name = data.get("run", {}).get("accuracy")
    if name is None:
        return data
    pre = PRESETS[name]
    run = data["run"]
    if run.get("safety_factor") is None:
        run["safety_factor"] = pre.safety_factor
    deepest: dict[str, tuple[float, float]] = {}  # material -> (depth, radius)
    for body in data["bodies"]:
        fill = body.get("fill")
        if body["role"] != "water" or fill is None:
            continue
        depth = fill_depth(fill["polygon"])
        if fill.get("radius") is None:
            fill["radius"] = depth / pre.depth_over_radius
        prev = deepest.get(body["material"])
        if prev is None or depth > prev[0]:
            deepest[body["material"]] = (depth, float(fill["radius"]))
    for mat_name, (depth, radius) in deepest.items():
        mat = data["materials"][mat_name]
        if mat.get("normal_stiffness") is None and mat.get("bulk_modulus") is None:
            rho = mat.get("density") or mat["unit_weight"] / gravity
            mat["normal_stiffness"] = coating_stiffness(
                rho, radius, depth, pre.sound_ratio, gravity, float(data.get("thickness", 1.0))
            )
    return data
