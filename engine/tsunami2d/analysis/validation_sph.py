"""Ready-made validation cases and their experimental references (used by tests, benchmarks).

Dam break (Marrone et al. 2011, CMAME 200:1526; the SPHERIC-type set-up of TrixiParticles'
validation/dam_break_2d): column H high, 2H wide, against the left wall of a tank 5.366 H long,
c0 = 20 sqrt(g H), alpha = 0.02, delta = 0.1.

Time is tau = t sqrt(g/H). Front data: Martin & Moyce 1952 (Phil. Trans. R. Soc. A 244:312),
fig. 3, n^2 = 2, as digitised in PySPH pysph/examples/db_exp_data.py (mm_data_1, a = 1.125 in;
mm_data_2, a = 2.25 in): Z = x/a against T = t sqrt(2g/a), a the column width. With a = 2H
this is Z = x/(2H) against T = t sqrt(g/H) = tau, the normalisation of Marrone et al. 2011.
P1 data: Buchner 2002 (PhD thesis, TU Delft), probe on the right wall at y = 0.2 H, digitised
in the same PySPH file (buchner_exp_data: p/(rho g H) against t sqrt(g/H); PySPH's docstring
says t sqrt(2g/H), but its impact at tau ~ 2.5 and TrixiParticles' copy of the same data,
validation/dam_break_2d/exp_pressure_sensor_P1.csv, both read as t sqrt(g/H)).
"""

from __future__ import annotations

import math

import numpy as np

from tsunami2d.sph.model import SphModel, SphParams
from tsunami2d.sph.setup import sound_speed

# Martin & Moyce 1952, n^2 = 2: (T = t sqrt(2g/a), Z = x/a), up to Z = 3 (beyond the wall).
MARTIN_MOYCE = np.array(
    [
        [0.849, 1.245], [1.212, 1.443], [1.602, 1.884], [2.283, 2.689], [2.950, 3.728],
        [0.832, 1.217], [1.219, 1.474], [1.997, 2.292], [2.547, 2.995],
    ]
)  # fmt: skip

# Buchner 2002 P1, (tau, p/(rho g H)): the rise, the peak and the plateau.
BUCHNER_P1 = np.array(
    [
        [2.455, -0.028], [2.494, 0.0168], [2.514, 0.0786], [2.493, 0.1516], [2.512, 0.258],
        [2.611, 0.359], [2.590, 0.455], [2.599, 0.550], [2.628, 0.601], [2.678, 0.662],
        [2.738, 0.691], [2.828, 0.662], [2.968, 0.651], [3.109, 0.573], [3.249, 0.544],
        [3.519, 0.539], [3.649, 0.539], [3.909, 0.550], [4.009, 0.556], [4.189, 0.550],
        [4.339, 0.556], [4.509, 0.550], [4.669, 0.528], [4.869, 0.522], [5.149, 0.511],
        [5.319, 0.539],
    ]
)  # fmt: skip
# Experimental impact time at P1: p first above 0.15 rho g H at tau = 2.49 (PySPH digitised
# Buchner data, interpolated; TrixiParticles' copy gives 2.49 as well).
BUCHNER_P1_IMPACT_TAU = 2.49
# Mean of the Buchner plateau, tau in [3.5, 5.0]: 0.54.
BUCHNER_P1_PLATEAU = 0.54

TANK_LENGTH = 5.366  # in units of H
P1_HEIGHT = 0.2  # in units of H


def dam_break(
    h_over_dp: int = 20,
    height: float = 0.6,
    alpha: float = 0.02,
    delta: float = 0.1,
    cfl: float = 0.2,
    slip: str = "free",
) -> SphModel:
    """The Marrone 2011 dam break: column height x 2 height against the left wall of a
    5.366 height long tank, walls 5 heights high (open top), c0 = 20 sqrt(g H)."""
    g = 9.81
    H = height
    dp = H / h_over_dp
    c0 = sound_speed(g, H)
    p = SphParams(dp=dp, c0=c0, alpha=alpha, delta=delta, cfl=cfl, slip=slip)
    L = p.n_layers * dp
    X = TANK_LENGTH * H
    top = 5.0 * H
    quads = [
        [(-L, -L), (0.0, -L), (0.0, top), (-L, top)],  # left wall, with the corners
        [(0.0, -L), (X, -L), (X, 0.0), (0.0, 0.0)],  # bed
        [(X, -L), (X + L, -L), (X + L, top), (X, top)],  # right wall
    ]
    column = [(0.0, 0.0), (2.0 * H, 0.0), (2.0 * H, H), (0.0, H)]
    return SphModel.from_polygons(p, [column], quads)


