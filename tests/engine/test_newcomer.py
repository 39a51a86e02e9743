"""What a newcomer meets (issue 26): careless input gives one located line and exit 2, never a
traceback; `run` refuses a run that does not fit; progress and help a person can read."""

from __future__ import annotations

import copy
import json
import math
import pathlib
from typing import Any

import numpy as np
import pytest
from pydantic import ValidationError

import tsunami2d
from tsunami2d import cli
from tsunami2d.core.errors import SceneFileError, SceneTooLarge
from tsunami2d.core.progress import Progress
from tsunami2d.scene import load_scene, parse_scene

EXAMPLE = pathlib.Path(__file__).resolve().parents[2] / "examples" / "reservoir_rockfall.json"
SEED: dict[str, Any] = json.loads(EXAMPLE.read_text(encoding="utf-8"))

#: A scene that runs in a fraction of a second once the kernels are compiled.
TINY: dict[str, Any] = {
    "name": "tiny",
    "materials": {"w": {"density": 1000.0, "normal_stiffness": 1e6}},
    "bodies": [{"name": "b", "material": "w", "role": "water", "discs": [[0.0, 1.0, 0.1]]}],
    "run": {"duration": 0.01, "time_step": 1e-3, "turn_on": {"skip": True}},
}


def seed(**changes: Any) -> dict[str, Any]:
    d = copy.deepcopy(SEED)
    for path, value in changes.items():
        node: Any = d
        keys = [int(k) if k.isdigit() else k for k in path.split("__")]
        for k in keys[:-1]:
            node = node[k]
        node[keys[-1]] = value
    return d


def write(tmp_path: pathlib.Path, name: str, data: dict[str, Any] | str) -> str:
    p = tmp_path / name
    text = data if isinstance(data, str) else json.dumps(data)  # json writes NaN, Infinity
    p.write_text(text, encoding="utf-8")
    return str(p)


