"""``tsunami2d submit | sweep | status | fetch | cancel``: the job service from the command line.

Subcommands of the engine's ``tsunami2d`` command, registered through the entry-point group
``tsunami2d.commands`` (``register``); ``python -m tsunami2d_client`` runs the same commands
without the engine's CLI. Every command takes ``--server`` (default ``$TSUNAMI2D_URL``, else
``http://127.0.0.1:8000``) and ``--api-key`` (default ``$TSUNAMI2D_API_KEY``).

Exit status: 0 done; 1 an error of the service or the connection, or a job that was dismissed
or is not finished; 2 an invalid scene or a bad argument; 3 a failed job (as ``tsunami2d run``
for a numerical instability); 130 interrupted.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # the client (and httpx) is imported when a command runs, not to register
    from ._sync import Client, Job

EXIT_ERROR, EXIT_USAGE, EXIT_FAILED, EXIT_INTERRUPTED = 1, 2, 3, 130


def register(subparsers: Any) -> None:
    """Add ``submit``, ``sweep``, ``status``, ``fetch`` and ``cancel`` to ``subparsers``."""
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument(
        "--server",
        metavar="URL",
        help="the job service (default $TSUNAMI2D_URL, else http://127.0.0.1:8000)",
    )
    common.add_argument("--api-key", metavar="KEY", help="API key (default $TSUNAMI2D_API_KEY)")

    def command(name: str, func: Any, help: str, description: str) -> argparse.ArgumentParser:
        p = subparsers.add_parser(name, parents=[common], help=help, description=description)
        p.set_defaults(func=func)
        return p

    p = command(
        "submit",
        _submit,
        "submit a scene to the job service",
        "Validate SCENE locally, submit it and print the job id (stdout); with --wait, follow "
        "it with a progress bar and print the run-up maxima and wall peaks.",
    )
    p.add_argument("scene", help="scene JSON file")
    p.add_argument("--wait", action="store_true", help="wait for the job to finish")
    p.add_argument("--timeout", type=float, help="with --wait: give up after this many seconds")
    p.add_argument("--no-progress", action="store_true", help="with --wait: no progress bar")
    p.add_argument(
        "--idempotency-key",
        metavar="KEY",
        help="submitting the same scene with the same key again returns the same job",
    )
    p.add_argument("--no-validate", action="store_true", help="skip the local validation")
    p.add_argument("--json", action="store_true", help="print the statusInfo as JSON")

    p = command(
        "sweep",
        _sweep,
        "run a parameter sweep of a scene on the job service",
        "Submit SCENE at every point of a parameter grid (the Cartesian product of the "
        "--param values) and print the sweep id (stdout); with --wait, follow it and print "
        "each point's parameters, maximum run-up and peak wall forces.",
    )
    p.add_argument("scene", help="base scene JSON file")
    p.add_argument(
        "-p",
        "--param",
        action="append",
        default=[],
        metavar="PATH=VALUES",
        help="a dotted path into the scene and its values: a comma-separated list "
        "(run.duration=10,20,30), a range START:STOP:NUM (materials.water.density="
        '950:1050:3, both ends included) or JSON ([1, 2] or {"start": 1, "stop": 2, '
        '"step": 0.5}); repeatable',
    )
    p.add_argument("--grid", type=Path, metavar="FILE", help="the grid as a JSON file")
    p.add_argument("--wait", action="store_true", help="wait for the sweep to finish")
    p.add_argument("--timeout", type=float, help="with --wait: give up after this many seconds")
    p.add_argument("--no-progress", action="store_true", help="with --wait: no progress bar")
    p.add_argument("--csv", type=Path, metavar="FILE", help="with --wait: write the table as CSV")
    p.add_argument("--plot", type=Path, metavar="FILE", help="with --wait: save the run-up plot")
    p.add_argument("--idempotency-key", metavar="KEY", help="the same key returns the same sweep")
    p.add_argument("--no-validate", action="store_true", help="skip the local validation")
    p.add_argument("--json", action="store_true", help="print the statusInfo (and table) as JSON")

    p = command(
        "status",
        _status,
        "status of a job of the service (without ID: your jobs)",
        "Print the status, progress and message of job ID, or list your jobs, newest first.",
    )
    p.add_argument("job", nargs="?", metavar="ID", help="job id (default: list your jobs)")
    p.add_argument(
        "--status",
        action="append",
        dest="states",
        choices=["accepted", "running", "successful", "failed", "dismissed"],
        help="without ID: only jobs in this state (repeatable)",
    )
    p.add_argument("--limit", type=int, default=20, help="without ID: how many (default 20)")
    p.add_argument("--json", action="store_true", help="print the statusInfo as JSON")

    p = command(
        "fetch",
        _fetch,
        "download a job's results: HDF5, CSVs and plots",
        "Write into DIR: result.h5 (the engine's file), status.json, runup.csv, "
        "wall-forces.csv and gauges.csv (those the scene recorded) and, when matplotlib and "
        "the engine are installed, the PNG plots of 'tsunami2d plot'.",
    )
    p.add_argument("job", metavar="ID", help="job id")
    p.add_argument("--out", required=True, type=Path, metavar="DIR", help="output directory")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")

    p = command(
        "cancel",
        _cancel,
        "cancel (dismiss) a job of the service",
        "A queued job never starts, a running one stops within about a second, a finished "
        "one has its results deleted.",
    )
    p.add_argument("job", metavar="ID", help="job id")


def main(argv: list[str] | None = None) -> int:
    """``python -m tsunami2d_client``: the client's commands on their own."""
    ap = argparse.ArgumentParser(prog="tsunami2d-client", description=__doc__.splitlines()[0])
    register(ap.add_subparsers(dest="command", required=True))
    args = ap.parse_args(argv)
    return int(args.func(args))