def hydrostatic_tank(
    h_over_dp: int = 20, depth: float = 0.5, width: float = 1.0, alpha: float = 0.02
) -> SphModel:
    """Water at rest, depth x width, in a tank (quads: 0 left wall, 1 bed, 2 right wall)."""
    g = 9.81
    dp = depth / h_over_dp
    p = SphParams(dp=dp, c0=sound_speed(g, depth), alpha=alpha)
    L = p.n_layers * dp
    top = 1.5 * depth
    quads = [
        [(-L, -L), (0.0, -L), (0.0, top), (-L, top)],
        [(0.0, -L), (width, -L), (width, 0.0), (0.0, 0.0)],
        [(width, -L), (width + L, -L), (width + L, top), (width, top)],
    ]
    return SphModel.from_polygons(
        p, [[(0.0, 0.0), (width, 0.0), (width, depth), (0.0, depth)]], quads
    )


def front_rms(
    tau: np.ndarray,
    z: np.ndarray,
    data: np.ndarray = MARTIN_MOYCE,
    z_max: float = 0.5 * TANK_LENGTH,
) -> float:
    """RMS difference in Z = x/(2H) between a simulated front z(tau) and the data points with
    Z below z_max (default: up to the wall, Z = 2.683), the simulation interpolated at T."""
    sel = data[:, 1] < z_max
    zs = np.interp(data[sel, 0], tau, z)
    return float(np.sqrt(np.mean((zs - data[sel, 1]) ** 2)))


def impact_tau(tau: np.ndarray, p: np.ndarray, threshold: float = 0.15) -> float:
    """First tau at which p/(rho g H) exceeds threshold (linear interpolation), nan if never."""
    above = np.nonzero(p > threshold)[0]
    if above.size == 0:
        return math.nan
    k = int(above[0])
    if k == 0:
        return float(tau[0])
    return float(tau[k - 1] + (threshold - p[k - 1]) * (tau[k] - tau[k - 1]) / (p[k] - p[k - 1]))


def run_dam_break(
    model: SphModel, tau_end: float = 7.0, dtau: float = 0.02, height: float = 0.6
) -> dict[str, np.ndarray]:
    """Run the dam break to tau_end, sampling every dtau: tau, front Z = x/(2H), P1 pressure
    p/(rho g H), energy balance, kinetic energy, deepest penetration [m] at each sample."""
    H = height
    g = 9.81
    ts = math.sqrt(H / g)
    out: dict[str, list[float]] = {k: [] for k in ("tau", "z", "p1", "balance", "ke", "pen")}

    def sample() -> None:
        e = model.energies()
        out["tau"].append(model.t / ts)
        out["z"].append(model.front() / (2.0 * H))
        out["p1"].append(
            model.probe_pressure(TANK_LENGTH * H, P1_HEIGHT * H) / (model.params.rho0 * g * H)
        )
        out["balance"].append(e.balance)
        out["ke"].append(e.kinetic)
        out["pen"].append(model.max_penetration()[0])

    sample()
    n = int(round(tau_end / dtau))
    for k in range(1, n + 1):
        model.advance_to(k * dtau * ts)
        sample()
    return {k: np.asarray(v) for k, v in out.items()}


# -- sloshing -----------------------------------------------------------------------------------
def linear_sloshing_period(length: float, depth: float, g: float = 9.80665) -> float:
    """First-mode period (s) of a closed tank ``length`` long filled ``depth`` deep (m), linear
    theory: omega^2 = g k tanh(k h), k = pi / L (e.g. Faltinsen & Timokha 2009, Sloshing)."""
    k = math.pi / length
    return 2.0 * math.pi / math.sqrt(g * k * math.tanh(k * depth))


def _water_in_walls(dp: float, polygon: list[tuple[float, float]]) -> dict[str, object]:
    """The materials and the SPH water body (spacing dp m, alpha 0.01 for waves) of a tank
    scene whose water fills ``polygon`` (m) between walls."""
    return {
        "materials": {"water": {"density": 1000.0},
                      "wall": {"density": 2600.0, "normal_stiffness": 1e9}},
        "bodies": [{"name": "water", "material": "water", "role": "water", "model": "sph",
                    "sph": {"spacing": dp, "viscosity": 0.01}, "fill": {"polygon": polygon}}],
    }  # fmt: skip


