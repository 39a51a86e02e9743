"""Scene schema, validation, unit conversion and loading.

``load_scene(path)`` / ``parse_scene(dict)`` give a validated :class:`Scene` in the units it was
written in; ``to_si(scene)`` gives the SI copy the engine computes with.
"""

from __future__ import annotations

import json
import os
import typing
from typing import Any

from pydantic import BaseModel

from ..units import Dim, factor, scale_numbers
from .schema import ROLE_CODES, DiscBody, Element, Material, Scene
from .validate import check_scene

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


def parse_scene(data: dict[str, Any] | str | Scene) -> Scene:
    """Validate a scene given as a dict, a JSON string or a Scene; raise
    ``pydantic.ValidationError`` naming each bad field."""
    if isinstance(data, Scene):
        scene = data
    elif isinstance(data, str):
        scene = Scene.model_validate_json(data)
    else:
        scene = Scene.model_validate(data)
    return check_scene(scene)


def load_scene(path: str | os.PathLike[str]) -> Scene:
    """Read and validate a scene JSON file (in the units it states)."""
    with open(path, encoding="utf-8") as fh:
        return parse_scene(json.load(fh))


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
    """Return an SI copy of ``scene`` (``units="SI"``); SI scenes come back unchanged."""
    if scene.units == "SI":
        return scene
    data = _convert(scene, lambda dim: factor(dim, scene.units))
    data["units"] = "SI"
    return Scene.model_validate(data)
