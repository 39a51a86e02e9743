"""Each disturbance moves what it should, as stated, and nothing else."""

from __future__ import annotations

import math
import pathlib
from typing import Any

import numpy as np
import pytest
from pydantic import ValidationError

import tsunami2d
from tsunami2d.scene import load_scene, parse_scene, to_si
from tsunami2d.setup.kinematics import history, ramp

G = 9.80665
FLOOR = [[-1.0, -0.2], [3.0, -0.2], [3.0, 0.0], [-1.0, 0.0]]
WALL = [[2.0, 0.0], [2.2, 0.0], [2.2, 1.0], [2.0, 1.0]]


def scene(disturbances: list[dict[str, Any]], **over: Any) -> dict[str, Any]:
    """A disc resting on a floor, a wall beside it; no turn-on (the disc starts touching)."""
    mat = {"density": 1000.0, "normal_stiffness": 1e6, "friction_angle": 30.0}
    d: dict[str, Any] = {
        "materials": {"m": mat},
        "bodies": [{"name": "disc", "material": "m", "role": "rock",
                    "discs": [[0.5, 0.1, 0.1]], "rotation": "locked"}],
        "elements": [{"name": "floor", "material": "m", "corners": FLOOR},
                     {"name": "wall", "material": "m", "role": "structure", "corners": WALL}],
        "run": {"duration": 1.0, "time_step": 1e-4, "turn_on": {"skip": True}},
        "disturbances": disturbances,
        "outputs": {"sample_interval": 0.01, "frames": {"interval": 0.1}, "energy": True},
    }  # fmt: skip
    d.update(over)
    return d


def frames(d: dict[str, Any], tmp_path: pathlib.Path) -> Any:
    out = tmp_path / "run.h5"
    tsunami2d.simulate(d, out=out)
    return tsunami2d.open_result(out)


def test_tilt_turns_the_named_elements_exactly(tmp_path: pathlib.Path) -> None:
    """A 1 deg smooth tilt about (0, 0) over 0.5 s: at every frame the wall's corners are its
    reference corners turned by 1 deg x (3 s^2 - 2 s^3) (to rounding, 1e-12 m); the floor,
    not named, stays where it was exactly."""
    d = scene([{"kind": "tilt", "angle": 1.0, "pivot": [0.0, 0.0], "duration": 0.5,
                "elements": ["wall"]}])  # fmt: skip
    r = frames(d, tmp_path)
    c0 = np.asarray(WALL)
    for t, corners in zip(r.frames.time, r.frames.element_corners, strict=True):
        s = min(t / 0.5, 1.0)
        a = math.radians(1.0) * (3 * s**2 - 2 * s**3)
        rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
        wall = corners[1][np.argsort(np.arctan2(*(corners[1] - corners[1].mean(0)).T))]
        want = (c0 @ rot.T)[np.argsort(np.arctan2(*((c0 @ rot.T) - (c0 @ rot.T).mean(0)).T))]
        np.testing.assert_allclose(wall, want, atol=1e-12)
        np.testing.assert_allclose(np.sort(corners[0].ravel()), np.sort(np.ravel(FLOOR)))


def test_fault_offset_follows_its_ramp(tmp_path: pathlib.Path) -> None:
    """A linear 0.05 m uplift of the floor over 0.4 s from t = 0.2 s: the floor's corners are
    displaced by offset x ramp(t) at every frame (1e-12 m), and the disc resting on it rises
    with it (with a damped contact, to within its elastic bounce, 1e-3 m: the ramp's start
    is a 0.125 m/s step of the floor's speed, v / omega = 1e-3 m on this contact)."""
    d = scene(
        [{"kind": "fault", "elements": ["floor"], "offset": [0.0, 0.05], "start": 0.2,
          "rise_time": 0.4, "shape": "linear"}],
        damping={"local": {"normal": 0.7}},
    )  # fmt: skip
    r = frames(d, tmp_path)
    f, _ = ramp(r.frames.time, 0.2, 0.4, "linear")
    lift = r.frames.element_corners[:, 0, :, 1].mean(axis=1) - np.mean(np.asarray(FLOOR)[:, 1])
    np.testing.assert_allclose(lift, 0.05 * f, atol=1e-12)
    disc_rise = r.frames.position[:, 0, 1] - r.frames.position[0, 0, 1]
    np.testing.assert_allclose(disc_rise, 0.05 * f, atol=1e-3)


