"""Fixed grains (issue 27): a body whose discs never move, as a rough bed or a rock ledge."""

from __future__ import annotations

import copy
import math
import pathlib
from typing import Any

import numpy as np
import pytest
from pydantic import ValidationError

import tsunami2d

R = 0.05  # m


def bed_of_grains() -> dict[str, Any]:
    """Ten fixed rock discs in a row on a floor, and a free rock dropped onto them."""
    grains = [[R + 2 * R * i, R, R] for i in range(10)]
    return {
        "name": "fixed_grains",
        "materials": {"rock": {"density": 2650.0, "normal_stiffness": 1e7,
                               "friction_angle": 30.0}},
        "bodies": [
            {"name": "bed", "material": "rock", "role": "rock", "fixed": True,
             "discs": grains},
            {"name": "stone", "material": "rock", "role": "rock", "rotation": "locked",
             "discs": [[0.5 + 0.3 * R, 6 * R, R]]},
        ],
        "elements": [{"name": "floor", "material": "rock",
                      "corners": [[-0.1, -0.1], [1.1, -0.1], [1.1, 0.0], [-0.1, 0.0]]}],
        "damping": {"local": {"normal": 0.5, "shear": 0.5}},
        "run": {"duration": 2.0, "turn_on": {"skip": True}},
        "outputs": {"sample_interval": 0.05, "frames": {"interval": 0.25, "velocity": True}},
    }  # fmt: skip


def test_fixed_grains_never_move_and_carry_what_lands_on_them(tmp_path: pathlib.Path) -> None:
    """A stone (rotation locked, friction 30 degrees) dropped onto a row of fixed grains,
    0.3 R off the valley between two: the grains keep their positions bit for bit through
    the impact, and the stone comes to rest (under 1 mm/s) on the nearer grain. Reference:
    Coulomb statics of a disc on a disc. It touches it (centres 2R apart, to 0.1 %: the
    spring's overlap under its weight is 0.02 %), at a contact angle from the vertical
    below the friction angle (measured 19.5 degrees), and does not reach the floor."""
    plan = tsunami2d.plan(tsunami2d.parse_scene(bed_of_grains()))
    assert "fixed bodies ['bed']" in plan.as_dict()["release"]["reason"]
    out = tmp_path / "grains.h5"
    s = tsunami2d.simulate(bed_of_grains(), out)
    assert s.status == "complete"
    f = tsunami2d.open_result(out).frames
    assert f is not None and f.velocity is not None
    grains0 = f.position[0, :10]
    for k in range(len(f.time)):
        assert np.array_equal(f.position[k, :10], grains0)
    stone = f.position[-1, 10]
    assert float(np.hypot(*f.velocity[-1, 10])) < 1e-3
    gaps = np.hypot(*(grains0 - stone).T)
    k = int(np.argmin(gaps))
    assert gaps[k] == pytest.approx(2 * R, rel=1e-3)
    dx, dy = stone - grains0[k]
    assert math.degrees(math.atan2(abs(dx), dy)) < 30.0
    assert stone[1] > 2 * R  # on the grains, not on the floor


@pytest.mark.parametrize(
    ("disturbance", "where"),
    [({"kind": "release", "bodies": ["bed"], "time": 0.0}, "disturbances.0.bodies.0"),
     ({"kind": "impact", "body": "bed", "velocity": [1.0, 0.0]}, "disturbances.0.body")],
)  # fmt: skip
def test_an_event_that_would_move_fixed_grains_is_refused_at_its_field(
    disturbance: dict[str, Any], where: str
) -> None:
    scene = copy.deepcopy(bed_of_grains())
    scene["disturbances"] = [disturbance]
    with pytest.raises(ValidationError) as info:
        tsunami2d.parse_scene(scene)
    locs = [".".join(str(p) for p in e["loc"]) for e in info.value.errors()]
    assert where in locs, locs
    assert "fixed" in str(info.value)


def test_fixed_water_is_refused() -> None:
    scene = copy.deepcopy(bed_of_grains())
    scene["bodies"][0]["role"] = "water"
    with pytest.raises(ValidationError, match="fixed is for rock"):
        tsunami2d.parse_scene(scene)