def sloshing_scene(
    depth_over_length: float = 0.5,
    h_over_dp: int = 20,
    amplitude: float = 0.04,
    length: float = 1.0,
    periods: float = 3.5,
) -> dict[str, object]:
    """A scene: SPH water at rest in a closed tank, its surface in the first mode's shape
    h + a cos(pi x / L) (``amplitude`` a over the depth h), released at t = 0; gauges near the
    walls (2h in). Runs ``periods`` linear periods."""
    h = depth_over_length * length
    dp = h / h_over_dp
    a = amplitude * h
    n = 40
    top = [(length * (1 - i / n), h + a * math.cos(math.pi * (1 - i / n))) for i in range(n + 1)]
    wall = 6 * dp
    tall = 2.0 * h
    return {
        "name": "sloshing",
        **_water_in_walls(dp, [(0.0, 0.0), (length, 0.0), *top]),
        "elements": [
            {"name": "bed", "material": "wall",
             "corners": [[-wall, -wall], [length + wall, -wall], [length + wall, 0], [-wall, 0]]},
            {"name": "left", "material": "wall",
             "corners": [[-wall, 0], [0, 0], [0, tall], [-wall, tall]]},
            {"name": "right", "material": "wall",
             "corners": [[length, 0], [length + wall, 0], [length + wall, tall], [length, tall]]},
        ],
        "run": {"duration": periods * linear_sloshing_period(length, h)},
        "outputs": {"sample_interval": 0.005,
                    "gauges": {"x": [4 * dp, length - 4 * dp]}},
    }  # fmt: skip


def tilt_sloshing_scene(
    depth_over_length: float = 0.5,
    h_over_dp: int = 20,
    angle: float = 1.0,
    tilt_periods: float = 0.1,
    length: float = 1.0,
    periods: float = 4.0,
) -> dict[str, object]:
    """A scene: SPH water at rest in a closed tank whose bed and walls tilt by ``angle``
    degrees about the bed's centre over ``tilt_periods`` linear periods (the tectonic_tilt
    example's physics); the water then sloshes about its new level. Gauges near the walls
    (4 dp in); runs ``periods`` linear periods after the tilt. A sudden tilt theta leaves
    the surface theta (x - L/2) off its new level, whose first mode has the amplitude
    4 theta L / pi^2 (tilt_amplitude)."""
    h = depth_over_length * length
    sc = sloshing_scene(depth_over_length, h_over_dp, 0.0, length, periods)
    period = linear_sloshing_period(length, h)
    sc["name"] = "tilt_sloshing"
    sc["disturbances"] = [{"kind": "tilt", "angle": angle, "pivot": [0.5 * length, 0.0],
                           "duration": tilt_periods * period,
                           "elements": ["bed", "left", "right"]}]  # fmt: skip
    sc["run"] = {"duration": (periods + tilt_periods) * period}
    return sc


