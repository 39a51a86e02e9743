"""The engine against LAMMPS on the same bed, when LAMMPS (``lmp``) is installed.

A 40 x 10 settled tile, tiled to 1200 discs (the seams of the tiling included), 2000 steps of
the gran/hooke/history physics in both codes (benchmarks/vs_lammps.py sets both up), at rest
and sheared by a sideways body acceleration of 0.3 g. Kinetic energy and floor force agree to
the benchmark's tolerances, 1e-6 frictionless and 1e-5 frictional (measured on 1e4 discs:
1e-13..3e-9; the margin is for chaotic growth of the ulp-level differences of two summation
orders, see vs_lammps.TOL).
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))

import vs_lammps as vl  # noqa: E402  (benchmarks/ is not a package)

pytestmark = pytest.mark.skipif(
    shutil.which("lmp") is None or shutil.which("mpirun") is None,
    reason="LAMMPS not installed (apt-get install -y lammps)",
)


@pytest.fixture(scope="module")
def bed() -> vl.Bed:
    return vl.tiled(vl.settle(vl.hex_tile(40, 10), steps=16000), 1200)


@pytest.mark.parametrize("lateral", [0.0, vl.LATERAL], ids=["rest", "sheared"])
@pytest.mark.parametrize("frictional", [False, True], ids=["frictionless", "frictional"])
def test_engine_matches_lammps(
    bed: vl.Bed, tmp_path: Path, frictional: bool, lateral: float
) -> None:
    c = vl.cross_check(bed, 2000, tmp_path, frictional, lateral)
    for key in ("ke", "floor_fy"):
        eng, lam, rel = c[key]
        assert rel <= vl.TOL[frictional], f"{key}: engine {eng!r}, LAMMPS {lam!r}"
    # The sheared bed moves: its KE is above 1e-4 of weight x diameter (measured 8e-4 with
    # friction, more without), the bed at rest stays below 1e-6 of it.
    if lateral:
        assert c["ke"][1] > 1e-4 * c["floor_fy"][1] * vl.D_MAX
