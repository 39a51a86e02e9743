"""Where the compiled kernels are cached, imported by every kernel module before its kernels.

Numba's disk cache checks only the source file of each function: a kernel that calls a kernel
of another module (the step loop calls the contact laws) kept its stale machine code after the
callee changed, and gave different numbers from a fresh compile. So, unless the user chose a
cache with NUMBA_CACHE_DIR, the cache lives in a directory named after a hash of all kernel
sources and numba's version: any change of any kernel starts a clean cache.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numba

from ._threads import pin_threading_layer

# Before any kernel module defines a parallel kernel (each imports this module first).
pin_threading_layer()

KERNEL_MODULES = (
    "contacts.py",
    "integrate.py",
    "neighbors.py",
    "plan_key.py",
    "wall_loads.py",
    "_jit.py",
)


def kernel_hash() -> str:
    """Hex digest of numba's version and every kernel source: a new value means new code."""
    here = Path(__file__).resolve().parent
    h = hashlib.sha256(numba.__version__.encode())
    for name in KERNEL_MODULES:
        h.update((here / name).read_bytes())
    return h.hexdigest()


def _cache_dir() -> Path:
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "tsunami2d" / "numba" / kernel_hash()[:16]


if not os.environ.get("NUMBA_CACHE_DIR"):
    try:
        d = _cache_dir()
        d.mkdir(parents=True, exist_ok=True)
        numba.config.CACHE_DIR = str(d)  # type: ignore[attr-defined]  # set at run time
    except OSError:  # no writable home: numba's default (next to the sources) is used
        pass