# -- the commands ----------------------------------------------------------------------------


def _guarded(command: Callable[[Client, argparse.Namespace], int]) -> Callable[..., int]:
    """Run ``command`` with a client made from ``--server``/``--api-key``; errors become a
    message on stderr and the exit status."""

    def run(args: argparse.Namespace) -> int:
        try:
            from . import Client, JobFailed, Tsunami2DError, ValidationFailed
        except ImportError as exc:
            print(
                f"error: the client needs httpx: pip install 'tsunami2d[client]' ({exc})",
                file=sys.stderr,
            )
            return EXIT_USAGE
        try:
            with Client(args.server, args.api_key) as client:
                return command(client, args)
        except ValidationFailed as exc:
            print(f"error: {exc}", file=sys.stderr)
            return EXIT_USAGE
        except JobFailed as exc:
            print(f"error: {exc}", file=sys.stderr)
            if exc.diagnosis:
                print(json.dumps(exc.diagnosis, indent=1, default=str), file=sys.stderr)
            return EXIT_FAILED
        except (Tsunami2DError, ValueError, TypeError) as exc:
            print(f"error: {exc}", file=sys.stderr)
            return EXIT_ERROR
        except KeyboardInterrupt:
            print("interrupted (a submitted job goes on running)", file=sys.stderr)
            return EXIT_INTERRUPTED

    return run


def _num(value: float, unit: str) -> str:
    return "n/a" if not math.isfinite(value) else f"{value:.4g} {unit}"


def _at(value: float) -> str:
    return "" if not math.isfinite(value) else f" at t = {value:.2f} s"


def summary_lines(job: Job) -> list[str]:
    """Run-up maxima and wall peaks of a successful job (SI, per unit width)."""
    outputs = job.outputs()
    lines = []
    if "runup" in outputs:
        for name, r in job.runup().items():
            lines.append(
                f"run-up {name:<12} max elevation {_num(r.max_elevation, 'm')}"
                f"{_at(r.time_of_max_elevation)}; max inundation "
                f"{_num(r.max_inundation, 'm')}{_at(r.time_of_max_inundation)}"
            )
    if "wall-forces" in outputs:
        for name, w in job.wall_forces().items():
            d = w.design_check
            lines.append(
                f"wall {name:<14} peak normal force {_num(w.peak_normal_force.value, 'N/m')}"
                f"{_at(w.peak_normal_force.time)}; moment there "
                f"{_num(d.moment_at_peak_normal_force, 'N*m/m')}; impulse "
                f"{_num(w.impulse_normal, 'N*s/m')}; loaded {_num(d.loaded_duration, 's')}"
            )
    return lines


def _print_info(job: Job) -> None:
    print(f"job       {job.id}")
    print(f"status    {job.status} ({job.progress} %)")
    if job.message:
        print(f"message   {job.message}")
    for label, when in (("created", job.created), ("started", job.started)):
        if when is not None:
            print(f"{label:<9} {when.isoformat(timespec='seconds')}")
    if job.finished is not None:
        print(f"finished  {job.finished.isoformat(timespec='seconds')}")
    if job.exception:
        print(f"error     {job.exception.get('title')}: {job.exception.get('detail')}")
        fix = (job.exception.get("diagnosis") or {}).get("fix")
        if fix:
            print(f"fix       {fix}")


@_guarded
def _submit(client: Client, args: argparse.Namespace) -> int:
    job = client.submit(
        args.scene,
        idempotency_key=args.idempotency_key or True,
        validate=False if args.no_validate else None,
    )
    print(job.id, flush=True)
    print(f"submitted to {client.base_url}: job {job.id} {job.status}", file=sys.stderr)
    if args.wait:
        job.wait(timeout=args.timeout, progress=not args.no_progress)
        if not args.json:
            print("\n".join(summary_lines(job)))
    if args.json:
        print(json.dumps(job.raw, indent=1))
    return 0


