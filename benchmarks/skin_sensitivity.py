"""What the Verlet skin costs and changes: one scene run with several skins, side by side.

The skin is a numerical setting: with any skin every touching pair is listed (the lists are
rebuilt before two discs can close it), so the physics is the same. What changes is how often
the lists are rebuilt (cost) and the order in which the discs are sorted and their forces
summed (roundoff). In a violent scene, roundoff-level differences grow, so the spread of a
figure across skins shows how much of it is one realisation of a chaotic flow rather than a
property of the scene. Prints, per skin: wall time, particle-steps per second, rebuilds, and the
run-up and wall figures of the scene's recorders (SI).

    python benchmarks/skin_sensitivity.py            # the seed case, skin 0.3 / 0.6 / 1.0 x r_max
    python benchmarks/skin_sensitivity.py SCENE.json --factors 0.3 0.5

Each run is the scene with ``run.skin_factor`` set (default 0.3).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "engine"))

from tsunami2d.run.simulate import simulate  # noqa: E402
from tsunami2d.scene import Scene, load_scene, to_si  # noqa: E402
from tsunami2d.setup.model import build_model  # noqa: E402


def largest_radius(scene: Scene) -> float:
    """The largest disc radius of a scene, m (the default skin is 0.3 x this)."""
    return float(build_model(to_si(scene)).r.max())


def with_skin(scene: Scene, factor: float) -> dict[str, Any]:
    """The scene with ``run.skin_factor`` set."""
    data = scene.model_dump(by_alias=True, exclude_none=True)
    data["run"]["skin_factor"] = factor
    return data


def figures(recorders: dict[str, Any]) -> list[str]:
    """The headline figures of a run's recorders: max run-up per shore, peak force per wall."""
    out = []
    for key, rec in sorted(recorders.items()):
        if key.startswith("runup/"):
            out.append(
                f"{key}: max {rec['max_elevation']:.2f} m at {rec['time_of_max_elevation']:.2f} s"
            )
        elif key.startswith("walls/"):
            out.append(
                f"{key}: peak normal {rec['peak_normal_force']:.4g} N/m at "
                f"{rec['time_of_peak_normal_force']:.2f} s, "
                f"impulse {rec['impulse_normal']:.4g} N s/m"
            )
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scene", nargs="?", default=str(ROOT / "examples" / "reservoir_rockfall.json"))
    ap.add_argument("--factors", type=float, nargs="+", default=[0.3, 0.6, 1.0],
                    help="skins as multiples of the largest radius (0.3: the default)")  # fmt: skip
    args = ap.parse_args()
    scene = load_scene(Path(args.scene))
    rmax = largest_radius(scene)
    simulate(scene, None)  # compile (or load) the kernels before timing
    print(f"{args.scene}: largest radius {rmax:.4g} m")
    for f in args.factors:
        s = simulate(with_skin(scene, f), None)
        print(
            f"skin {f:.2f} r_max = {f * rmax:.4g} m: wall {s.wall_time:.2f} s, "
            f"{s.particle_steps_per_second / 1e6:.2f} Mps/s, "
            f"{s.rebuilds} rebuilds in {s.steps} steps"
        )
        for line in figures(s.recorders):
            print("    " + line)


if __name__ == "__main__":
    main()