@pytest.mark.parametrize("amplitude_g, sticks", [(0.3, True), (0.9, False)])
def test_disc_on_a_shaken_floor(tmp_path: pathlib.Path, amplitude_g: float, sticks: bool) -> None:
    """The floor is shaken horizontally with a = A sin(2 pi 2 t). With friction 30 deg the
    contact holds while A < g tan 30 = 0.577 g: at A = 0.3 g the (non-rolling) disc moves with
    the floor (relative slip < 1 mm while the floor travels ~20 cm); at A = 0.9 g it slips
    (relative motion > 1 cm)."""
    t = np.linspace(0.0, 1.0, 401)
    acc = amplitude_g * G * np.sin(2 * math.pi * 2 * t)
    table = [[float(a), float(b), 0.0] for a, b in zip(t, acc, strict=True)]
    d = scene([{"kind": "motion", "elements": ["floor", "wall"], "quantity": "acceleration",
                "table": table}])  # fmt: skip
    r = frames(d, tmp_path)
    floor_x = r.frames.element_corners[:, 0, :, 0].mean(axis=1) - 1.0
    slip = (r.frames.position[:, 0, 0] - 0.5) - floor_x
    assert np.max(np.abs(floor_x)) > 0.1
    if sticks:
        assert np.max(np.abs(slip)) < 1e-3
    else:
        assert np.max(np.abs(slip)) > 1e-2


def test_base_acceleration_is_a_body_force_in_the_base_frame(tmp_path: pathlib.Path) -> None:
    """Constant base acceleration 1 m/s^2 in +x on a frictionless floor: in the base frame the
    disc accelerates at -1 m/s^2, x = x0 - t^2/2 exactly (second-order start, constant force:
    to rounding), and the energy books count the inertial force's work as input: kinetic +
    potential + elastic - input stays at its start to 1e-3 of the input."""
    d = scene([{"kind": "base_acceleration", "table": [[0.0, 1.0, 0.0], [10.0, 1.0, 0.0]]}])
    d["materials"]["m"]["friction_angle"] = 0.0
    d["elements"] = d["elements"][:1]
    r = frames(d, tmp_path)
    np.testing.assert_allclose(r.frames.position[:, 0, 0], 0.5 - 0.5 * r.frames.time**2,
                               atol=1e-9)  # fmt: skip
    e = r.energy
    books = e.kinetic + e.potential + e.elastic - e.input
    assert np.max(np.abs(books - books[0])) < 1e-3 * e.input[-1]
    assert e.input[-1] == pytest.approx(0.5 * float(r.disc_mass[0]) * 1.0**2, rel=1e-2)


def test_impact_sets_the_velocity_of_its_body(tmp_path: pathlib.Path) -> None:
    """A disc in the air, held, gets (3, -1) m/s at t = 0.1 s with no gravity: it moves in a
    straight line at that speed from then on (exact to rounding)."""
    d = scene([{"kind": "impact", "body": "disc", "velocity": [3.0, -1.0], "time": 0.1}])
    d["bodies"][0]["discs"] = [[0.5, 0.6, 0.1]]
    d["bodies"][0]["hold_during_turn_on"] = True
    d["run"]["gravity"] = 0.0
    d["run"]["duration"] = 0.3
    d["domain"] = {"xmin": -5, "xmax": 5, "ymin": -5, "ymax": 5}
    d["elements"] = d["elements"][:1]
    r = frames(d, tmp_path)
    t = r.frames.time
    x = np.where(t > 0.1, 0.5 + 3.0 * (t - 0.1), 0.5)
    y = np.where(t > 0.1, 0.6 - 1.0 * (t - 0.1), 0.6)
    np.testing.assert_allclose(r.frames.position[:, 0, 0], x, atol=1e-9)
    np.testing.assert_allclose(r.frames.position[:, 0, 1], y, atol=1e-9)
    assert r.energy.input[-1] == pytest.approx(0.5 * float(r.disc_mass[0]) * 10.0, rel=1e-9)


