"""Tsunami2D against LAMMPS (GRANULAR) on identical work: a settled bed of discs in a box.

What it does, in one run (documented in docs/performance.md):

1. The bed. A tile of 200 x 50 discs (diameters uniform in [0.96, 1.0], seeded; hexagonal
   start) is settled under gravity in a box with a floor and two side walls by the engine
   (frictionless, Cundall local damping), cached on disk, then tiled side by side to 1e4, 1e5
   and 1e6 discs. Both codes read this same state: positions, radii, zero velocities, no
   tangential history.
2. The physics. LJ units. pair_style gran/hooke/history kn = 2e5, kt = 2/7 kn, gamma_n = 50,
   gamma_t = 1/2 gamma_n, xmu = 0.5, dampflag 1, limit_damping; fix wall/gran with the same law
   for the floor (y = 0) and the sides (x = 0, x = W); fix nve/sphere disc (I = m r^2 / 2); fix
   enforce2d; gravity 1 in -y; timestep 1e-4; neighbor 0.1 bin. LAMMPS gives a 2d
   atom_style-sphere particle the mass of a sphere, m = rho 4/3 pi r^3 (rho = 1), and so does
   the engine here. The engine runs its own kernels with the dashpot of LAMMPS (c = m_eff gamma,
   ``mass_dashpot``); its normal force is clipped at zero, which is what ``limit_damping`` does
   in LAMMPS (without it LAMMPS lets a dashpot pull). The frictionless variant is xmu = 0: in
   LAMMPS pair gran/hooke and wall/gran hooke (no history), in the engine no shear springs and
   no rotation (the physics plan's saving).
3. The cross-check: after N = 2000 steps from the same state, the kinetic energy (translation
   plus rotation, at the full step) and the total floor force must agree to 1e-6 relative on
   the frictionless bed and 1e-5 with friction (measured: 1e-13..3e-9, see TOL). Two states:
   the bed at rest, and the bed set shearing against the right wall by a sideways body
   acceleration of 0.3 g from t = 0 (contacts load, open, close and slip). Timing runs only if
   all four pass.
4. Timing: per size and core count, 5 repeats alternating the codes and the plans (frictional,
   frictionless), each at least 5 s of loop time (JIT compile and LAMMPS setup excluded; the
   engine's compile/cache load is reported apart), NUMBA_NUM_THREADS=k against mpirun -np k.
   Reported: particle-steps/s (median, min), ns per contact, contacts per disc, the ratios
   engine / LAMMPS and frictionless / frictional of each pair of runs; the memory bandwidth
   (a short triad) and the engine's compulsory bytes per particle-step.

    python benchmarks/vs_lammps.py                       # all sizes, 1 and 2 cores
    python benchmarks/vs_lammps.py --sizes 10000 --cores 1 --repeats 1 --min-time 1  # quick
    python benchmarks/vs_lammps.py --check-only          # the physics cross-check alone

It installs nothing: without ``lmp`` on PATH it says how to get LAMMPS and exits (code 0).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "engine"))

# The timed engine worker gets the OpenMP wait policy asked for (default ACTIVE: threads spin
# between parallel regions, the fastest on an idle machine); this parent only waits for it, and
# with ACTIVE its own idle OpenMP threads (from the cross-check) would spin on a core the
# worker needs: measured, 2-thread runs then came out slower than 1-thread ones. Only when run
# as the script: a benchmark importing this module times its own parallel regions, and with
# PASSIVE a region starts in 34-80 us instead of 1.5 us.
WORKER_OMP_WAIT = os.environ.get("OMP_WAIT_POLICY", "ACTIVE")
if __name__ == "__main__" and "--engine-worker" not in sys.argv:
    os.environ["OMP_WAIT_POLICY"] = "PASSIVE"

if TYPE_CHECKING:
    from tsunami2d.dem.stepper import Stepper

# -- the shared physics (LJ units) -------------------------------------------------------------
KN = 2.0e5  # normal spring, force/distance
KT = KN * 2.0 / 7.0  # LAMMPS's default for Kt = NULL
GAMMA_N = 50.0  # normal dashpot rate, 1/time: c = m_eff gamma_n
GAMMA_T = 0.5 * GAMMA_N  # LAMMPS's default for gamma_t = NULL
XMU = 0.5  # Coulomb cap |Fs| <= xmu |Fn|
DT = 1.0e-4
SKIN = 0.1
GRAVITY = 1.0
DENSITY = 1.0
D_MIN, D_MAX = 0.96, 1.0
TILE = (200, 50)  # columns, rows of the settled tile (1e4 discs)
# Relative tolerance of the cross-check, frictionless / frictional. Measured at 2000 steps on
# 1e4 discs: 1e-13..6e-11 frictionless, 1e-12..3e-9 frictional. The codes sum forces in a
# different order; the ulp-level differences grow chaotically (~e-fold per 250 steps once the
# bed moves: 3e-7 / 9e-5 by 5000 steps of the sheared bed), hence a check at 2000 steps.
TOL = {False: 1e-6, True: 1e-5}
LATERAL = 0.3  # sideways body acceleration of the sheared variant, in units of g
CACHE = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "tsunami2d" / "bench"

LAMMPS_HELP = (
    "LAMMPS not found (no `lmp` on PATH). On Debian/Ubuntu: apt-get install -y lammps "
    "(package 20220106, binary lmp, with mpirun from OpenMPI). Skipping the comparison."
)


@dataclass
class Bed:
    """Discs of a bed (positions and radii, LJ lengths) in the box [0, width] x [0, height]."""

    x: np.ndarray
    y: np.ndarray
    r: np.ndarray
    width: float
    height: float

    @property
    def n(self) -> int:
        return int(self.x.size)


def disc_mass(r: np.ndarray) -> np.ndarray:
    """Mass LAMMPS gives a 2d atom_style sphere particle read from a data file: density x the
    volume of the sphere, evaluated in LAMMPS's order (4 pi / 3) r r r so both codes hold the
    same doubles."""
    return DENSITY * (4.0 * math.pi / 3.0 * r * r * r)


# -- the engine side -----------------------------------------------------------------------------
def _plan(frictional: bool, walls: bool) -> object:
    from tsunami2d.planning.terms import Plan, Term

    why = "vs_lammps benchmark"
    flags = {
        "disc_disc_shear": frictional,
        "disc_element_shear": frictional,
        "rotation": frictional,
        "record_walls": walls,
        "record_energy": False,
        "local_damping": True,
    }
    return Plan(tuple(Term(k, v, why) for k, v in flags.items()))


def _tables(frictional: bool, zn: float, zs: float) -> object:
    from tsunami2d.dem.system import PairTables

    one = np.ones((1, 1))
    return PairTables(
        one * KN,
        one * KT,
        one * (XMU if frictional else 0.0),
        one * 0.0,
        one * zn,
        one * zs,
        np.zeros((1, 1), np.int64),
        np.zeros((1, 1, 8)),
        np.zeros((1, 1, 8)),
    )


def make_stepper(bed: Bed, frictional: bool, walls: bool = True, settle: bool = False) -> Stepper:
    """An engine Stepper on ``bed``: one material for discs and walls; the dashpot tables hold
    gamma_n, gamma_t (for :func:`advance`, which runs them as m_eff gamma), or, with ``settle``,
    damping ratios 0.1 for the engine's own law."""
    from tsunami2d.dem.stepper import Phase, Stepper
    from tsunami2d.dem.system import Model

    n = bed.n
    w, h, t = bed.width, bed.height, 2.0
    mass = disc_mass(bed.r)
    corners = np.array(
        [
            [[-t, -t], [w + t, -t], [w + t, 0.0], [-t, 0.0]],  # floor, element 0
            [[-t, 0.0], [0.0, 0.0], [0.0, 2 * h], [-t, 2 * h]],
            [[w, 0.0], [w + t, 0.0], [w + t, 2 * h], [w, 2 * h]],
        ]
    )
    zn, zs = (0.1, 0.1) if settle else (GAMMA_N, GAMMA_T)
    model = Model(
        x=bed.x.copy(),
        y=bed.y.copy(),
        r=bed.r.copy(),
        mass=mass,
        inertia=0.5 * mass * bed.r**2,  # fix nve/sphere disc
        mat=np.zeros(n, np.int32),
        body=np.zeros(n, np.int32),
        role=np.zeros(n, np.int8),
        held=np.zeros(n, bool),
        corners=corners,
        emat=np.zeros(3, np.int32),
        element_names=["floor", "left", "right"],
        body_names=["bed"],
        material_names=["disc"],
        tables=_tables(frictional, zn, zs),
        gravity=GRAVITY,
        thickness=1.0,
    )
    # The settle damps with ratios of critical (zeta 0.1); the compared runs use LAMMPS's rates.
    plan = _plan(frictional, walls)
    s = Stepper(model, plan, DT, skin=SKIN, mass_dashpot=not settle)  # type: ignore[arg-type]
    s.phase = Phase(0.0, 0.0, s.t.zn, s.t.zs, True)
    return s


