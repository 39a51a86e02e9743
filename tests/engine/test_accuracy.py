"""Accuracy presets (tsunami2d.scene.presets) and the cost estimate (tsunami2d.run.cost)."""

from __future__ import annotations

import math
from typing import Any

import pydantic
import pytest

import tsunami2d
from tsunami2d.analysis import validation as V
from tsunami2d.scene import parse_scene, to_si
from tsunami2d.scene.presets import PRESETS

G = 9.80665


def preset_scene(name: str | None = "standard") -> dict[str, Any]:
    d = V.dam_break(20.0)
    d["run"]["accuracy"] = name
    del d["bodies"][0]["fill"]["radius"]
    del d["materials"]["water"]["normal_stiffness"]
    del d["run"]["safety_factor"]
    return d


@pytest.mark.parametrize("name", ["draft", "standard", "fine"])
def test_preset_sets_radius_stiffness_and_step_factor(name: str) -> None:
    """The column is 2 m deep: radius = 2 / (depth / r); the water's coating stiffness gives
    the preset's sound speed 2 r sqrt(k / 2 m) = ratio sqrt(g h) (1e-12)."""
    pre = PRESETS[name]
    si = to_si(parse_scene(preset_scene(name)))
    r = si.bodies[0].fill.radius
    assert r == pytest.approx(2.0 / pre.depth_over_radius, rel=1e-12)
    assert si.run.safety_factor == pre.safety_factor
    k = si.materials["water"].normal_stiffness
    m = 1000.0 * math.pi * r * r
    assert 2 * r * math.sqrt(0.5 * k / m) == pytest.approx(pre.sound_ratio * math.sqrt(G * 2.0))


def test_explicit_values_win_over_the_preset() -> None:
    d = preset_scene("draft")
    d["bodies"][0]["fill"]["radius"] = 0.05
    d["run"]["safety_factor"] = 0.1
    d["materials"]["water"]["normal_stiffness"] = 1e6
    si = to_si(parse_scene(d))
    assert si.bodies[0].fill.radius == 0.05
    assert si.run.safety_factor == 0.1
    assert si.materials["water"].normal_stiffness == 1e6


def test_preset_in_us_units_takes_the_depth_in_feet() -> None:
    """A 2 m column written in feet gets the same radius, in metres, as the SI scene."""
    d = preset_scene("standard")
    d["units"] = "US"
    ft = 0.3048
    fill = d["bodies"][0]["fill"]
    fill["polygon"] = [[x / ft, y / ft] for x, y in fill["polygon"]]
    d["materials"] = {"water": {"unit_weight": 62.4}, "wall": {"unit_weight": 150.0,
                                                             "normal_stiffness": 1e7}}  # fmt: skip
    for e in d["elements"]:
        e["corners"] = [[x / ft, y / ft] for x, y in e["corners"]]
    dom = d["domain"]
    for k in ("xmin", "xmax", "ymin", "ymax"):
        dom[k] /= ft
    d["run"]["duration"] = 0.1
    si = to_si(parse_scene(d))
    assert si.bodies[0].fill.radius == pytest.approx(2.0 / 20.0, rel=1e-9)


def test_missing_radius_or_stiffness_names_the_field() -> None:
    with pytest.raises(pydantic.ValidationError) as e:
        parse_scene(preset_scene(None))
    locs = {err["loc"] for err in e.value.errors()}
    assert ("bodies", 0, "fill", "radius") in locs
    assert ("materials", "water", "normal_stiffness") in locs
    d = preset_scene("draft")
    d["bodies"][0]["role"] = "rock"
    with pytest.raises(pydantic.ValidationError) as e:
        parse_scene(d)
    msgs = {err["loc"]: err["msg"] for err in e.value.errors()}
    assert "only water fills" in msgs[("bodies", 0, "fill", "radius")]


def test_estimate_reports_preset_errors_and_bounds() -> None:
    est = tsunami2d.estimate(preset_scene("draft"))
    assert est.accuracy == "draft" and set(est.expected_errors) >= {"dam_break", "ritter"}
    assert est.expected_particle_steps <= est.particle_steps
    assert 0 < est.expected_wall_time <= est.wall_time
    assert est.memory_mb > 0


def test_calibration_measures_a_positive_cost_per_particle_step() -> None:
    from tsunami2d.run.cost import calibrate

    c = calibrate(write=False)
    assert c["c1"] > 0 and c["c0"] >= 0
    # At least 1 ns and at most 1 ms per particle-step on any machine this runs on.
    assert 1e-9 < c["c1"] < 1e-3
