"""Tsunami2D job service: OGC API - Processes 1.0 (Part 1: Core) around the engine.

One process, ``tsunami2d``: POST a scene, poll its job, fetch run-up, wall forces, gauges,
energy, the plan and the HDF5 file. A durable SQLite table (WAL) is the queue and the truth;
runs go to worker processes behind a small ``concurrent.futures.Executor``-like interface.

Dependencies point one way: this package imports the engine, never the other way round.
Start it with ``tsunami2d serve`` or :func:`tsunami2d_service.app.create_app`.
"""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["__version__"]