def advance(s: Stepper, nsteps: int, stop_before_drift: bool = False) -> None:
    """Stepper.advance; the stepper was built with the LAMMPS dashpot (``mass_dashpot``)."""
    s.advance(nsteps, stop_before_drift)


def start(s: Stepper) -> None:
    """Start a run from rest as LAMMPS does: forces at t = 0 (velocities zero: no dashpot, no
    shear increment), the first half kick v(1/2) = dt/2 F(0)/m, the drift pending, and
    vxp = v(-1/2) = -v(1/2), so that the mean velocity at t = 0 is zero. (From rest only: with
    v(0) != 0 LAMMPS's setup force zeroes every capped tangential force, its shear history
    being still zero, a convention the engine's first half kick does not share.)"""
    dt = s.dt
    s.dt = 0.5 * dt
    try:
        advance(s, 1, stop_before_drift=True)
    finally:
        s.dt = dt
    s.vxp[:] = -s.vx
    s.vyp[:] = -s.vy
    s.omp[:] = -s.om


def observables(s: Stepper) -> dict[str, float]:
    """After ``advance(..., stop_before_drift=True)``: kinetic energy at the full step (LAMMPS's
    v(n) = (v(n-1/2) + v(n+1/2)) / 2 of the leapfrog), translation plus rotation, and the
    vertical force of the floor on the discs."""
    m = 1.0 / s.inv_m
    vx = 0.5 * (s.vx + s.vxp)
    vy = 0.5 * (s.vy + s.vyp)
    om = 0.5 * (s.om + s.omp)
    ke_t = 0.5 * float(np.sum(m * (vx * vx + vy * vy)))
    ke_r = 0.5 * float(np.sum(om * om / s.inv_i)) if s.rotate else 0.0
    floor = s.cand.elem == 0
    return {"ke": ke_t + ke_r, "ke_rot": ke_r, "floor_fy": float(np.sum(s.efy[floor]))}


