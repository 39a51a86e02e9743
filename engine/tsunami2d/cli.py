"""Command line: ``tsunami2d run | plan | estimate | plot`` (and subcommands of other installed
packages, e.g. the service's ``serve``).

``run`` shows a progress bar (simulated time, steps/s, ETA) and closes with a summary in the
scene's own units; ``plan`` lists each physics term on or off with its reason; ``plot`` writes
PNG figures of a result file.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

from pydantic import ValidationError


def _fmt_errors(exc: ValidationError) -> str:
    lines = [f"the scene is not valid ({exc.error_count()} problem(s)):"]
    for e in exc.errors():
        loc = ".".join(str(p) for p in e["loc"])
        lines.append(f"  {loc}: {e['msg']}")
    return "\n".join(lines)


def _cmd_plan(args: argparse.Namespace) -> int:
    from tsunami2d import load_scene, plan
    from tsunami2d.core.threads import describe_policy

    print(plan(load_scene(args.scene)))
    print(describe_policy())
    return 0


def _cmd_estimate(args: argparse.Namespace) -> int:
    from tsunami2d import estimate
    from tsunami2d.run.cost import calibrate

    if args.calibrate:
        c = calibrate()
        print(f"calibrated        {c['c0'] * 1e6:.3g} us per step + {c['c1'] * 1e9:.3g} ns per "
              "particle-step (cached for this machine)")  # fmt: skip
    e = estimate(args.scene)
    print(f"zones             {e.n_discs} discs, {e.n_elements} elements")
    print(f"time step         {e.dt:.4g} s (critical {e.dt_critical:.4g} s)")
    print(f"steps             {e.dynamic_steps} dynamic + ~{e.expected_turn_on_steps} turn-on "
          f"(at most {e.max_turn_on_steps})")  # fmt: skip
    print(f"particle-steps    ~{e.expected_particle_steps:,} (at most {e.particle_steps:,})")
    print(f"memory            ~{e.memory_mb:.0f} MB")
    print(f"wall time         ~{e.expected_wall_time:.3g} s (at most {e.wall_time:.3g} s); "
          f"throughput {e.throughput}")  # fmt: skip
    if e.accuracy:
        print(f"accuracy          preset {e.accuracy!r}; on the reference cases it gave:")
        for case, err in e.expected_errors.items():
            print(f"                  {case}: {err}")
    return 0


def _t(value: float | None) -> str:
    return "-" if value is None else f"{value:.2f} s"


def _ratio(value: float | None) -> str:
    return "-" if value is None else f"{value:.3g}"


def _summary_lines(summary: Any, units: str) -> list[str]:
    from tsunami2d.core.units import from_si, symbol

    def q(value: float, dim: str) -> str:
        return f"{from_si(value, dim, units):,.4g} {symbol(dim, units)}"  # type: ignore[arg-type]

    s = summary
    lines = [
        f"status            {s.status}",
        f"zones             {s.n_discs} discs, {s.n_elements} elements",
        f"time step         {s.dt:.4g} s ({s.dt / s.dt_critical:.2f} of critical "
        f"{s.dt_critical:.4g} s)",
        f"steps             {s.turn_on_steps} turn-on ({s.turn_on_time:.3g} s) + {s.steps} dynamic",
        f"wall time         {s.wall_time:.2f} s (JIT compile {s.compile_time:.2f} s)",
        f"particle-steps/s  {s.particle_steps_per_second:,.3g}",
        f"threads           {s.threads}",
    ]
    if s.removed_discs:
        lines.append(f"removed discs     {s.removed_discs} left the domain (domain.on_exit)")
    for key, rec in s.recorders.items():
        if key.startswith("runup/") and rec:
            name = key.split("/", 1)[1]
            lines.append(
                f"run-up {name:<10} max {q(rec['max_elevation'], 'length')} above still water "
                f"at t = {rec['time_of_max_elevation']:.2f} s; inundation "
                f"{q(rec['max_inundation'], 'length')} at t = "
                f"{rec['time_of_max_inundation']:.2f} s"
            )
        elif key.startswith("walls/") and rec:
            name = key.split("/", 1)[1]
            lines.append(
                f"wall {name:<12} peak normal force "
                f"{q(rec['peak_normal_force'], 'force_per_width')} at t = "
                f"{rec['time_of_peak_normal_force']:.2f} s; peak horizontal "
                f"{q(rec['peak_horizontal_force'], 'force_per_width')} at t = "
                f"{rec['time_of_peak_horizontal_force']:.2f} s; first loaded at t = "
                f"{rec['time_of_first_load']:.2f} s; normal impulse "
                f"{q(rec['impulse_normal'], 'impulse_per_width')}"
            )
            d = rec.get("design_check")
            if d and "min_sliding_factor" in d:
                lines.append(
                    f"  design check    sliding FS min {d['min_sliding_factor']:.3g} at t = "
                    f"{_t(d['time_of_min_sliding_factor'])}; overturning FS min "
                    f"{d['min_overturning_factor']:.3g} at t = "
                    f"{_t(d['time_of_min_overturning_factor'])}; peak push "
                    f"{_ratio(d.get('ratio_peak_to_hydrostatic'))} x hydrostatic (check aid)"
                )
        elif key == "energy" and rec:
            lines.append(
                f"energy balance    max error {100 * rec['max_balance_error_fraction']:.3g} % "
                "of the initial potential energy"
            )
    for w in s.warnings:
        lines.append(f"warning           {w}")
    return lines


def _cmd_run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from tsunami2d import load_scene, simulate
    from tsunami2d.core.errors import NumericalInstability

    scene = load_scene(args.scene)
    out = Path(args.out) if args.out else Path("results") / (Path(args.scene).stem + ".h5")
    out.parent.mkdir(parents=True, exist_ok=True)
    bar = tqdm(
        total=1000,
        unit="‰",
        disable=args.quiet,
        dynamic_ncols=True,
        bar_format="{l_bar}{bar}| {elapsed}<{remaining} {postfix}",
    )
    t_start = time.perf_counter()
    last = [0, t_start, 0]

    def progress(p: Any) -> None:
        now = time.perf_counter()
        done = int(1000 * p.fraction)
        bar.update(max(0, done - last[0]))
        last[0] = done
        rate = (p.steps - last[2]) / max(now - last[1], 1e-9) if p.steps >= last[2] else 0.0
        last[1], last[2] = now, p.steps
        bar.set_description(f"{p.phase:8s} t = {p.time:7.2f} / {p.end_time:g} s", refresh=False)
        bar.set_postfix_str(f"{rate:,.0f} steps/s", refresh=True)

    try:
        summary = simulate(scene, out, progress=progress, threads=args.threads)
    except NumericalInstability as exc:
        bar.close()
        print(f"numerical instability: {exc}", file=sys.stderr)
        print(json.dumps(exc.report, indent=1, default=str), file=sys.stderr)
        print(f"partial results: {out} (status incomplete)", file=sys.stderr)
        return 3
    bar.update(1000 - last[0])
    bar.close()
    print(f"\n{scene.name}: results in {out}")
    print("\n".join(_summary_lines(summary, scene.units)))
    return 0


def _cmd_plot(args: argparse.Namespace) -> int:
    from tsunami2d import open_result
    from tsunami2d.analysis.plot import plot_result

    result = open_result(args.result)
    out = Path(args.out) if args.out else Path(args.result).with_suffix("")
    for p in plot_result(result, out, n_snapshots=args.snapshots):
        print(p)
    return 0


def _add_plugins(sub: Any) -> None:
    """Subcommands of other installed packages (the service's ``serve``, the client's
    ``submit``...), registered under the entry-point group ``tsunami2d.commands`` as a function
    ``register(subparsers)``; the engine itself imports neither."""
    from importlib.metadata import entry_points

    for ep in entry_points(group="tsunami2d.commands"):
        try:
            ep.load()(sub)
        except ImportError:  # an optional extra that is not installed
            continue


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``tsunami2d`` command."""
    ap = argparse.ArgumentParser(prog="tsunami2d", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    p = sub.add_parser("run", help="run a scene and write an HDF5 result")
    p.add_argument("scene")
    p.add_argument("--out", help="result file (default results/<scene>.h5)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument(
        "--threads",
        type=int,
        default=None,
        help="threads for the kernels (default: one for small models, else the idle cores; "
        "results do not depend on it)",
    )
    p.set_defaults(func=_cmd_run)
    p = sub.add_parser("plan", help="list the physics terms a scene switches on")
    p.add_argument("scene")
    p.set_defaults(func=_cmd_plan)
    p = sub.add_parser("estimate", help="zones, time step and cost of a scene, before a run")
    p.add_argument(
        "--calibrate",
        action="store_true",
        help="measure this machine's throughput first (about 10 s) and cache it",
    )
    p.add_argument("scene")
    p.set_defaults(func=_cmd_estimate)
    p = sub.add_parser("plot", help="write PNG figures of a result")
    p.add_argument("result")
    p.add_argument("--out", help="directory (default: next to the result)")
    p.add_argument("--snapshots", type=int, default=8)
    p.set_defaults(func=_cmd_plot)
    _add_plugins(sub)
    args = ap.parse_args(argv)
    try:
        return int(args.func(args))
    except ValidationError as exc:
        print(_fmt_errors(exc), file=sys.stderr)
        return 2
    except FileNotFoundError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into e.g. `head`, which closed early
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    raise SystemExit(main())