def fault_uplift_scene(
    depth: float = 0.1,
    h_over_dp: int = 10,
    width_over_depth: float = 5.0,
    uplift_over_depth: float = 0.1,
    rise_over_transit: float = 0.1,
    length_over_depth: float = 40.0,
    gauges_over_depth: tuple[float, ...] = (5.0, 10.0),
    duration_over_transit: float = 4.0,
) -> dict[str, object]:
    """A scene: SPH water at rest, ``depth`` h deep, over a bed whose middle segment (b =
    width_over_depth h wide) rises by uplift_over_depth h in rise_over_transit b / sqrt(g h)
    (a rapid uplift, Hammack 1973); gauges at the given distances (in h) to the right of the
    segment's centre. Linear long-wave theory: the surface first copies the uplift, then
    splits into two waves of half its height travelling at sqrt(g h) either way."""
    h = depth
    dp = h / h_over_dp
    b = width_over_depth * h
    L = length_over_depth * h
    c = math.sqrt(9.80665 * h)
    wall = 6 * dp
    xc = 0.5 * L
    x0, x1 = xc - 0.5 * b, xc + 0.5 * b
    tall = 3.0 * h
    return {
        "name": "fault_uplift",
        **_water_in_walls(dp, [(0.0, 0.0), (L, 0.0), (L, h), (0.0, h)]),
        "elements": [
            {"name": "bed_left", "material": "wall",
             "corners": [[-wall, -wall], [x0, -wall], [x0, 0], [-wall, 0]]},
            {"name": "block", "material": "wall",
             "corners": [[x0, -2 * wall], [x1, -2 * wall], [x1, 0], [x0, 0]]},
            {"name": "bed_right", "material": "wall",
             "corners": [[x1, -wall], [L + wall, -wall], [L + wall, 0], [x1, 0]]},
            {"name": "left", "material": "wall",
             "corners": [[-wall, 0], [0, 0], [0, tall], [-wall, tall]]},
            {"name": "right", "material": "wall",
             "corners": [[L, 0], [L + wall, 0], [L + wall, tall], [L, tall]]},
        ],
        "disturbances": [{"kind": "fault", "elements": ["block"],
                          "offset": [0.0, uplift_over_depth * h],
                          "rise_time": rise_over_transit * b / c}],
        "run": {"duration": duration_over_transit * b / c
                + max(gauges_over_depth) * h / c},
        "outputs": {"sample_interval": 0.002,
                    "gauges": {"x": [xc + g * h for g in gauges_over_depth]}},
    }  # fmt: skip


def uplift_linear_theory(
    x: float,
    t: np.ndarray,
    depth: float,
    width: float,
    uplift: float,
    rise_time: float,
    g: float = 9.80665,
) -> np.ndarray:
    """Surface elevation (m) at distance x (m) from the centre of a bed segment of ``width``
    (m) that rises by ``uplift`` (m) over ``rise_time`` (s, the smooth step 3u^2 - 2u^3), at
    times t (s), in water of ``depth`` (m): linear potential theory (Hammack 1973, JFM
    60:769), eta^(k, t) = zeta^(k) / cosh(k h) * int_0^t s'(tau) cos(omega (t - tau)) dtau,
    omega^2 = g k tanh(k h), zeta^(k) = 2 uplift sin(k b / 2) / (pi k), summed over k up to
    60 / h (the 1 / cosh(k h) filter leaves nothing beyond it)."""
    h = depth
    k = np.linspace(1e-6 / h, 60.0 / h, 20000)
    w = np.sqrt(g * k * np.tanh(k * h))
    shape = 2.0 * uplift / np.pi * np.sin(0.5 * k * width) / k / np.cosh(k * h) * np.cos(k * x)
    taus = np.linspace(0.0, rise_time, 101)
    u = taus / rise_time
    rate = (6.0 * u - 6.0 * u * u) / rise_time  # s'(tau) of the smooth step
    out = np.empty(len(t))
    for i, ti in enumerate(np.asarray(t, float)):
        tt = taus[taus <= ti]
        if tt.size < 2:
            out[i] = 0.0
            continue
        phase = np.cos(np.outer(ti - tt, w))  # (tau, k)
        per_tau = np.trapezoid(shape * phase, k, axis=1)
        out[i] = np.trapezoid(rate[: tt.size] * per_tau, tt)
    return out


def tilt_amplitude(length: float, angle: float) -> float:
    """First-mode amplitude (m) a sudden tilt by ``angle`` degrees leaves in a tank ``length``
    long (m): the projection of theta (x - L/2) on cos(pi x / L), 4 theta L / pi^2."""
    return 4.0 * math.radians(angle) * length / math.pi**2


def sloshing_period(time: np.ndarray, elevation: np.ndarray) -> float:
    """Period (s) from the zero crossings, up and down, of the left gauge's elevation minus the
    right one's (the first mode is antisymmetric: the difference doubles it and cancels the even
    modes): twice the mean time between crossings, interpolated linearly; NaN if fewer than
    two. Up-crossings alone are biased at finite amplitude (crest and trough differ): in the
    deep tank at H/dp = 20 they gave one interval 3 % short where the down-crossings were 1 %
    long."""
    d = elevation[:, 0] - elevation[:, 1]
    d = d - float(np.mean(d))
    k = np.flatnonzero(np.sign(d[:-1]) * np.sign(d[1:]) < 0)
    if k.size < 2:
        return math.nan
    t = time[k] + (time[k + 1] - time[k]) * (-d[k]) / (d[k + 1] - d[k])
    return 2.0 * float(np.mean(np.diff(t)))
