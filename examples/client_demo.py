"""The seed case through the job service, with the Python client (notebook style: each ``# %%``
block is a cell).

Start a service first (``tsunami2d serve``), then::

    python examples/client_demo.py                      # the server of $TSUNAMI2D_URL
    python examples/client_demo.py --server http://127.0.0.1:8000 --duration 12

It submits examples/reservoir_rockfall.json, follows the job with a progress bar, prints the
run-up maxima and the cliff's wall-force summary (design check) and saves plots and the HDF5
result into --out (default results/client_demo). All numbers from the service are SI per unit
width; the seed case is written in US units, so the figures are given in both.
"""

# %% Setup
from __future__ import annotations

import argparse
import json
import math
import pathlib
import sys

from tsunami2d_client import Client, Job, Tsunami2DError

HERE = pathlib.Path(__file__).resolve().parent
SEED = HERE / "reservoir_rockfall.json"
FT = 0.3048  # m
LBF_PER_FT = 14.593903  # N/m
LBF_FT_PER_FT = 4.448222  # N*m/m


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--server", help="the service (default $TSUNAMI2D_URL)")
    ap.add_argument("--api-key", help="API key (default $TSUNAMI2D_API_KEY)")
    ap.add_argument("--duration", type=float, help="simulated seconds (default: the scene's 60)")
    ap.add_argument("--out", type=pathlib.Path, default=pathlib.Path("results/client_demo"))
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    return ap.parse_args(argv)


def both(value: float, si: str, factor: float, us: str) -> str:
    if not math.isfinite(value):
        return "n/a"
    return f"{value:,.4g} {si} ({value / factor:,.4g} {us})"


# %% Submit the seed case and wait for it
def submit_and_wait(client: Client, duration: float | None, progress: bool) -> Job:
    scene = json.loads(SEED.read_text())
    if duration is not None:
        scene["run"]["duration"] = duration
    job = client.submit(scene)  # validated locally first (if the engine is installed)
    print(f"job {job.id}: {job.status}; estimate {job.estimate}")
    print("physics on:", ", ".join(job.plan().on))
    return job.wait(progress=progress)


# %% Run-up maxima
def print_runup(job: Job) -> None:
    for name, shore in job.runup().items():
        print(
            f"run-up {name}: max elevation {both(shore.max_elevation, 'm', FT, 'ft')} at "
            f"t = {shore.time_of_max_elevation:.2f} s; max inundation "
            f"{both(shore.max_inundation, 'm', FT, 'ft')} at t = "
            f"{shore.time_of_max_inundation:.2f} s"
        )


# %% The cliff's wall forces and design check
def print_cliff(job: Job) -> None:
    cliff = job.wall_forces()["cliff"]
    check = cliff.design_check
    force = ("N/m", LBF_PER_FT, "lbf/ft")
    moment = ("N*m/m", LBF_FT_PER_FT, "lbf*ft/ft")
    print("cliff wall forces (per unit width):")
    print(
        f"  peak normal force      {both(cliff.peak_normal_force.value, *force)} "
        f"at t = {cliff.peak_normal_force.time:.2f} s"
    )
    print(
        f"  peak horizontal force  {both(cliff.peak_horizontal_force.value, *force)} "
        f"at t = {cliff.peak_horizontal_force.time:.2f} s"
    )
    print(f"  peak moment            {both(cliff.peak_moment.value, *moment)}")
    print(f"  normal impulse         {cliff.impulse_normal:,.4g} N*s/m")
    print(f"  design check: governing load {check.governing_load}")
    print(f"    moment at peak force {both(check.moment_at_peak_normal_force, *moment)}")
    mean = both(check.mean_normal_force_while_loaded, *force)
    print(f"    loaded for {check.loaded_duration:.2f} s, mean force then {mean}")
    print(f"    note: {check.note}")


# %% Plots and the HDF5 file
def save(job: Job, out: pathlib.Path) -> list[pathlib.Path]:
    out.mkdir(parents=True, exist_ok=True)
    written = [job.download(out / "reservoir_rockfall.h5")]  # tsunami2d.open_result reads it
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError:
        print("matplotlib is not installed: no plots", file=sys.stderr)
        return written

    fig = Figure(figsize=(8, 5))
    FigureCanvasAgg(fig)
    top, bottom = fig.subplots(2, 1, sharex=True)
    for name, shore in job.runup().items():
        top.plot(shore.time, shore.elevation, label=name)
        bottom.plot(shore.time, shore.inundation, label=name)
    top.set_ylabel("run-up elevation (m)")
    bottom.set_ylabel("inundation (m)")
    bottom.set_xlabel("time (s)")
    top.legend()
    fig.savefig(out / "runup.png", dpi=110)
    written.append(out / "runup.png")

    series = job.wall_forces(series=True)["cliff"].series
    if series is not None:
        fig = Figure(figsize=(8, 5))
        FigureCanvasAgg(fig)
        top, bottom = fig.subplots(2, 1, sharex=True)
        top.plot(series.time, series.normal / 1e3)
        top.set_ylabel("normal force (kN/m)")
        bottom.plot(series.time, series.moment / 1e3)
        bottom.set_ylabel("moment (kN*m/m)")
        bottom.set_xlabel("time (s)")
        fig.suptitle("cliff")
        fig.savefig(out / "cliff_forces.png", dpi=110)
        written.append(out / "cliff_forces.png")

    gauges = job.gauges()
    fig = Figure(figsize=(8, 4))
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    for k, x in enumerate(gauges.x):
        ax.plot(gauges.time, gauges.elevation[:, k], label=f"x = {x:.0f} m")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("free surface above still water (m)")
    ax.legend(fontsize="small")
    fig.savefig(out / "gauges.png", dpi=110)
    written.append(out / "gauges.png")
    return written


# %% Main
def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        with Client(args.server, args.api_key) as client:
            print(f"service {client.base_url}")
            job = submit_and_wait(client, args.duration, progress=not args.no_progress)
            print_runup(job)
            print_cliff(job)
            for path in save(job, args.out):
                print("wrote", path)
    except Tsunami2DError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