def contacts(s: Stepper) -> tuple[int, int]:
    """Touching disc-disc pairs and disc-wall contacts in the current state."""
    i = np.repeat(np.arange(s.n), np.diff(s.pairs.row_start))
    j = s.pairs.pair_j.astype(np.int64)
    d2 = (s.x[j] - s.x[i]) ** 2 + (s.y[j] - s.y[i]) ** 2
    pairs = int(np.count_nonzero(d2 < (s.r[i] + s.r[j]) ** 2))
    from tsunami2d.dem import contacts as c

    ci = np.repeat(np.arange(s.n), np.diff(s.cand.start))
    gap, _, _ = c.element_gaps(s.x, s.y, s.r, ci, s.cand.elem.astype(np.int64), s.corners)
    return pairs, int(np.count_nonzero(gap < 0.0))


def engine_run(bed: Bed, frictional: bool, nsteps: int, lateral: float = 0.0) -> dict[str, float]:
    """The cross-check run of the engine: N steps from rest, with a body acceleration
    ``lateral`` along +x besides gravity (through the stepper's base-frame body force)."""
    s = make_stepper(bed, frictional)
    if lateral:
        s.set_base_shaking(np.array([[0.0, -lateral, 0.0], [1e300, -lateral, 0.0]]))
        s.kinematics_on = True
    start(s)
    advance(s, nsteps, stop_before_drift=True)
    return observables(s)