def test_burst_pushes_discs_radially(tmp_path: pathlib.Path) -> None:
    """A burst of 2 m/s at (0, 0), radius 1 m: a disc at distance 0.5 m gets 1 m/s away from
    the centre; a disc beyond the radius gets nothing (no gravity, no contacts)."""
    d = scene([{"kind": "burst", "center": [0.0, 0.0], "radius": 1.0, "velocity": 2.0}])
    d["bodies"] = [{"name": "b", "material": "m", "role": "water",
                    "discs": [[0.3, 0.4, 0.05], [2.0, 2.0, 0.05]]}]  # fmt: skip
    d["elements"] = []
    d["run"]["gravity"] = 0.0
    d["run"]["duration"] = 0.2
    r = frames(d, tmp_path)
    v = r.frames.velocity[-1]
    np.testing.assert_allclose(v[0], [0.6, 0.8], atol=1e-12)
    np.testing.assert_allclose(v[1], [0.0, 0.0], atol=0)


def test_acceleration_history_integrates_exactly() -> None:
    """A constant acceleration table integrates to v = a t and d = a t^2 / 2 (the trapezoid
    rule is exact for piecewise-linear velocity; 1e-12)."""
    t, dx, dy, vx, vy = history(np.array([[0.0, 2.0, 0.0], [1.0, 2.0, 0.0]]), "acceleration")
    np.testing.assert_allclose(vx, 2.0 * t, atol=1e-12)
    np.testing.assert_allclose(dx, t**2, atol=1e-12)
    assert np.all(dy == 0) and np.all(vy == 0)


def test_bad_disturbances_name_the_field(tmp_path: pathlib.Path) -> None:
    with pytest.raises(ValidationError) as e:
        parse_scene(scene([{"kind": "fault", "elements": ["flor"], "offset": [0, 1],
                            "rise_time": 0.1}]))  # fmt: skip
    assert e.value.errors()[0]["loc"] == ("disturbances", 0, "elements", 0)
    with pytest.raises(ValidationError) as e:
        parse_scene(scene([{"kind": "motion", "elements": ["floor"], "quantity": "velocity",
                            "table": [[0, 0, 0], [0.2, 1, 0], [0.1, 0, 0]]}]))  # fmt: skip
    assert "increase" in str(e.value) and e.value.errors()[0]["loc"][:2] == ("disturbances", 0)
    with pytest.raises(ValidationError) as e:
        parse_scene(scene([{"kind": "impact", "body": "rok", "velocity": [1, 0]}]))
    assert e.value.errors()[0]["loc"] == ("disturbances", 0, "body")


def test_csv_history_is_read_relative_to_the_scene(tmp_path: pathlib.Path) -> None:
    """A motion history in a CSV next to the scene (with a header line) is read and stored
    inline; a scene from the network (allow_files=False) may not name files."""
    (tmp_path / "shake.csv").write_text("t,ax,ay\n0,0,0\n0.5,1.5,0\n1,0,0\n")
    d = scene([{"kind": "base_acceleration", "csv": "shake.csv"}])
    path = tmp_path / "scene.json"
    import json

    path.write_text(json.dumps(d))
    sc = load_scene(path)
    assert sc.disturbances[0].table == [(0.0, 0.0, 0.0), (0.5, 1.5, 0.0), (1.0, 0.0, 0.0)]
    with pytest.raises(ValidationError) as e:
        parse_scene(d, allow_files=False)
    assert e.value.errors()[0]["loc"] == ("disturbances", 0, "csv")


