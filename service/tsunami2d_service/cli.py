"""``tsunami2d serve``: the job service under uvicorn (a subcommand of the engine's CLI,
registered through the ``tsunami2d.commands`` entry point)."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path
from typing import Any


def register(subparsers: Any) -> None:
    """Add ``serve`` to the ``tsunami2d`` command's subparsers."""
    p = subparsers.add_parser(
        "serve",
        help="run the job service (OGC API - Processes) under uvicorn",
        description="Serve the Tsunami2D job service. Options override the TSUNAMI2D_* "
        "environment variables (docs/service.md lists them all).",
    )
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=8000, help="port (default 8000)")
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        help="simulation worker processes (default TSUNAMI2D_WORKERS or 1)",
    )
    p.add_argument(
        "--data-dir",
        type=Path,
        default=None,
        help="job table and results (default TSUNAMI2D_DATA_DIR or ./tsunami2d-data)",
    )
    p.add_argument(
        "--log-level", default="info", choices=["critical", "error", "warning", "info", "debug"]
    )
    p.set_defaults(func=serve)


def serve(args: argparse.Namespace) -> int:
    import uvicorn
    from pydantic import ValidationError

    from .app import create_app
    from .server import uvicorn_config
    from .settings import Settings

    overrides: dict[str, Any] = {}
    if args.workers is not None:
        overrides["workers"] = args.workers
    if args.data_dir is not None:
        overrides["data_dir"] = args.data_dir
    try:
        settings = Settings(**overrides)
    except ValidationError as exc:  # a clear refusal, not a traceback
        problems = "; ".join(
            f"{'.'.join(str(p) for p in e['loc']) or 'settings'}: {e['msg']}" for e in exc.errors()
        )
        print(f"tsunami2d serve: invalid settings: {problems}", file=sys.stderr)
        return 2
    logging.basicConfig(
        level=args.log_level.upper(), format="%(asctime)s %(levelname)s %(name)s: %(message)s"
    )
    config = uvicorn_config(
        create_app(settings), settings, host=args.host, port=args.port, log_level=args.log_level
    )
    uvicorn.Server(config).run()
    return 0


def main(argv: list[str] | None = None) -> int:
    """``python -m tsunami2d_service``: the same as ``tsunami2d serve``."""
    ap = argparse.ArgumentParser(prog="tsunami2d-service")
    sub = ap.add_subparsers(dest="command")
    register(sub)
    args = ap.parse_args(["serve", *(argv if argv is not None else sys.argv[1:])])
    return int(args.func(args))