def bytes_per_particle_step(s: Stepper) -> float:
    """Compulsory memory traffic of one step, bytes per disc: every array a kernel of the step
    reads or writes, streamed once per kernel that touches it (the j-side reads of the pair
    loop assumed to hit cache, the discs being sorted by cell). A lower bound."""
    n = s.n
    npair = s.pairs.pair_j.size
    ncand = s.cand.elem.size
    f8 = 8
    fric = s.frictional
    b = 0.0
    # The fused pass (integrate.scan_step), per disc: x, y, vx, vy read and written; r, inv_m,
    # x_ref, y_ref, mat, row_start, estart, free read; the disc's row of tsum read and cleared
    # (the partners' scatter into it assumed to hit cache; 3 columns when discs turn, else 2);
    # rotating: om, th read and written, inv_i read.
    b += n * (2 * 4 * f8 + 4 * f8 + 4 + 8 + 8 + 1 + 2 * s.scratch[1].shape[1] * f8)
    b += n * ((2 * 2 * f8 + f8) if fric else 0)
    # Per listed pair: pair_j read; hist read and written when frictional; the dashpots cn
    # (and cs when frictional) read when damped (contacts.pair_dashpots).
    b += npair * (4 + (2 * f8 if fric else 0)) + sum(a.size for a in s.pair_damp) * f8
    # Per element candidate (evaluated in the scan): eelem read, ehist read and written when
    # frictional, efx..eqy written when stored.
    b += ncand * (4 + (2 * f8 if fric else 0) + 4 * f8 * s.store_element_forces)
    return b / n


# -- the bed ---------------------------------------------------------------------------------------
def hex_tile(cols: int, rows: int, seed: int = 2024) -> Bed:
    """Hexagonal start at spacing D_MAX (no overlaps), diameters uniform in [D_MIN, D_MAX]."""
    rng = np.random.default_rng(seed)
    k, i = np.divmod(np.arange(cols * rows), cols)
    x = 0.5 * D_MAX + i * D_MAX + 0.5 * D_MAX * (k % 2)
    y = 0.5 * D_MAX + k * D_MAX * math.sqrt(3.0) / 2.0
    r = 0.5 * rng.uniform(D_MIN, D_MAX, x.size)
    return Bed(x.astype(float), y, r, (cols + 0.5) * D_MAX, float(y.max() + D_MAX))


def settle(bed: Bed, steps: int = 40000, dt: float = 5e-4) -> Bed:
    """Settle ``bed`` under gravity, frictionless, with the engine's own law (dashpot ratio
    0.1) and Cundall local damping 0.5, then come to rest (velocities dropped). Settling is
    limited by gravity (g = 1 against kn = 2e5), hence the larger step (dt_crit ~ 1.5e-3). On the
    200 x 50 tile the floor then carries the weight to 1e-3 and KE / (m g d N) ~ 1e-6. A
    frictionless equilibrium is also one with friction (the shear springs start unloaded and
    nothing loads them)."""
    from tsunami2d.dem.stepper import Phase

    s = make_stepper(bed, frictional=False, walls=False, settle=True)
    s.dt = dt
    s.phase = Phase(0.0, 0.5, s.t.zn, s.t.zs, True)
    s.advance(steps)
    x, y, r = s.by_gid(s.x), s.by_gid(s.y), s.by_gid(s.r)
    return Bed(x, y, r, bed.width, float(y.max() + D_MAX))


def tile_path(cols: int, rows: int) -> Path:
    return CACHE / f"bed_{cols}x{rows}.npz"


def settled_tile(cols: int = TILE[0], rows: int = TILE[1], quiet: bool = False) -> Bed:
    """The settled tile, from the cache or made now (deterministic: seeded, bitwise
    reproducible engine)."""
    p = tile_path(cols, rows)
    if p.exists():
        z = np.load(p)
        return Bed(z["x"], z["y"], z["r"], float(z["width"]), float(z["height"]))
    t0 = time.perf_counter()
    bed = settle(hex_tile(cols, rows))
    p.parent.mkdir(parents=True, exist_ok=True)
    np.savez(p, x=bed.x, y=bed.y, r=bed.r, width=bed.width, height=bed.height)
    if not quiet:
        print(f"settled a {cols}x{rows} tile in {time.perf_counter() - t0:.0f} s -> {p}")
    return bed


