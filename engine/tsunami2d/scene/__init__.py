"""Scene schema, validation, unit conversion and loading.

``load_scene(path)`` / ``parse_scene(dict)`` give a validated :class:`Scene` in the units it was
written in; ``to_si(scene)`` gives the SI copy the engine computes with.
"""

from __future__ import annotations

import json
import os
import typing
from typing import Any

import numpy as np
from pydantic import BaseModel, ValidationError
from pydantic_core import InitErrorDetails, PydanticCustomError

from tsunami2d.core.errors import SceneFileError
from tsunami2d.core.units import Dim, factor, scale_numbers
from tsunami2d.scene.schema import ROLE_CODES, DiscBody, Element, Material, Scene, check_history
from tsunami2d.scene.validate import check_scene

__all__ = [
    "ROLE_CODES",
    "DiscBody",
    "Element",
    "Material",
    "Scene",
    "check_scene",
    "load_scene",
    "parse_scene",
    "to_si",
]


def parse_scene(
    data: dict[str, Any] | str | Scene,
    *,
    base_dir: str | os.PathLike[str] | None = None,
    allow_files: bool = True,
) -> Scene:
    """Validate a scene given as a dict, a JSON string or a Scene; raise
    ``pydantic.ValidationError`` naming each bad field. Motion tables given as ``csv`` are read
    (relative to ``base_dir``, default the working directory) and stored inline, so the scene
    is self-contained; ``allow_files=False`` refuses them (for scenes from the network)."""
    try:
        if isinstance(data, Scene):
            scene = data
        elif isinstance(data, str):
            scene = Scene.model_validate_json(data)
        else:
            scene = Scene.model_validate(data)
    except ValidationError as exc:
        raise _reworded(exc) from None
    _load_tables(scene, base_dir, allow_files)
    return check_scene(scene)


def load_scene(path: str | os.PathLike[str]) -> Scene:
    """Read and validate a scene JSON file (in the units it states); CSV tables it names are
    found relative to the file. A file that is not JSON (empty, YAML, a trailing comma) raises
    :class:`tsunami2d.core.errors.SceneFileError` naming the file, line and column; a missing
    one, ``FileNotFoundError``."""
    with open(path, encoding="utf-8") as fh:
        try:
            text = fh.read()
        except UnicodeDecodeError:
            raise SceneFileError(f"{os.fspath(path)}: not a text file (UTF-8 JSON)") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise SceneFileError(_json_problem(os.fspath(path), text, exc)) from None
    return parse_scene(data, base_dir=os.path.dirname(os.path.abspath(path)))


def _json_problem(path: str, text: str, exc: json.JSONDecodeError) -> str:
    """One line: the file, line and column of a JSON syntax error, and the likely cause."""
    if not text.strip():
        return f"{path}: the file is empty; a scene is a JSON object (see examples/)"
    msg = f"{path}:{exc.lineno}:{exc.colno}: not valid JSON: {exc.msg}"
    before = text[: exc.pos].rstrip()
    if not text.lstrip().startswith(("{", "[")):
        # YAML and other formats fail at their first character: say what is expected.
        return f"{msg} (a scene is a JSON object; YAML and other formats are not read)"
    if before.endswith(",") and text[exc.pos : exc.pos + 1] in ("}", "]"):
        return f"{msg} (a trailing comma before it: JSON allows none)"
    return msg


def _is_union_tag(part: str | int) -> bool:
    # pydantic locates an error inside `Literal["auto"] | float` under a member tag such as
    # "constrained-float" or "literal['auto']": never a field name (those are identifiers).
    return isinstance(part, str) and (not part.isidentifier() or part in ("float", "int"))


def _reworded(exc: ValidationError) -> ValidationError:
    """``exc`` with pydantic's "Input should be a finite number" (the schema's allow_inf_nan
    rule) said as "must be a finite number (got nan)" at the field's own location, and the
    other members' complaints of a union the number was meant for dropped; ``exc`` itself when
    it has no such error."""
    errors = exc.errors()
    if not any(e["type"] == "finite_number" for e in errors):
        return exc
    unions = {
        tuple(e["loc"][:-1])
        for e in errors
        if e["type"] == "finite_number" and e["loc"] and _is_union_tag(e["loc"][-1])
    }
    out: list[InitErrorDetails] = []
    for e in errors:
        loc = tuple(e["loc"])
        if loc and _is_union_tag(loc[-1]) and loc[:-1] in unions:
            if e["type"] != "finite_number":
                continue
            loc = loc[:-1]
        if e["type"] == "finite_number":
            err = PydanticCustomError(
                "finite_number", "must be a finite number (got {value})", {"value": e["input"]}
            )
        else:
            # Kept as they were: same type, message, location and input.
            err = PydanticCustomError(e["type"], e["msg"].replace("{", "{{").replace("}", "}}"))
        out.append(InitErrorDetails(type=err, loc=loc, input=e["input"]))
    return ValidationError.from_exception_data(exc.title, out)


