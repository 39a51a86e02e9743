"""Tsunami2D: a discrete-element simulator of impulse tsunamis (generation, propagation,
inundation), after Beikae's Tsunami2D. Water, rock, slides and impactors are discs; topography
and structures are convex quadrilateral elements.

Public API (everything else is private)::

    load_scene(path) -> Scene          read and validate a scene JSON file
    parse_scene(dict | str) -> Scene   validate a scene given in memory
    plan(scene) -> Plan                which physics terms and recorders the scene switches on
    estimate(scene) -> Estimate        zones, time step, steps and cost, before a run
    simulate(scene, out=path, progress=cb, should_stop=cb) -> RunSummary
    open_result(path) -> Result        read a result file back into numpy arrays

Importing this package compiles nothing: the Numba kernels compile (and are cached on disk)
on first use.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from tsunami2d.core.version import __version__

__all__ = [
    "NumericalInstability",
    "Scene",
    "__version__",
    "estimate",
    "load_scene",
    "open_result",
    "parse_scene",
    "plan",
    "simulate",
]

if TYPE_CHECKING:
    from tsunami2d.core.errors import NumericalInstability
    from tsunami2d.planning.terms import Plan
    from tsunami2d.results.reader import Result
    from tsunami2d.run.cost import Estimate
    from tsunami2d.run.summary import RunSummary
    from tsunami2d.scene import Scene


def load_scene(path: Any) -> Scene:
    """Read and validate a scene JSON file (kept in the units it is written in)."""
    from tsunami2d.scene import load_scene as _load

    return _load(path)


def parse_scene(data: Any, **kwargs: Any) -> Scene:
    """Validate a scene given as a dict or JSON string; raises pydantic.ValidationError.
    Keywords: ``base_dir`` (where CSV tables are found), ``allow_files``."""
    from tsunami2d.scene import parse_scene as _parse

    return _parse(data, **kwargs)


def plan(scene: Any) -> Plan:
    """The physics plan of a scene (Scene, dict or path): each term on/off with its reason."""
    from tsunami2d.planning.terms import make_plan
    from tsunami2d.scene import parse_scene as _parse

    if isinstance(scene, str) and scene.endswith(".json"):
        scene = load_scene(scene)
    return make_plan(_parse(scene))


def estimate(scene: Any) -> Estimate:
    """Zones, time step, steps and a wall-time figure of a scene, without running it."""
    from tsunami2d.run.cost import estimate as _estimate

    if isinstance(scene, str) and scene.endswith(".json"):
        scene = load_scene(scene)
    return _estimate(scene)


def simulate(scene: Any, out: Any = None, **kwargs: Any) -> RunSummary:
    """Run an analysis; see :func:`tsunami2d.run.simulate`."""
    from tsunami2d.run.simulate import simulate as _simulate

    return _simulate(scene, out, **kwargs)


def open_result(path: Any, **kwargs: Any) -> Result:
    """Read a result file; see :func:`tsunami2d.results.reader.open_result`."""
    from tsunami2d.results.reader import open_result as _open

    return _open(path, **kwargs)


def __getattr__(name: str) -> Any:
    if name == "NumericalInstability":
        from tsunami2d.core.errors import NumericalInstability

        return NumericalInstability
    if name == "Scene":
        from tsunami2d.scene.schema import Scene

        return Scene
    raise AttributeError(name)