def parse_param(text: str) -> tuple[str, Any]:
    """``PATH=VALUES`` of ``tsunami2d sweep --param`` -> (path, list of values or range)."""
    path, sep, values = text.partition("=")
    path, values = path.strip(), values.strip()
    if not sep or not path or not values:
        raise ValueError(f"--param {text!r}: give PATH=VALUES, e.g. run.duration=10,20")
    if values[0] in "[{":
        try:
            return path, json.loads(values)
        except ValueError as exc:
            raise ValueError(f"--param {path}: not valid JSON: {exc}") from None
    parts = values.split(":")
    if len(parts) == 3:
        try:
            start, stop, num = float(parts[0]), float(parts[1]), int(parts[2])
        except ValueError:
            raise ValueError(f"--param {path}: a range is START:STOP:NUM, e.g. 1:2:5") from None
        return path, {"start": start, "stop": stop, "num": num}

    def one(v: str) -> Any:
        try:
            return json.loads(v)
        except ValueError:
            return v  # a bare word: a string (a material or packing name)

    return path, [one(v.strip()) for v in values.split(",") if v.strip()]


def sweep_lines(table: Any) -> list[str]:
    """One line per point of a sweep table: parameters, status, run-up and wall maxima."""
    lines = []
    for p in table:
        params = ", ".join(f"{k}={v}" for k, v in p.parameters.items())
        parts = [f"#{p.point:<3} {params}  {p.status}"]
        parts += [f"run-up {k} {_num(v, 'm')}" for k, v in p.max_runup.items()]
        parts += [f"wall {k} {_num(v, 'N/m')}" for k, v in p.peak_normal_force.items()]
        lines.append("; ".join(parts))
    return lines


@_guarded
def _sweep(client: Client, args: argparse.Namespace) -> int:
    grid: dict[str, Any] = {}
    if args.grid is not None:
        grid.update(json.loads(args.grid.read_text(encoding="utf-8")))
    for text in args.param:
        path, values = parse_param(text)
        grid[path] = values
    if not grid:
        print("error: give the grid with --param PATH=VALUES or --grid FILE", file=sys.stderr)
        return EXIT_USAGE
    sweep = client.sweep(
        args.scene,
        grid,
        idempotency_key=args.idempotency_key or True,
        validate=False if args.no_validate else None,
    )
    print(sweep.id, flush=True)
    points = (sweep.estimate or {}).get("points", "?")
    print(f"submitted to {client.base_url}: sweep {sweep.id} of {points} points", file=sys.stderr)
    table = None
    if args.wait:
        sweep.wait(timeout=args.timeout, progress=not args.no_progress)
        table = sweep.table()
        if not args.json:
            print("\n".join(sweep_lines(table)))
        if args.csv is not None:
            args.csv.write_text(sweep.csv(), encoding="utf-8")
            print(args.csv, file=sys.stderr)
        if args.plot is not None and "sweep-plot" in sweep.outputs():
            print(sweep.plot(args.plot), file=sys.stderr)
    if args.json:
        doc: dict[str, Any] = {"sweep": sweep.raw}
        if table is not None:
            from . import _ops

            doc["table"] = client._call(_ops.sweep_document(sweep.id))
        print(json.dumps(doc, indent=1))
    return 0


@_guarded
def _status(client: Client, args: argparse.Namespace) -> int:
    if args.job is None:
        jobs = client.jobs.list(args.states, limit=args.limit)
        if args.json:
            print(json.dumps([j.raw for j in jobs], indent=1))
        for j in [] if args.json else jobs:
            when = j.created.isoformat(timespec="seconds") if j.created else ""
            print(f"{j.id}  {j.status:<10} {j.progress:3d} %  {when}  {j.message[:60]}")
        return 0
    job = client.jobs.get(args.job)
    if args.json:
        print(json.dumps(job.raw, indent=1))
    else:
        _print_info(job)
    return 0


@_guarded
def _fetch(client: Client, args: argparse.Namespace) -> int:
    job = client.jobs.get(args.job)
    if not job.done:
        message = f"error: job {job.id} is {job.status} ({job.progress} %): no results yet"
        print(message, file=sys.stderr)
        return EXIT_ERROR
    if job.status == "dismissed":
        print(f"error: job {job.id} was dismissed: its results were deleted", file=sys.stderr)
        return EXIT_ERROR
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    (out / "status.json").write_text(json.dumps(job.raw, indent=1), encoding="utf-8")
    print(out / "status.json")
    h5 = job.download(out / "result.h5")  # a failed job: its partial file, for diagnosis
    print(h5)
    if job.status == "failed":
        _print_info(job)
        return EXIT_FAILED
    outputs = job.outputs()
    for name in ("runup", "wall-forces", "gauges"):
        if name in outputs:
            path = out / f"{name}.csv"
            path.write_text(job.csv(name), encoding="utf-8")
            print(path)
    if not args.no_plots:
        for path in _plots(h5, out):
            print(path)
    return 0


def _plots(h5: Path, out: Path) -> list[Path]:
    try:
        import matplotlib  # noqa: F401

        from tsunami2d import open_result
        from tsunami2d.analysis.plot import plot_result
    except ImportError as exc:
        print(f"plots skipped: they need matplotlib and the engine ({exc})", file=sys.stderr)
        return []
    return list(plot_result(open_result(h5), out))


@_guarded
def _cancel(client: Client, args: argparse.Namespace) -> int:
    job = client.jobs.cancel(args.job)
    print(f"job {job.id} {job.status}")
    return 0