def _load_tables(scene: Scene, base_dir: Any, allow_files: bool) -> None:
    errors: list[InitErrorDetails] = []
    for i, d in enumerate(scene.disturbances):
        csv = getattr(d, "csv", None)
        if csv is None:
            continue
        loc: tuple[str | int, ...] = ("disturbances", i, "csv")
        if not allow_files:
            msg = "files cannot be read here; give the history inline as 'table'"
            errors.append(_error(loc, msg, csv))
            continue
        path = csv if base_dir is None or os.path.isabs(csv) else os.path.join(base_dir, csv)
        try:
            rows = np.atleast_2d(np.genfromtxt(path, delimiter=",", comments="#"))
            rows = rows[np.all(np.isfinite(rows), axis=1)]  # drops a header line
            if rows.ndim != 2 or rows.shape[1] != 3:
                raise ValueError(f"{csv}: needs 3 columns t, x, y")
            table = [(float(a), float(b), float(c)) for a, b, c in rows]
            check_history(table)
        except (OSError, ValueError) as exc:
            errors.append(_error(loc, f"cannot use {csv!r}: {exc}", csv))
            continue
        d.table = table  # type: ignore[union-attr]
        d.csv = None  # type: ignore[union-attr]
    if errors:
        raise ValidationError.from_exception_data("Scene", errors)


def _error(loc: tuple[str | int, ...], msg: str, value: Any) -> InitErrorDetails:
    return InitErrorDetails(type=PydanticCustomError("scene_check", msg), loc=loc, input=value)


def _dim_of(annotation_metadata: list[Any]) -> Dim | None:
    for m in annotation_metadata:
        if isinstance(m, Dim):
            return m
    return None


def _convert(model: BaseModel, f_of: typing.Callable[[str], float]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name, info in type(model).model_fields.items():
        value = getattr(model, name)
        dim = _dim_of(info.metadata)
        key = info.alias or name
        if dim is not None:
            if dim.name == "angle" or value is None:
                out[key] = value
            else:
                out[key] = scale_numbers(value, f_of(dim.name))
        else:
            out[key] = _convert_value(value, f_of)
    return out


def _convert_value(value: Any, f_of: typing.Callable[[str], float]) -> Any:
    if isinstance(value, BaseModel):
        return _convert(value, f_of)
    if isinstance(value, list):
        return [_convert_value(v, f_of) for v in value]
    if isinstance(value, tuple):
        return tuple(_convert_value(v, f_of) for v in value)
    if isinstance(value, dict):
        return {k: _convert_value(v, f_of) for k, v in value.items()}
    return value


def to_si(scene: Scene) -> Scene:
    """Return an SI copy of ``scene`` (``units="SI"``) with its accuracy preset applied
    (:mod:`tsunami2d.scene.presets`); SI scenes without a preset come back unchanged."""
    from tsunami2d.core.units import STANDARD_GRAVITY
    from tsunami2d.scene.presets import apply_preset

    if scene.units == "SI" and scene.run.accuracy is None:
        return scene
    data = _convert(scene, lambda dim: factor(dim, scene.units))
    data["units"] = "SI"
    if "safety_factor" not in scene.run.model_fields_set:
        data["run"]["safety_factor"] = None  # the preset's, or the default back on validation
    gravity = data["run"].get("gravity") or STANDARD_GRAVITY["SI"]
    apply_preset(data, gravity)
    if data["run"]["safety_factor"] is None:
        del data["run"]["safety_factor"]
    # History tables mix dimensions by column: time stays, x and y take the quantity's unit.
    for d in data["disturbances"]:
        dim = {"motion": d.get("quantity"), "base_acceleration": "acceleration"}.get(d["kind"])
        if dim is not None and d.get("table") is not None:
            dim = "length" if dim == "displacement" else dim
            f = factor(dim, scene.units)
            d["table"] = [(t, x * f, y * f) for t, x, y in d["table"]]
    return Scene.model_validate(data)