def run_cli(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = cli.main(argv)
    out, err = capsys.readouterr()
    return code, out, err


# -- 1. every number finite, as one rule of the schema ------------------------------------

NAN, INF = float("nan"), float("inf")

FINITE_CASES = [
    ("bodies__0__fill__polygon__1__0", NAN, "bodies.0.fill.polygon.1.0"),
    ("bodies__0__fill__radius", NAN, "bodies.0.fill.radius"),
    ("run__duration", INF, "run.duration"),
    ("run__duration", NAN, "run.duration"),
    ("outputs__sample_interval", INF, "outputs.sample_interval"),
    ("materials__water__unit_weight", -INF, "materials.water.unit_weight"),
    ("materials__rock__normal_stiffness", NAN, "materials.rock.normal_stiffness"),
    ("run__gravity", INF, "run.gravity"),
    ("run__time_step", NAN, "run.time_step"),  # a union with "auto": one error, not three
    ("thickness", NAN, "thickness"),
    ("outputs__gauges__x__2", NAN, "outputs.gauges.x.2"),
    ("elements__0__corners__3__1", -INF, "elements.0.corners.3.1"),
]


@pytest.mark.parametrize(("path", "value", "loc"), FINITE_CASES)
def test_every_number_must_be_finite(path: str, value: float, loc: str) -> None:
    with pytest.raises(ValidationError) as info:
        parse_scene(seed(**{path: value}))
    errors = info.value.errors()
    assert [".".join(str(p) for p in e["loc"]) for e in errors] == [loc]
    assert errors[0]["msg"].startswith("must be a finite number")
    assert "greater than" not in errors[0]["msg"]


def test_finite_rule_covers_nested_histories_and_damping() -> None:
    d = seed(damping={"global": NAN})
    d["disturbances"].append({
        "kind": "motion", "elements": ["shore"], "quantity": "displacement",
        "table": [[0.0, 0.0, 0.0], [1.0, INF, 0.0]],
    })  # fmt: skip
    with pytest.raises(ValidationError) as info:
        parse_scene(d)
    locs = {".".join(str(p) for p in e["loc"]) for e in info.value.errors()}
    assert locs == {"damping.global", "disturbances.1.motion.table.1.1"}
    assert all("finite number" in e["msg"] for e in info.value.errors())


def test_json_text_overflow_and_nan_literals_are_refused() -> None:
    text = json.dumps(SEED).replace('"duration": 60.0', '"duration": 1e400')
    assert "1e400" in text
    for data in (text, json.loads(text), text.replace("1e400", "NaN")):
        with pytest.raises(ValidationError) as info:
            parse_scene(data)
        (e,) = info.value.errors()
        assert e["loc"] == ("run", "duration") and "must be a finite number" in e["msg"]


def test_other_errors_are_unchanged_by_the_rewording() -> None:
    with pytest.raises(ValidationError) as info:
        parse_scene(seed(run__duration=INF, run__safety_factor=-1.0))
    by_loc = {e["loc"]: e for e in info.value.errors()}
    assert by_loc[("run", "safety_factor")]["type"] == "greater_than"
    assert by_loc[("run", "safety_factor")]["msg"] == "Input should be greater than 0"


@pytest.mark.parametrize("command", ["plan", "estimate", "run"])
def test_cli_refuses_non_finite_numbers_in_one_line(
    command: str, tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write(tmp_path, "bad.json", seed(bodies__0__fill__polygon__1__0=NAN))
    argv = [command, path] + (["--out", str(tmp_path / "r.h5")] if command == "run" else [])
    code, out, err = run_cli(argv, capsys)
    assert code == 2
    assert err == f"error: {path}: bodies.0.fill.polygon.1.0: must be a finite number (got nan)\n"
    assert not (tmp_path / "r.h5").exists() and not (tmp_path / "r.h5.partial").exists()


# -- 2. scene files that are not JSON --------------------------------------------------------

NOT_JSON = {
    "empty.json": ("", "the file is empty"),
    "scene.yaml": ("name: x\nunits: SI\n", ":1:1: not valid JSON"),
    "trailing.json": ('{\n  "name": "x",\n  "units": "SI",\n}\n', ":4:1: not valid JSON"),
}


@pytest.mark.parametrize("name", sorted(NOT_JSON))
def test_load_scene_names_file_line_and_column(name: str, tmp_path: pathlib.Path) -> None:
    text, expected = NOT_JSON[name]
    path = write(tmp_path, name, text)
    with pytest.raises(SceneFileError, match="^" + path) as info:
        load_scene(path)
    assert expected in str(info.value) and "\n" not in str(info.value)
    assert isinstance(info.value, ValueError)  # as json.JSONDecodeError was


def test_trailing_comma_and_yaml_are_named() -> None:
    from tsunami2d.scene import _json_problem

    for text, hint in (('{"a": 1,}', "trailing comma"), ("a: 1", "YAML")):
        try:
            json.loads(text)
        except json.JSONDecodeError as exc:
            assert hint in _json_problem("f.json", text, exc)


@pytest.mark.parametrize("command", ["plan", "estimate", "run"])
@pytest.mark.parametrize("name", [*sorted(NOT_JSON), "missing.json"])
def test_cli_bad_scene_files_exit_2_in_one_line(
    command: str, name: str, tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = str(tmp_path / name)
    if name in NOT_JSON:
        write(tmp_path, name, NOT_JSON[name][0])
    argv = [command, path] + (["--out", str(tmp_path / "r.h5")] if command == "run" else [])
    code, out, err = run_cli(argv, capsys)
    assert code == 2
    assert err.startswith(f"error: {path}") and err.count("\n") == 1
    assert "Traceback" not in err
    if name == "missing.json":
        assert "No such file" in err
    else:
        assert NOT_JSON[name][1] in err


def test_cli_scene_that_is_a_directory(
    tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, err = run_cli(["plan", str(tmp_path)], capsys)
    assert code == 2 and err.startswith(f"error: {tmp_path}") and err.count("\n") == 1


# -- 3. --out under a file, plot --snapshots --------------------------------------------------


def test_run_out_under_a_file(tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str]) -> None:
    blocker = tmp_path / "X"
    blocker.write_text("not a directory")
    out = blocker / "result.h5"
    code, _, err = run_cli(["run", str(EXAMPLE), "--out", str(out)], capsys)
    assert code == 2
    assert err == f"error: --out {out}: {blocker} is a file, not a directory\n"
    code, _, err = run_cli(["run", str(EXAMPLE), "--out", str(blocker / "a" / "b.h5")], capsys)
    assert code == 2 and "is a file, not a directory" in err


def test_run_out_is_a_directory(tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run_cli(["run", str(EXAMPLE), "--out", str(tmp_path)], capsys)
    assert code == 2 and "is a directory" in err and err.count("\n") == 1


@pytest.mark.parametrize("value", ["0", "-2", "two"])
def test_plot_snapshots_must_be_positive(value: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        cli.main(["plot", "r.h5", "--snapshots", value])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "argument --snapshots" in err and "Traceback" not in err


def test_plot_snapshots_has_a_help(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        cli.main(["plot", "--help"])
    assert "snapshot figures" in capsys.readouterr().out


def test_plot_of_a_file_that_is_not_a_result(
    tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write(tmp_path, "r.h5", "not HDF5")
    code, _, err = run_cli(["plot", path], capsys)
    assert code == 2 and err == f"error: {path} is not a Tsunami2D result (not an HDF5 file)\n"


# -- 4. the size guard -----------------------------------------------------------------------


def test_estimate_refuses_a_huge_scene_before_making_discs(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import tsunami2d.setup.model

    def no_build(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError("the estimate built the model of a scene that cannot fit")

    monkeypatch.setattr(tsunami2d.setup.model, "build_model", no_build)
    # 0.001 ft discs in the seed's reservoir: some 1e10 discs, terabytes.
    with pytest.raises(SceneTooLarge, match="discs.*GB.*draft"):
        tsunami2d.estimate(seed(bodies__0__fill__radius=0.001))


def test_rough_disc_count_is_close() -> None:
    from tsunami2d.run.cost import rough_disc_count
    from tsunami2d.scene import to_si

    for d in (SEED, seed(bodies__0__fill__radius=1.0)):
        si = to_si(parse_scene(d))
        n = tsunami2d.estimate(si).n_discs
        assert n <= rough_disc_count(si) <= 1.2 * n


def test_available_memory_is_read() -> None:
    from tsunami2d.run.cost import available_memory_mb

    mb = available_memory_mb()
    assert mb > 0 and not math.isnan(mb)


def test_run_refuses_a_scene_too_big_for_memory(
    tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write(tmp_path, "fine.json", seed(bodies__0__fill__radius=0.001))
    out = tmp_path / "r.h5"
    code, stdout, err = run_cli(["run", path, "--out", str(out)], capsys)
    assert code == 2 and err.count("\n") == 1
    assert "GB" in err and "coarser fill radius" in err and '"draft"' in err
    assert not out.exists() and not out.parent.joinpath("r.h5.partial").exists()


def test_run_refuses_when_the_estimate_exceeds_available_memory(
    tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import tsunami2d.run.cost as cost

    # Just under what the run needs (the estimate of the model itself still fits).
    need = tsunami2d.estimate(SEED).memory_mb
    monkeypatch.setattr(cost, "available_memory_mb", lambda: need - 0.5)
    code, _, err = run_cli(["run", str(EXAMPLE), "--out", str(tmp_path / "r.h5")], capsys)
    assert code == 2
    assert err.startswith("error: run refused:") and "of memory" in err and "--force" in err


def test_run_refuses_a_run_longer_than_max_hours(
    tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["run", str(EXAMPLE), "--out", str(tmp_path / "r.h5"), "--max-hours", "1e-4"]
    code, _, err = run_cli(argv, capsys)
    assert code == 2
    assert "of wall time, more than --max-hours 0.0001" in err and '"draft"' in err
    assert not (tmp_path / "r.h5").exists()


def test_force_runs_anyway_and_quiet_prints_no_progress(
    tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write(tmp_path, "tiny.json", TINY)
    out = tmp_path / "tiny.h5"
    argv = ["run", path, "--out", str(out), "--max-hours", "1e-12", "--quiet"]
    code, _, err = run_cli(argv, capsys)
    assert code == 2 and "--max-hours" in err
    code, stdout, err = run_cli([*argv, "--force"], capsys)
    assert code == 0 and out.exists()
    assert err == ""
    assert "compiling" not in stdout and " % " not in stdout and "\r" not in stdout
    assert "status            complete" in stdout


# -- 5. progress -----------------------------------------------------------------------------


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def report(phase: str, steps: int, fraction: float = 0.5) -> Progress:
    return Progress(phase, 0.001 * steps, 10.0, steps, 0.0, fraction)


def test_plain_progress_lines_every_few_seconds(capsys: pytest.CaptureFixture[str]) -> None:
    clock = Clock()
    view = cli.ProgressView(terminal=False, clock=clock)
    view(Progress("compile", 0.0, 0.0, 0, 0.0, 0.0))
    for k in range(121):  # 12 s of reports every 0.1 s
        clock.now = 0.1 * k
        view(report("dynamic", 100 * k))
    view.close(complete=True)
    lines = capsys.readouterr().out.splitlines()
    assert "\r" not in "".join(lines)
    assert lines[0].endswith("compiling kernels (first run only, cached after)")
    assert len(lines) == 4  # compile, then the new phase at 0 s, then at 5 s and 10 s
    assert all("dynamic" in line for line in lines[1:])
    assert lines[-1].endswith("1,000 steps/s")


def test_rate_is_smoothed() -> None:
    """Chunks between events of 1 or 3000 steps every 0.1 s: the raw rate swings from 10 to
    30 000 steps/s; the shown one stays near the mean, 15 005."""
    clock = Clock()
    view = cli.ProgressView(terminal=False, clock=clock, stream=open("/dev/null", "w"))
    steps = 0
    rates = []
    for k in range(200):
        clock.now = 0.1 * k
        steps += 1 if k % 2 else 3000
        view(report("dynamic", steps))
        if clock.now > 6.0:
            rates.append(view.rate)
    assert min(rates) > 0.8 * 15005 and max(rates) < 1.2 * 15005
    # A new phase starts a new average (its steps count from 0).
    view(report("turn-on", 10))
    assert view.rate == 0.0


def test_simulate_reports_compile_before_stepping() -> None:
    seen: list[Progress] = []
    tsunami2d.simulate(TINY, progress=seen.append)
    assert seen[0].phase == "compile" and seen[0].fraction == 0.0
    assert [p.phase for p in seen].count("compile") == 1  # no fluid fill here
    assert seen[-1].phase == "dynamic" and seen[-1].fraction == pytest.approx(1.0)


# -- 6. --help -------------------------------------------------------------------------------


def test_help_is_clean(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        cli.main(["--help"])
    assert info.value.code == 0
    text = capsys.readouterr().out
    assert "`" not in text
    assert cli.DESCRIPTION in text and cli.DESCRIPTION.endswith(".")
    assert "commands:" in text
    for command in ("run", "plan", "estimate", "plot"):
        assert f"tsunami2d {command} " in text  # the epilog's examples
        assert f"    {command} " in text  # argparse's list of commands


# -- 7. results in the scene's units ---------------------------------------------------------


def write_us_result(path: pathlib.Path) -> None:
    """A result of a US scene (all arrays SI, as the engine writes them)."""
    from tsunami2d.results.writer import ResultWriter

    with ResultWriter(
        path, scene_json=json.dumps({"units": "US"}), units="US", engine_version="test",
        plan={}, metadata={},
    ) as w:  # fmt: skip
        w.write_static("particles/discs", {"radius": np.array([0.3048]), "mass": np.ones(1)})
        w.write_static(
            "observables/runup/right_shore", {},
            attrs={"still_water_level": 30.48, "shoreline_x": 3.048},
        )  # fmt: skip
        w.write_static(
            "observables/walls/cliff", {}, attrs={"moment_point": [3.048, 0.0],
                                                   "face_normal": [-1.0, 0.0]},
        )  # fmt: skip
        el = w.time_series("observables/runup/right_shore/elevation", unit="m")
        inund = w.time_series("observables/runup/right_shore/inundation", unit="m")
        wf = w.time_series("observables/walls/cliff/force", unit="N/m", value_shape=(2,))
        wn = w.time_series("observables/walls/cliff/force_nt", unit="N/m", value_shape=(2,))
        wm = w.time_series("observables/walls/cliff/moment", unit="N*m/m")
        en = {
            k: w.time_series(f"observables/energy/{k}", unit="J")
            for k in ("kinetic", "potential", "elastic", "dissipated", "input")
        }
        for i, t in enumerate((0.0, 1.0, 2.0)):
            el.append(i, t, 72.57 * t / 2.0)
            inund.append(i, t, 0.0)
            wf.append(i, t, np.array([14.5939 * t, 0.0]))  # 1 lbf/ft = 14.5939 N/m
            wn.append(i, t, np.array([14.5939 * t, 0.0]))
            wm.append(i, t, 4.4482216152605 * t)  # 1 lbf ft/ft
            for series in en.values():
                series.append(i, t, 1.3558179483314004 * t)  # 1 ft lbf


def test_result_records_know_their_units_and_convert(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "us.h5"
    write_us_result(path)
    r = tsunami2d.open_result(path)
    run_up = r.runup["right_shore"]
    assert r.units == "US" and r.unit_system == "SI"
    assert run_up.scene_units == "US" and run_up.unit_system == "SI"
    assert run_up.max_elevation == pytest.approx(72.57)
    ft = run_up.in_units("US")
    assert ft.unit_system == "US" and ft.unit_of("elevation") == "ft" and ft.unit_of("time") == "s"
    assert ft.max_elevation == pytest.approx(72.57 / 0.3048)  # 238.1 ft
    assert ft.still_water_level == pytest.approx(100.0)
    assert np.array_equal(ft.time, run_up.time)
    assert run_up.max_elevation == pytest.approx(72.57)  # the original is untouched
    assert run_up.in_units().max_elevation == ft.max_elevation  # default: the scene's
    assert ft.in_units("SI").max_elevation == pytest.approx(72.57)
    assert run_up.in_units("SI") is run_up
    wall = r.walls["cliff"].in_units("US")
    assert wall.peak_normal[0] == pytest.approx(2.0, rel=1e-5)  # lbf/ft
    assert wall.impulse_normal == pytest.approx(2.0, rel=1e-5)  # lbf s/ft
    assert wall.moment_point[0] == pytest.approx(10.0)
    assert r.energy is not None and r.energy.in_units("US").kinetic[-1] == pytest.approx(2.0)
    us = r.in_units()
    assert us.unit_system == "US" and us.runup["right_shore"].unit_system == "US"
    assert us.disc_radius is not None and us.disc_radius[0] == pytest.approx(1.0)
    assert us.disc_mass is not None and us.disc_mass[0] == pytest.approx(1.0 / 14.5939, rel=1e-5)
    with pytest.raises(ValueError, match="'SI' or 'US'"):
        run_up.in_units("metric")


def test_terminal_progress_says_compiling(capsys: pytest.CaptureFixture[str]) -> None:
    clock = Clock()
    view = cli.ProgressView(terminal=True, clock=clock)
    view(Progress("compile", 0.0, 0.0, 0, 0.0, 0.0))
    clock.now = 1.0
    view(report("turn-on", 50, 0.01))
    view.close(complete=True)
    captured = capsys.readouterr()
    assert "compiling kernels (first run only, cached after)" in captured.err
    assert "turn-on" in captured.err and captured.out == ""
