"""Reference case 4 (tsunami2d.analysis.validation_runup): solitary-wave run-up on a 1:19.85 beach,
against Synolakis (1987). The finer sweep is benchmarks/runup_synolakis.py; what was measured
and why the target is not met is in docs/accuracy.md.

Disc water does not carry the piston's solitary wave: the push lifts the whole flume (the disc
skeleton carries it ahead of the wave, as in the celerity channel), the hump does not travel
as a wave and the water comes to rest in its pushed position. So the run-up falls far short of
the laboratory figure; the tests assert what the case does (settled depth, the piston, the
measured run-up band) and keep the reference as a strict expected failure."""

from __future__ import annotations

import math

import pytest

import tsunami2d
from tsunami2d.analysis import validation_runup as V


@pytest.fixture(scope="module")
def coarse(tmp_path_factory: pytest.TempPathFactory) -> V.Runup:
    """H / d = 0.3 (the largest laboratory wave, R_lab = 5.5 r at d / r = 10), polydisperse
    p = 0.4, sound ratio 30, contact damping 0.05: about 12 s on one thread."""
    path = tmp_path_factory.mktemp("runup") / "solitary_beach.h5"
    tsunami2d.simulate(V.solitary_beach(10.0, wave_height=0.3), path)
    return V.measure_runup(tsunami2d.open_result(path))


def test_goring_piston_trajectory() -> None:
    """Goring's piston for H / d = 0.3: its top speed is c H / (d + H) (the crest at the
    piston) and its stroke is the wave's volume over the depth, 2 H / (k d), to within the
    sech^2 tails cut off at eta = 0.002 H (measured: 0.05 % short; tolerance 0.5 %)."""
    H, d = 0.3, 1.0
    tab = V.goring_piston(H, d)
    k = math.sqrt(3 * H / (4 * d**3))
    c = math.sqrt(V.G * (d + H))
    speed = (tab[1:, 1] - tab[:-1, 1]) / (tab[1:, 0] - tab[:-1, 0])
    assert speed.max() == pytest.approx(c * H / (d + H), rel=1e-3)
    assert tab[-1, 1] == pytest.approx(2 * H / (k * d), rel=5e-3)
    assert (speed >= 0).all()


def test_lab_runup_interpolates_synolakis_points() -> None:
    for h, r in V.SYNOLAKIS_LAB:
        assert V.lab_runup(float(h)) == pytest.approx(r, rel=1e-12)
    assert math.isnan(V.lab_runup(0.5))
    # The law at the smallest (non-breaking) laboratory wave: 0.086 against the lab's 0.076.
    assert V.synolakis_law(0.0185) == pytest.approx(0.086, abs=0.001)


def test_settled_depth_is_the_target(coarse: V.Runup) -> None:
    """The builder fills to d / 0.7 so that the polydisperse fill, which settles about 30 %,
    stands at d: measured 1.014 d here (d / r = 10.2), 0.97-1.02 d over the six polydisperse
    runs of benchmarks/runup_synolakis.py (its d / r column). Tolerance 5 %: the 30 %
    allowance is the basin's figure (docs/accuracy.md); the compaction varies by a few per
    cent with the flume."""
    assert coarse.depth == pytest.approx(1.0, abs=0.05)
    assert coarse.depth_over_radius == pytest.approx(10.0, abs=0.6)


def test_runup_is_the_documented_shortfall(coarse: V.Runup) -> None:
    """What disc water does at d / r = 10: measured R / d = 0.075 (H / d at the gauge 0.17
    for a target 0.30); d / r = 20 gave 0.096, contact damping 0.5 gave 0.063. That is about
    the shoreline's shift if the water were pushed bodily up the beach by the piston's stroke
    (S / cot beta = 1.26 / 19.85 = 0.064 d), an eighth of the laboratory's 0.55. The band
    0.03-0.15 fails if the wave is not made or not recorded (R near 0) and if the model starts
    to carry the wave (then revisit docs/accuracy.md and the expected failure below)."""
    assert 0.03 < coarse.runup < 0.15
    assert 0.05 < coarse.wave_height < 0.3


@pytest.mark.xfail(
    strict=True,
    reason="not met: disc water does not carry the piston's solitary wave (R/d 0.075 "
    "measured against 0.55); docs/accuracy.md",
)
def test_runup_matches_synolakis_laboratory(coarse: V.Runup) -> None:
    """The target: Synolakis' laboratory run-up R / d = 0.55 for H / d = 0.3 on the 1:19.85
    beach, within 30 % (about one disc, 0.1 d, of the 0.55 d at d / r = 10, plus the
    scatter of the laboratory points about their trend)."""
    assert coarse.runup == pytest.approx(0.55, rel=0.3)
