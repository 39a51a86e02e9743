"""The same scene gives bitwise the same result whether the kernels were just compiled or were
loaded from the on-disk cache (a granular assembly is chaotic: a rounding difference of one ulp
grows into a different settled state, so this must hold exactly)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import pytest

SCRIPT = textwrap.dedent(
    """
    import hashlib, json, sys
    import numba
    numba.set_num_threads(1)
    import numpy as np
    import tsunami2d
    from tsunami2d.scene import parse_scene, to_si
    from tsunami2d.setup.model import build_model
    from tsunami2d.planning.terms import make_plan
    from tsunami2d.dem.stepper import Phase, Stepper
    scene = json.loads(sys.argv[1])
    si = to_si(parse_scene(scene))
    s = Stepper(build_model(si), make_plan(si), 2e-5)
    t = s.t
    s.phase = Phase(0.0, 0.7, t.zn, t.zs, False)
    s.advance(3000, stop_before_drift=True)
    state = np.concatenate([s.by_gid(a) for a in (s.x, s.y, s.vx, s.vy)])
    print(hashlib.sha256(state.tobytes()).hexdigest())
    """
)


@pytest.mark.slow
def test_fresh_compile_and_cache_agree(tmp_path) -> None:
    """Two processes on one fresh cache directory: the first compiles every kernel, the
    second loads them. Their states after 3000 steps of a settling polydisperse column
    (frictional, many collisions) must be identical to the bit."""
    w, h = 0.2, 0.3
    scene = {
        "materials": {
            "water": {"density": 1000.0, "normal_stiffness": 2e6, "friction_angle": 20.0},
            "wall": {"density": 2600.0, "normal_stiffness": 2e6, "friction_angle": 20.0},
        },
        "bodies": [
            {
                "name": "column",
                "material": "water",
                "role": "water",
                "fill": {
                    "polygon": [[0, 0], [w, 0], [w, h], [0, h]],
                    "radius": 0.01,
                    "packing": "polydisperse",
                },
            }
        ],
        "elements": [
            {
                "name": "floor",
                "material": "wall",
                "corners": [[-0.05, -0.05], [0.25, -0.05], [0.25, 0], [-0.05, 0]],
            },
            {
                "name": "left",
                "material": "wall",
                "corners": [[-0.05, 0], [0, 0], [0, 0.4], [-0.05, 0.4]],
            },
            {
                "name": "right",
                "material": "wall",
                "corners": [[w, 0], [0.25, 0], [0.25, 0.4], [w, 0.4]],
            },
        ],
        "run": {"duration": 0.1},
    }
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    runs = [
        subprocess.run(
            [sys.executable, "-c", SCRIPT, json.dumps(scene)],
            env=env, capture_output=True, text=True, check=True, timeout=600,
        ).stdout.strip()
        for _ in range(2)
    ]  # fmt: skip
    assert runs[0] == runs[1]
