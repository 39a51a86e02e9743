"""A scene given to ``submit``: a scene model, a dict or a path to a JSON file, as the JSON
object to send, validated locally with the engine's schema when the engine is installed.

The engine's schema (``tsunami2d.scene``) is pure pydantic: importing it pulls numpy and
pydantic (about 0.25 s, once per process) but never numba or the kernels. It is imported only
when a scene is validated.
"""

from __future__ import annotations

import json
import os
import warnings
from typing import Any

from .errors import Tsunami2DError, ValidationFailed, ValidationSkipped

INVALID_SCENE = "/problems/invalid-scene"
_warned = False


def load(scene: Any) -> dict[str, Any]:
    """The scene as a JSON object: a pydantic model is dumped (by alias, JSON mode), a path
    (``str`` or ``os.PathLike``) is read, a dict is taken as it is."""
    if isinstance(scene, dict):
        return scene
    if hasattr(scene, "model_dump"):  # a tsunami2d.Scene (or any pydantic model)
        return dict(scene.model_dump(mode="json", by_alias=True))
    if isinstance(scene, (str, os.PathLike)):
        try:
            with open(scene, encoding="utf-8") as fh:
                data = json.load(fh)
        except OSError as exc:
            raise Tsunami2DError(f"cannot read the scene file {os.fspath(scene)!r}: {exc}") from exc
        except ValueError as exc:
            raise Tsunami2DError(f"{os.fspath(scene)!r} is not valid JSON: {exc}") from exc
        if not isinstance(data, dict):
            raise Tsunami2DError(f"{os.fspath(scene)!r} holds no JSON object (a scene)")
        return _inline_tables(data, os.path.dirname(os.path.abspath(scene)))
    raise TypeError(f"a scene is a tsunami2d.Scene, a dict or a path, not {type(scene).__name__}")


def _inline_tables(data: dict[str, Any], base_dir: str) -> dict[str, Any]:
    """Histories a scene file names as CSV (relative to the file) are sent inline as
    ``table``: the service never reads files named in a request."""
    import csv

    for d in data.get("disturbances") or []:
        if not isinstance(d, dict) or not isinstance(d.get("csv"), str):
            continue
        path = os.path.join(base_dir, d["csv"])
        try:
            with open(path, encoding="utf-8", newline="") as fh:
                rows = []
                for row in csv.reader(fh):
                    try:
                        rows.append([float(v) for v in row])
                    except ValueError:
                        continue  # a header or comment line
        except OSError as exc:
            raise Tsunami2DError(f"cannot read the history {path!r}: {exc}") from exc
        d["table"] = rows
        del d["csv"]
    return data


def _invalid(errors: list[dict[str, Any]], detail: str) -> ValidationFailed:
    problem = {
        "type": INVALID_SCENE,
        "title": "Invalid scene",
        "status": 422,
        "detail": detail,
        "errors": errors,
    }
    return ValidationFailed(422, problem, None, local=True)


def validate(data: dict[str, Any], required: bool) -> bool:
    """Check ``data`` with the engine's scene schema; raise :class:`ValidationFailed` (with the
    locations the service would report, ``("inputs", "scene", ...)``) if it is invalid.

    Returns False, having warned once with :class:`ValidationSkipped`, when the engine is not
    installed (``required``: raise instead)."""
    global _warned
    try:
        from pydantic import ValidationError

        from tsunami2d.scene import parse_scene
    except ImportError as exc:
        if required:
            raise Tsunami2DError(
                "validate=True needs the engine package 'tsunami2d' for its scene schema"
            ) from exc
        if not _warned:
            _warned = True
            warnings.warn(
                "the engine package 'tsunami2d' is not importable: scenes are sent without "
                "local validation (the service validates them and answers 422 if invalid)",
                ValidationSkipped,
                stacklevel=4,
            )
        return False
    try:
        parse_scene(data)
    except ValidationError as exc:
        errors = [
            {"loc": ["inputs", "scene", *e["loc"]], "msg": e["msg"], "type": e["type"]}
            for e in exc.errors()
        ]
        raise _invalid(errors, f"{len(errors)} problem(s), found before sending") from None
    return True


def encode(body: dict[str, Any]) -> bytes:
    """The request body as JSON; NaN and infinities (which the service refuses) are an error."""
    try:
        return json.dumps(body, allow_nan=False, separators=(",", ":")).encode()
    except ValueError as exc:
        error = {"loc": ["inputs", "scene"], "msg": str(exc), "type": "value_error"}
        detail = "the scene holds NaN or infinity, which JSON cannot carry"
        raise _invalid([error], detail) from None
    except TypeError as exc:
        raise Tsunami2DError(f"the scene is not JSON-serialisable: {exc}") from None