def tiled(tile: Bed, n: int) -> Bed:
    """Copies of ``tile`` side by side (one box, its walls only at the two ends) until the bed
    holds ``n`` discs (n a multiple of the tile's size)."""
    k = max(1, n // tile.n)
    x = np.concatenate([tile.x + c * tile.width for c in range(k)])
    return Bed(x, np.tile(tile.y, k), np.tile(tile.r, k), k * tile.width, tile.height)


# -- the LAMMPS side -------------------------------------------------------------------------------
def lammps_binary() -> str | None:
    for name in ("lmp", "lmp_mpi", "lmp_serial"):
        if shutil.which(name):
            return name
    return None


def write_data(bed: Bed, path: Path) -> None:
    """LAMMPS data file (atom_style sphere: id type diameter density x y z), exact doubles."""
    with open(path, "w") as f:
        f.write("Tsunami2D bed\n\n")
        f.write(f"{bed.n} atoms\n1 atom types\n\n")
        f.write(f"0 {bed.width!r} xlo xhi\n0 {2 * bed.height!r} ylo yhi\n-0.5 0.5 zlo zhi\n\n")
        f.write("Atoms # sphere\n\n")
        lines = [
            f"{k + 1} 1 {2.0 * r!r} {DENSITY!r} {x!r} {y!r} 0\n"
            for k, (x, y, r) in enumerate(
                zip(bed.x.tolist(), bed.y.tolist(), bed.r.tolist(), strict=True)
            )
        ]
        f.writelines(lines)


def lammps_input(
    bed: Bed, frictional: bool, nsteps: int, dump: str | None, lateral: float = 0.0
) -> str:
    """The input script (see the module docstring for the physics); ``lateral``: a body
    acceleration along +x added to gravity (fix gravity along the sum)."""
    g = math.hypot(lateral, GRAVITY)
    if frictional:
        law = f"hooke/history {KN!r} NULL {GAMMA_N!r} NULL {XMU!r} 1"
        pair = f"pair_style gran/{law} limit_damping"
    else:  # xmu = 0: no tangential force, no history needed
        law = f"hooke {KN!r} NULL {GAMMA_N!r} NULL 0.0 1"
        pair = f"pair_style gran/{law} limit_damping"
    lines = [
        "units lj",
        "dimension 2",
        "atom_style sphere",
        "boundary f f p",
        "processors * 1 1",
        "comm_modify vel yes",
        "read_data bed.data",
        pair,
        "pair_coeff * *",
        f"neighbor {SKIN!r} bin",
        "neigh_modify delay 0 every 1 check yes",
        "fix integ all nve/sphere disc",
        # Per-contact wall forces only when they are dumped (the timed runs store none, as
        # the engine's timed runs record no wall forces).
        f"fix floor all wall/gran {law} limit_damping yplane 0.0 NULL{' contacts' if dump else ''}",
        f"fix sides all wall/gran {law} limit_damping xplane 0.0 {bed.width!r}",
        f"fix grav all gravity {g!r} vector {lateral!r} {-GRAVITY!r} 0",
        "fix twod all enforce2d",
        f"timestep {DT!r}",
        f"thermo {nsteps}",
        f"run {nsteps}",
    ]
    if dump:
        lines.append(
            f"write_dump all custom {dump} id x y vx vy omegaz f_floor[3] "
            "modify sort id format float %.17g"
        )
    return "\n".join(lines) + "\n"


def run_lammps(workdir: Path, bed: Bed, frictional: bool, nsteps: int, cores: int,
               dump: bool = False, lateral: float = 0.0) -> dict[str, float]:  # fmt: skip
    """Run LAMMPS on ``bed`` in ``workdir`` (bed.data written there before); its loop time (s)
    and, with ``dump``, the observables of the final state."""
    lmp = lammps_binary()
    assert lmp is not None
    script = workdir / f"in.{'fric' if frictional else 'nofric'}"
    script.write_text(
        lammps_input(bed, frictional, nsteps, "final.dump" if dump else None, lateral)
    )
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    env.setdefault("OMPI_ALLOW_RUN_AS_ROOT", "1")
    env.setdefault("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
    cmd = (
        ["mpirun", "-np", str(cores), "--bind-to", "none", lmp] if shutil.which("mpirun") else [lmp]
    )
    cmd += ["-in", script.name, "-log", "none", "-nocite"]
    out = subprocess.run(cmd, cwd=workdir, env=env, capture_output=True, text=True)
    if out.returncode != 0:
        raise RuntimeError(f"LAMMPS failed:\n{out.stdout[-2000:]}\n{out.stderr[-2000:]}")
    m = re.search(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps", out.stdout)
    if not m:
        raise RuntimeError(f"no loop time in LAMMPS output:\n{out.stdout[-2000:]}")
    res: dict[str, float] = {"loop": float(m.group(1)), "steps": int(m.group(3))}
    if dump:
        res.update(lammps_observables(workdir / "final.dump", bed))
    return res


def lammps_observables(path: Path, bed: Bed) -> dict[str, float]:
    """KE (translation + rotation, I = m r^2 / 2) and the floor's vertical force, from a dump
    sorted by id (ids follow the bed's order)."""
    with open(path) as f:
        lines = f.readlines()
    k = next(i for i, ln in enumerate(lines) if ln.startswith("ITEM: ATOMS"))
    a = np.loadtxt(lines[k + 1 :], ndmin=2)
    idx = a[:, 0].astype(np.int64) - 1
    m = disc_mass(bed.r[idx])
    ke_t = 0.5 * float(np.sum(m * (a[:, 3] ** 2 + a[:, 4] ** 2)))
    ke_r = 0.5 * float(np.sum(0.5 * m * bed.r[idx] ** 2 * a[:, 5] ** 2))
    return {"ke": ke_t + ke_r, "ke_rot": ke_r, "floor_fy": float(np.sum(a[:, 6]))}


# -- the cross-check ---------------------------------------------------------------------------
def cross_check(
    bed: Bed, nsteps: int, workdir: Path, frictional: bool, lateral: float = 0.0
) -> dict[str, Any]:
    """Both codes N steps from the same state; the relative differences of KE and floor force
    and whether they are within TOL. ``lateral`` (a sideways body acceleration, in units of
    g) sets the settled bed shearing against a side wall: contacts open, close and slip."""
    write_data(bed, workdir / "bed.data")
    lam = run_lammps(workdir, bed, frictional, nsteps, 1, dump=True, lateral=lateral)
    eng = engine_run(bed, frictional, nsteps, lateral)
    out: dict[str, Any] = {"frictional": frictional, "n": bed.n, "steps": nsteps}
    out["lateral"] = lateral
    ok = True
    for key in ("ke", "floor_fy"):
        rel = abs(eng[key] - lam[key]) / max(abs(lam[key]), 1e-300)
        out[key] = (eng[key], lam[key], rel)
        ok &= rel <= TOL[frictional]
    out["ok"] = ok
    return out


def print_check(c: dict[str, Any]) -> None:
    kind = "frictional" if c["frictional"] else "frictionless"
    tol = TOL[bool(c["frictional"])]
    how = f", lateral acceleration {c['lateral']:g} g" if c["lateral"] else ", at rest"
    print(f"cross-check {kind}{how}, {c['n']} discs, {c['steps']} steps (tolerance {tol:g}):")
    for key, name in (("ke", "kinetic energy"), ("floor_fy", "floor force")):
        e, lam, rel = c[key]
        print(f"  {name:<15} engine {e:.10g}  LAMMPS {lam:.10g}  rel diff {rel:.2e}")
    print(f"  {'PASS' if c['ok'] else 'FAIL'}")


# -- timing ------------------------------------------------------------------------------------
def engine_worker(args: argparse.Namespace) -> None:
    """One timed engine run in this (fresh) process: prints JSON."""
    import numba

    t0 = time.perf_counter()
    from tsunami2d.dem import integrate  # noqa: F401  (import cost counted with the warm-up)

    z = np.load(args.bed)
    bed = Bed(z["x"], z["y"], z["r"], float(z["width"]), float(z["height"]))
    s = make_stepper(bed, args.friction == 1, walls=False)
    start(s)
    advance(s, 2)  # compile or load every kernel of the loop (and one rebuild path below)
    s._rebuild()
    warm = time.perf_counter() - t0
    t1 = time.perf_counter()
    advance(s, args.steps)
    loop = time.perf_counter() - t1
    pairs, walls = contacts(s)
    print(
        json.dumps(
            {
                "loop": loop,
                "warm": warm,
                "threads": numba.get_num_threads(),
                "pairs": pairs,
                "walls": walls,
                "rebuilds": s.rebuilds,
                "bytes_ps": bytes_per_particle_step(s),
            }
        )
    )


def run_engine(bed_file: Path, frictional: bool, nsteps: int, cores: int) -> dict[str, float]:
    env = {**os.environ, "NUMBA_NUM_THREADS": str(cores), "OMP_WAIT_POLICY": WORKER_OMP_WAIT}
    cmd = [sys.executable, __file__, "--engine-worker", "--bed", str(bed_file)]
    cmd += ["--steps", str(nsteps), "--friction", str(int(frictional))]
    out = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if out.returncode != 0:
        raise RuntimeError(f"engine worker failed:\n{out.stderr[-3000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def triad_bandwidth(threads: int, n: int = 20_000_000) -> float:
    """STREAM-style triad a = b + s c on arrays far larger than cache, GB/s (24 bytes per
    element counted: two reads and one write; best of 10)."""
    import numba as nb

    @nb.njit(parallel=True, cache=False)
    def triad(a, b, c, s):  # type: ignore[no-untyped-def]
        for i in nb.prange(a.size):
            a[i] = b[i] + s * c[i]

    nb.set_num_threads(threads)
    a = np.zeros(n)
    b = np.ones(n)
    c = np.full(n, 2.0)
    triad(a, b, c, 3.0)
    best = math.inf
    for _ in range(10):
        t0 = time.perf_counter()
        triad(a, b, c, 3.0)
        best = min(best, time.perf_counter() - t0)
    return 24.0 * n / best / 1e9


def timing(args: argparse.Namespace, tile: Bed, workdir: Path) -> None:
    import numba

    print(
        f"\nmachine: {os.cpu_count()} cores, numba {numba.__version__}; "
        f"triad {', '.join(f'{triad_bandwidth(k):.1f} GB/s ({k} thr)' for k in args.cores)}"
    )
    print(
        f"{'discs':>8} {'fric':>4} {'cores':>5} {'steps':>6} {'engine Mps/s':>17} "
        f"{'LAMMPS Mps/s':>17} {'ratio med':>9} {'ratio min':>9} {'ns/contact':>10} "
        f"{'z':>5} {'B/ps':>6} {'GB/s':>5} {'warm s':>6}"
    )
    for n in args.sizes:
        bed = tiled(tile, n)
        sub = workdir / f"n{bed.n}"
        sub.mkdir(exist_ok=True)
        write_data(bed, sub / "bed.data")
        bed_file = sub / "bed.npz"
        np.savez(bed_file, x=bed.x, y=bed.y, r=bed.r, width=bed.width, height=bed.height)
        for cores in args.cores:
            # Calibrate each plan: the step count that gives the faster code >= min_time.
            steps = {}
            probe = max(20, int(2e6 / bed.n))
            for frictional in (True, False):
                e0 = run_engine(bed_file, frictional, probe, cores)
                l0 = run_lammps(sub, bed, frictional, probe, cores)
                per_step = min(e0["loop"], l0["loop"]) / probe
                steps[frictional] = max(probe, int(math.ceil(args.min_time / per_step)))
            # Alternate the codes and the plans, so that both ratios (engine / LAMMPS, and
            # frictionless / frictional) are of runs taken side by side: on a shared machine
            # the speed drifts by tens of percent over minutes.
            eng: dict[bool, list[dict[str, float]]] = {True: [], False: []}
            lam: dict[bool, list[dict[str, float]]] = {True: [], False: []}
            for _ in range(args.repeats):
                for frictional in (True, False):
                    eng[frictional].append(
                        run_engine(bed_file, frictional, steps[frictional], cores)
                    )
                    lam[frictional].append(
                        run_lammps(sub, bed, frictional, steps[frictional], cores)
                    )
            rate = {}
            for frictional in (True, False):
                k = steps[frictional]
                e_rate = [bed.n * k / e["loop"] for e in eng[frictional]]
                l_rate = [bed.n * k / x["loop"] for x in lam[frictional]]
                rate[frictional] = (e_rate, l_rate)
                ratios = [a / b for a, b in zip(e_rate, l_rate, strict=True)]
                last = eng[frictional][-1]
                ncontact = last["pairs"] + last["walls"]
                loop = statistics.median(e["loop"] for e in eng[frictional])
                ns_contact = 1e9 * loop / (k * ncontact)
                z = 2.0 * last["pairs"] / bed.n
                gbs = statistics.median(e_rate) * last["bytes_ps"] / 1e9
                print(
                    f"{bed.n:>8} {'yes' if frictional else 'no':>4} {cores:>5} {k:>6} "
                    f"{statistics.median(e_rate) / 1e6:>8.2f} ({min(e_rate) / 1e6:>6.2f}) "
                    f"{statistics.median(l_rate) / 1e6:>8.2f} ({min(l_rate) / 1e6:>6.2f}) "
                    f"{statistics.median(ratios):>9.2f} {min(ratios):>9.2f} {ns_contact:>10.1f} "
                    f"{z:>5.2f} {last['bytes_ps']:>6.0f} {gbs:>5.1f} {last['warm']:>6.2f}",
                    flush=True,
                )
            plan = [
                [a / b for a, b in zip(rate[False][code], rate[True][code], strict=True)]
                for code in (0, 1)
            ]
            print(
                f"{'':>8} frictionless / frictional, per pair of runs, median (min): engine "
                f"{statistics.median(plan[0]):.2f} ({min(plan[0]):.2f}), LAMMPS "
                f"{statistics.median(plan[1]):.2f} ({min(plan[1]):.2f})",
                flush=True,
            )
    print(
        "Mps/s: million particle-steps per second, median (min) of the repeats; ratio: engine /"
        " LAMMPS per pair of runs; ns/contact: engine loop time per step and touching contact;"
        " z: contacts per disc (2 pairs / n); B/ps: engine compulsory bytes per particle-step;"
        " GB/s: what that traffic is at the engine's median rate; warm s: engine start (cached"
        " kernels)."
    )


def cold_compile_seconds(tile: Bed, workdir: Path) -> float:
    """Engine start with an empty kernel cache (compile everything the bed run uses), s."""
    small = tiled(Bed(tile.x[:400], tile.y[:400], tile.r[:400], tile.width, tile.height), 400)
    f = workdir / "small.npz"
    np.savez(f, x=small.x, y=small.y, r=small.r, width=small.width, height=small.height)
    with tempfile.TemporaryDirectory() as d:
        env = {**os.environ, "NUMBA_CACHE_DIR": d, "NUMBA_NUM_THREADS": "1"}
        cmd = [sys.executable, __file__, "--engine-worker", "--bed", str(f), "--steps", "1"]
        out = subprocess.run(cmd + ["--friction", "1"], env=env, capture_output=True, text=True)
        if out.returncode != 0:
            raise RuntimeError(out.stderr[-3000:])
        return float(json.loads(out.stdout.strip().splitlines()[-1])["warm"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[10_000, 100_000, 1_000_000])
    ap.add_argument("--cores", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--min-time", type=float, default=5.0, help="loop time per run, s")
    ap.add_argument("--check-steps", type=int, default=2000)
    ap.add_argument("--check-only", action="store_true")
    ap.add_argument("--no-compile", action="store_true", help="skip the cold-compile timing")
    ap.add_argument("--workdir", type=Path, default=None)
    ap.add_argument("--engine-worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--bed", type=Path, help=argparse.SUPPRESS)
    ap.add_argument("--steps", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--friction", type=int, default=1, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.engine_worker:
        engine_worker(args)
        return
    if lammps_binary() is None:
        print(LAMMPS_HELP)
        return
    tile = settled_tile()
    workdir = args.workdir or Path(tempfile.mkdtemp(prefix="vs_lammps_"))
    workdir.mkdir(parents=True, exist_ok=True)
    bed = tiled(tile, 10_000)
    checks = [
        cross_check(bed, args.check_steps, workdir, fr, lat)
        for lat in (0.0, LATERAL)
        for fr in (False, True)
    ]
    for c in checks:
        print_check(c)
    if not all(c["ok"] for c in checks):
        print("the cross-check failed: no timing is reported")
        sys.exit(1)
    if args.check_only:
        return
    if not args.no_compile:
        cold = cold_compile_seconds(tile, workdir)
        print(f"engine cold start (empty cache, compile all kernels): {cold:.1f} s")
    timing(args, tile, workdir)


if __name__ == "__main__":
    main()
