"""``python -m tsunami2d_service [--host ...]``: the same as ``tsunami2d serve``."""

from __future__ import annotations

from .cli import main

if __name__ == "__main__":
    raise SystemExit(main())
