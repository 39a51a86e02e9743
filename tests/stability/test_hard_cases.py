"""Hard cases stay numerically stable: each runs to the end, stays finite, loses no disc,
keeps its energy books closed within a stated bound, and no disc crosses an element.

Small versions (a few hundred discs, seconds of simulated time) so that the suite stays lean;
each states what it stresses.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

import tsunami2d
from tsunami2d.core.geometry import points_in_polygon

FT = 0.3048


def element(name: str, corners: list[list[float]]) -> dict[str, Any]:
    return {"name": name, "material": "base", "corners": corners}


def basin(*, water_k: float = 4e6, base_k: float = 1e7, depth: float = 40.0,
          length: float = 200.0, radius: float = 2.5) -> dict[str, Any]:  # fmt: skip
    """A US-unit basin with a thin (2 ft) bed split in three and two walls."""
    third = length / 3
    return {
        "units": "US",
        "domain": {"xmin": -100, "xmax": length + 100, "ymin": -100, "ymax": 3000},
        "materials": {"water": {"unit_weight": 62.4, "normal_stiffness": water_k},
                      "base": {"unit_weight": 150.0, "normal_stiffness": base_k}},
        "bodies": [{"name": "water", "material": "water", "role": "water",
                    "fill": {"polygon": [[0, 0], [length, 0], [length, depth], [0, depth]],
                             "radius": radius, "packing": "polydisperse"}}],
        "elements": [
            element("bed_a", [[-10, -2], [third, -2], [third, 0], [-10, 0]]),
            element("bed_b", [[third, -40], [2 * third, -40], [2 * third, 0], [third, 0]]),
            element("bed_c", [[2 * third, -2], [length + 10, -2], [length + 10, 0],
                              [2 * third, 0]]),
            element("left", [[-10, 0], [0, 0], [0, 1500], [-10, 1500]]),
            element("right", [[length, 0], [length + 10, 0], [length + 10, 1500],
                              [length, 1500]]),
        ],
        "damping": {"local": {"normal": 0.2}},
        "run": {"gravity": 32.2, "duration": 2.0, "turn_on": {"max_time": 20.0}},
        "outputs": {"sample_interval": 0.05, "energy": True, "frames": {"interval": 0.5}},
    }  # fmt: skip


def run_and_check(scene: dict[str, Any], tmp_path: Any, energy_bound: float) -> Any:
    out = tmp_path / "hard.h5"
    summary = tsunami2d.simulate(scene, out=out)
    assert summary.status == "complete"
    assert summary.removed_discs == 0
    r = tsunami2d.open_result(out)
    pos = r.frames.position
    assert np.all(np.isfinite(pos)) and pos.shape[1] == summary.n_discs  # no disc lost
    # No disc centre inside any element at any frame (none crossed or tunnelled into one).
    for f in range(len(r.frames)):
        for e in r.frames.element_corners[f]:
            assert not points_in_polygon(pos[f], e).any()
    assert summary.recorders["energy"]["max_balance_error_fraction"] < energy_bound
    return summary


def test_stiffness_contrast_rock_1000x_water(tmp_path: Any) -> None:
    """Rock blocks 1000x stiffer than the water they fall into: the time step follows the
    stiffest contact, the run stays stable; books within 0.1 % (damped contacts; measured
    0.0025 %, 0.31 % before the dashpots' books were second order)."""
    sc = basin(water_k=1e6, base_k=1e9)
    sc["materials"]["rock"] = {"unit_weight": 150.0, "normal_stiffness": 1e9}
    sc["bodies"].append({"name": "rock", "material": "rock", "role": "rock",
                         "hold_during_turn_on": True,
                         "fill": {"polygon": [[60, 60], [120, 60], [120, 80], [60, 80]],
                                  "radius": 4.0, "packing": "hex"}})  # fmt: skip
    sc["disturbances"] = [{"kind": "release", "bodies": ["rock"]}]
    run_and_check(sc, tmp_path, 0.001)


def test_fast_impactor_over_a_thin_bed(tmp_path: Any) -> None:
    """A 300 ft/s block dives into 40 ft of water over a 2 ft thick bed: the kinematic limit
    of the time step keeps it from tunnelling; nothing crosses the bed. Books within 1.5 %
    (measured 0.47 %; 2.3 % before the dashpots' books were second order)."""
    sc = basin()
    sc["materials"]["rock"] = {"unit_weight": 150.0, "normal_stiffness": 1e7}
    sc["bodies"].append({"name": "meteor", "material": "rock", "role": "impactor",
                         "hold_during_turn_on": True,
                         "discs": [[100, 70, 4.0], [108, 70, 4.0], [104, 77, 4.0]]})  # fmt: skip
    sc["disturbances"] = [{"kind": "impact", "body": "meteor", "velocity": [0.0, -300.0]}]
    sc["domain"]["ymax"] = 3000
    run_and_check(sc, tmp_path, 0.015)


def test_fault_offset_20_ft_in_a_tenth_of_a_second(tmp_path: Any) -> None:
    """The middle bed segment (40 ft deep block) jumps 20 ft up in 0.1 s under 40 ft of water,
    the most violent push of the suite (200 ft/s; the work put in is ~37x the initial potential
    energy). Books within 4 % of the initial potential energy (measured 1.86 %, second order
    in the time step: 0.46 % and 0.11 % at half and a quarter of it; 6.0 % when the dashpots'
    books were first order, docs/stability.md)."""
    sc = basin()
    sc["disturbances"] = [{"kind": "fault", "elements": ["bed_b"], "offset": [0, 20],
                           "rise_time": 0.1, "shape": "linear"}]  # fmt: skip
    run_and_check(sc, tmp_path, 0.04)


def test_fault_offset_undamped_books_the_element_work(tmp_path: Any) -> None:
    """The same fault without dashpots, sampled every 0.01 s so that the push is seen while
    it acts: the books, with the element's work summed by the trapezoid rule (second order),
    stay within 2 % of the initial potential energy (measured 1.41 %, a transient during the
    push; 0.44 % and 0.12 % at half and a quarter of the time step: second order. With the
    work of each step booked whole at its start, 18 %). The water is twice as stiff as in the
    damped case: with 4e6 lbf/ft the undamped push squeezed discs to 0.496 r in one settled
    packing and 0.629 r (past the watchdog's 0.5 r) in another that differs from it only by
    the rounding of the turn-on's sums; with 8e6, 0.38 r."""
    sc = basin(water_k=8e6)
    sc["damping"] = {"local": {"normal": 0.0}}
    sc["outputs"]["sample_interval"] = 0.01
    sc["disturbances"] = [{"kind": "fault", "elements": ["bed_b"], "offset": [0, 20],
                           "rise_time": 0.1, "shape": "linear"}]  # fmt: skip
    run_and_check(sc, tmp_path, 0.02)


def test_tilt_10_degrees_in_one_second(tmp_path: Any) -> None:
    """The whole basin turns 10 deg about its centre in 1 s. Books within 0.1 % (measured
    0.020 %; 0.19 % before the dashpots' books were second order)."""
    sc = basin()
    sc["disturbances"] = [{"kind": "tilt", "angle": 10.0, "pivot": [100, 0], "duration": 1.0}]
    run_and_check(sc, tmp_path, 0.001)


def test_scene_generated_with_30_percent_overlaps(tmp_path: Any) -> None:
    """Explicit discs placed overlapping by 30 % of their diameter (centre distance 1.4 r, an
    overlap of 0.6 r, beyond the watchdog's 0.5 r): turn-on relaxes them without explosion
    and ends only once overlaps are within its tolerance. Books within 1e-4 (measured
    2.6e-9)."""
    r = 2.5
    xs = np.arange(5.0, 195.0, 1.4 * r)
    ys = np.arange(r, 30.0, 1.4 * r)
    discs = [[float(x), float(y), r] for y in ys for x in xs]
    sc = basin()
    sc["bodies"][0] = {"name": "water", "material": "water", "role": "water", "discs": discs}
    sc["run"]["turn_on"]["max_time"] = 60.0  # the released spring energy takes a while to damp
    summary = run_and_check(sc, tmp_path, 1e-4)
    assert summary.turn_on_steps > 100
    assert not summary.warnings


@pytest.mark.slow
def test_seed_case_without_damping_keeps_its_energy(tmp_path: Any) -> None:
    """The seed case as the paper runs it (no damping at all), 60 s: the energy books stay
    within 0.5 % of the initial potential energy (measured 0.1 %)."""
    import pathlib

    scene = tsunami2d.load_scene(pathlib.Path(__file__).resolve().parents[2]
                                 / "examples" / "reservoir_rockfall.json")  # fmt: skip
    summary = tsunami2d.simulate(scene)
    assert summary.status == "complete"
    assert summary.recorders["energy"]["max_balance_error_fraction"] < 0.005
    assert math.isfinite(summary.recorders["walls/cliff"]["peak_normal_force"])


def test_user_time_step_beyond_the_stable_limits_is_refused(tmp_path: Any) -> None:
    """A fixed step above the critical step sqrt(m/k), or one in which a 1000 ft/s impactor
    would travel more than half the smallest radius, is refused at start: a ValidationError
    at run.time_step with the limit and the fix, nothing written."""
    from pydantic import ValidationError

    from tsunami2d.scene import parse_scene, to_si
    from tsunami2d.setup.model import build_model

    sc = basin()
    sc["materials"]["rock"] = {"unit_weight": 150.0, "normal_stiffness": 1e7}
    sc["bodies"].append({"name": "meteor", "material": "rock", "role": "impactor",
                         "hold_during_turn_on": True, "discs": [[100, 70, 4.0]]})  # fmt: skip
    sc["disturbances"] = [{"kind": "impact", "body": "meteor", "velocity": [0.0, -1000.0]}]
    est = tsunami2d.estimate(sc)
    r_min = float(build_model(to_si(parse_scene(sc))).r.min())  # m
    v = 1000.0 * FT  # m/s
    # Below the critical step but 0.6 r_min of travel per step (the refusal is at 0.5).
    dt_kin = 0.6 * r_min / v
    assert dt_kin < est.dt_critical
    for dt, words in ((10.0 * est.dt_critical, "critical time step"),
                      (dt_kin, "smallest radius")):  # fmt: skip
        sc["run"]["time_step"] = dt
        out = tmp_path / "refused.h5"
        with pytest.raises(ValidationError) as info:
            tsunami2d.simulate(sc, out=out)
        errors = info.value.errors()  # 10x the critical step breaks both limits
        assert all(e["loc"] == ("run", "time_step") for e in errors)
        assert any(words in e["msg"] for e in errors)
        assert all("at most" in e["msg"] for e in errors)  # the fix: an accepted step
        assert not out.exists()


def test_user_time_step_accepted_yet_unstable_stops_with_a_diagnosis(tmp_path: Any) -> None:
    """Deliberately too large a user time step that the start check lets through: 0.95 of
    the critical step, for two discs glued by cohesion one on the other (their shear-and-spin
    mode, omega = sqrt(6 k/m), is unstable above 0.82 of it). The watchdog stops the run with
    a diagnosis naming the quantity, the time step and a fix; the partial results stay
    readable, marked incomplete, with the same diagnosis."""
    import json

    m = 1000.0 * math.pi * 0.1**2  # kg, a 0.1 m disc of unit thickness
    k = 0.5e6  # N/m, two coatings of 1e6 in series
    mat = {"density": 1000.0, "normal_stiffness": 1e6, "shear_stiffness": 1e6,
           "friction_angle": 30.0, "cohesion": 1e7}  # fmt: skip
    sc = {"materials": {"m": mat},
          "bodies": [{"name": "pair", "material": "m", "role": "rock",
                      "discs": [[0.5, 0.1, 0.1], [0.501, 0.3, 0.1]]}],
          "elements": [{"name": "floor", "material": "m",
                        "corners": [[-1, -0.2], [3, -0.2], [3, 0], [-1, 0]]}],
          "run": {"duration": 2.0, "time_step": 0.95 * math.sqrt(m / k),
                  "turn_on": {"skip": True}},
          "outputs": {"sample_interval": 0.01, "energy": True}}  # fmt: skip
    out = tmp_path / "blowup.h5"
    with pytest.raises(tsunami2d.NumericalInstability) as info:
        tsunami2d.simulate(sc, out=out)
    report = info.value.report
    assert report["time_step"] == pytest.approx(0.95 * math.sqrt(m / k))
    assert report["time"] < 2.0 and isinstance(report["fix"], str) and report["fix"]
    r = tsunami2d.open_result(out)
    assert r.status == "incomplete" and r.summary["status"] == "incomplete"
    assert r.diagnosis is not None and json.loads(r.diagnosis)["quantity"] == report["quantity"]