def test_us_motion_table_is_converted() -> None:
    """Columns x, y of a US acceleration table are ft/s^2 (x 0.3048); time is unchanged."""
    d = scene([{"kind": "motion", "elements": ["floor"], "quantity": "acceleration",
                "table": [[0, 10.0, 0], [2.0, 10.0, 0]]}], units="US")  # fmt: skip
    si = to_si(parse_scene(d))
    assert si.disturbances[0].table == [(0, 3.048, 0), (2.0, 3.048, 0)]


def test_plan_names_the_disturbance_terms() -> None:
    p = tsunami2d.plan(scene([{"kind": "tilt", "angle": 1, "pivot": [0, 0], "duration": 1}]))
    assert p["moving_elements"] and not p["base_motion"] and not p["velocity_impulses"]
    p = tsunami2d.plan(scene([{"kind": "base_acceleration", "table": [[0, 0, 0], [1, 1, 0]]}]))
    assert p["base_motion"] and not p["moving_elements"]
    assert not tsunami2d.plan(scene([]))["base_motion"]


EXAMPLES = pathlib.Path(__file__).resolve().parents[2] / "examples"


@pytest.mark.parametrize(
    "name",
    ["fault_offset", "tectonic_tilt", "earthquake_reservoir", "meteor_impact", "breakwater",
     "submarine_landslide"],
)  # fmt: skip
def test_example_scene_runs(name: str) -> None:
    """Each disturbance example loads (CSV next to it), settles and runs its first second
    without instability, losing no disc; its energy books close to 2 % of the potential
    energy (damped contacts; the disturbance's work is booked as input)."""
    sc = load_scene(EXAMPLES / f"{name}.json").model_dump(by_alias=True)
    sc["run"]["duration"] = 1.0
    sc["outputs"]["frames"] = None
    summary = tsunami2d.simulate(parse_scene(sc))
    assert summary.status == "complete" and summary.removed_discs == 0
    assert summary.recorders["energy"]["max_balance_error_fraction"] < 0.02


def basin_against_wall(packing: str, polydispersity: float) -> dict[str, Any]:
    h, w = 4.0, 8.0
    return {
        "materials": {"w": {"density": 1000.0, "normal_stiffness": 2e7},
                      "c": {"density": 2400.0, "normal_stiffness": 2e8}},
        "bodies": [{"name": "water", "material": "w", "role": "water",
                    "fill": {"polygon": [[0, 0], [w, 0], [w, h], [0, h]], "radius": 0.16,
                             "packing": packing, "polydispersity": polydispersity}}],
        "elements": [
            {"name": "bed", "material": "c", "corners": [[-1, -0.5], [w + 1, -0.5], [w + 1, 0],
                                                         [-1, 0]]},
            {"name": "left", "material": "c", "corners": [[-1, 0], [0, 0], [0, h + 2],
                                                          [-1, h + 2]]},
            {"name": "wall", "material": "c", "role": "structure",
             "corners": [[w, 0], [w + 1, 0], [w + 1, h + 2], [w, h + 2]]},
        ],
        "damping": {"local": {"normal": 0.5}},
        "run": {"duration": 1.0, "turn_on": {"max_time": 20.0, "energy_ratio": 1e-7}},
        "outputs": {"sample_interval": 0.1, "walls": [{"element": "wall"}]},
    }  # fmt: skip


@pytest.mark.parametrize(
    "packing, p, low, high",
    # A hexagonal lattice of equal frictionless discs carries about a third of the hydrostatic
    # lateral load (its contact directions are 0 and +-60 deg); a disordered polydisperse
    # packing about three quarters (measured 0.73 at p = 0.2 with r = 0.1 m, 5 m deep). These
    # bands document what the disc water reaches today, not a target.
    [("hex", 0.0, 0.25, 0.45), ("polydisperse", 0.2, 0.6, 0.9)],
)
def test_settled_basin_load_on_a_wall(packing: str, p: float, low: float, high: float) -> None:
    """A settled basin against a wall: the mean normal force over 1 s compared with the
    hydrostatic 1/2 rho g h^2 of the depth measured at the face; and the design check uses
    the wall's own weight (gamma A = 2400 g x 6 m^2) and centroid."""
    summary = tsunami2d.simulate(basin_against_wall(packing, p))
    rec = summary.recorders["walls/wall"]
    d = rec["design_check"]
    assert low < d["ratio_peak_to_hydrostatic"] and rec["max_depth_at_face"] > 2.5
    assert d["inputs"]["weight"] == pytest.approx(2400.0 * G * 6.0, rel=1e-12)
    assert d["lever_arm"] == pytest.approx(0.5, rel=1e-9)  # heel at x = 9, centroid x = 8.5
    assert 0.0 < d["min_sliding_factor"] < math.inf
    ratio_mean = rec["peak_normal_force"] / d["hydrostatic_force"]
    assert ratio_mean < high * 1.2  # the peak of a settled basin is its mean (damped)


def test_flap_rotation_history(tmp_path: pathlib.Path) -> None:
    """A flap (the wall) hinged at its foot (2, 0) turns by the tabulated angle: at every frame
    its corners are the reference corners turned by angle(t) about the hinge (1e-12 m)."""
    table = [[0.0, 0.0], [0.5, -5.0], [1.0, 0.0]]
    d = scene([{"kind": "rotation", "elements": ["wall"], "pivot": [2.0, 0.0], "table": table}])
    r = frames(d, tmp_path)
    c0 = np.asarray(WALL) - [2.0, 0.0]
    for t, corners in zip(r.frames.time, r.frames.element_corners, strict=True):
        a = math.radians(np.interp(t, [0.0, 0.5, 1.0], [0.0, -5.0, 0.0]))
        rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
        want = c0 @ rot.T + [2.0, 0.0]
        got = corners[1]
        # Corner order may differ (stored counter-clockwise): compare as sets of points.
        d2 = ((got[:, None, :] - want[None, :, :]) ** 2).sum(-1)
        assert np.all(d2.min(axis=1) < 1e-24)


def test_fast_impactor_shortens_the_auto_time_step() -> None:
    """A 300 ft/s impactor: the automatic step keeps its travel per step within 5 % of the
    smallest radius (the kinematic limit), below the contact-based step."""
    est = tsunami2d.estimate(str(EXAMPLES / "meteor_impact.json"))
    speed = math.hypot(212.0, 212.0) * 0.3048  # m/s
    r_min = 5.0 * 0.3048
    assert est.dt * speed <= 0.05 * r_min * (1 + 1e-12)
    assert est.dt < 0.2 * est.dt_critical


def glued_stack(fraction: float) -> dict[str, Any]:
    """Two discs glued by cohesion, one on the other on the floor, the top one 1 mm off the
    axis (so gravity shears their contact), stepped at ``fraction`` of the critical step
    sqrt(m/k) (a step the run accepts): their shear-and-spin mode, at omega = sqrt(6 k/m) for
    the pair alone, is beyond leapfrog's limit omega dt < 2 from fraction 0.82 on."""
    mat = {"density": 1000.0, "normal_stiffness": 1e6, "shear_stiffness": 1e6,
           "friction_angle": 30.0, "cohesion": 1e7}  # fmt: skip
    d = scene([], outputs={"sample_interval": 0.01, "energy": True})
    d["materials"] = {"m": mat}
    d["bodies"] = [{"name": "pair", "material": "m", "role": "rock",
                    "discs": [[0.5, 0.1, 0.1], [0.501, 0.3, 0.1]]}]  # fmt: skip
    d["elements"] = d["elements"][:1]
    m = 1000.0 * math.pi * 0.1**2
    k = 0.5 * 1e6  # two coatings of 1e6 N/m in series
    d["run"]["time_step"] = fraction * math.sqrt(m / k)
    d["run"]["duration"] = 2.0
    return d


def test_energy_watchdog_stops_a_run_that_creates_energy() -> None:
    """The glued stack at 0.95 of the critical step: its shear mode grows exponentially. With
    the energy budget recorded (sampled every step here) the run stops with a diagnosis
    naming the energy growth, before the overlap or the domain checks trip (without the
    budget a disc leaves the domain at ~0.8 s)."""
    with pytest.raises(tsunami2d.NumericalInstability) as e:
        tsunami2d.simulate(glued_stack(0.95))
    assert e.value.report["quantity"].startswith("energy growth")
    assert "time step" in str(e.value) and e.value.report["fix"]


def test_body_with_fixed_acceleration_pushes_what_it_touches(tmp_path: pathlib.Path) -> None:
    """A plate of discs given a fixed acceleration (2, 0) m/s^2 from rest at t = 0.2 s, until
    t = 0.6 s, with no gravity: its discs follow x = x0 + (t - 0.2)^2 exactly whatever they
    touch (a free disc ahead of them is pushed), then coast at the 0.8 m/s they reached
    (zero force); the energy books count the drive's work as input (1 %). The acceleration
    starts with the kick after the event (first-order start): x lags a dt t / 2 <= 5e-5 m."""
    d = scene([{"kind": "body_motion", "body": "plate", "acceleration": [2.0, 0.0],
                "start": 0.2, "end": 0.6}])  # fmt: skip
    d["bodies"] = [
        {"name": "plate", "material": "m", "role": "rock", "discs": [[0.0, 0.5, 0.1]]},
        {"name": "ball", "material": "m", "role": "rock", "discs": [[0.25, 0.5, 0.1]]},
    ]
    d["elements"] = []
    d["run"]["gravity"] = 0.0
    d["domain"] = {"xmin": -5, "xmax": 5, "ymin": -5, "ymax": 5}
    r = frames(d, tmp_path)
    t = r.frames.time
    x = np.where(t <= 0.2, 0.0, np.where(t <= 0.6, (t - 0.2) ** 2, 0.16 + 0.8 * (t - 0.6)))
    np.testing.assert_allclose(r.frames.position[:, 0, 0], x, atol=5e-5)
    assert r.frames.position[-1, 1, 0] > 0.25 + 0.1  # the ball was pushed
    e = r.energy
    books = e.kinetic + e.potential + e.elastic + e.dissipated - e.input
    assert np.max(np.abs(books - books[0])) < 0.01 * max(e.input.max(), 1e-9)


def test_an_element_at_rest_after_its_displacement_table_ends() -> None:
    """Beyond its last row the step loop holds a table's last row: the element stays where
    the table left it, so its velocity there must be zero (reference: rest). A push whose table
    ends mid-motion (the celerity channel's cosine ramp) kept its last segment's slope as the
    velocity before."""
    from tsunami2d.analysis import validation as V
    from tsunami2d.setup.kinematics import build_kinematics

    si = to_si(parse_scene(V.celerity_channel(length_over_depth=10, gauges=(2.0, 8.0))))
    names = [e.name for e in si.elements]
    centres = np.array([np.mean(e.corners, axis=0) for e in si.elements])
    kin = build_kinematics(si, names, [e.role for e in si.elements], centres)
    assert kin is not None
    tab = kin.table[kin.start[0] : kin.start[1]]
    end = float(np.asarray(si.disturbances[0].table)[-1, 0])
    after = tab[tab[:, 0] > end]
    assert after.size and np.all(after[:, 4:6] == 0.0)
    assert np.all(after[:, 1] == tab[tab[:, 0] <= end][-1, 1])  # held where it ended
