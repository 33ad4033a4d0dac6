"""Fronts on synthetic kymographs with known truth: speeds within 2 %, kinds and regimes right."""
import numpy as np
import pytest

from analysis_helpers import CAMERA_DT, CAMERA_DX, SPEEDS, fronts_of, match, truth_speeds
from detachwave.analysis import analyze, synthetic as syn
from detachwave.analysis.fronts import FRONT_COLUMNS, fit_front, split_at_kinks
from detachwave.analysis.tracking import Trajectory

TOL = 0.02   # the 2 %


@pytest.mark.parametrize("coefficients, degree", [([3.0, 1e-3], 1), ([2e4, -15.0, 4e-3], 2),
                                                  ([4e7, 1e4, 20.0, 0.0], 3)])
def test_bic_picks_the_true_degree(coefficients, degree):
    rng = np.random.default_rng(0)
    t = np.linspace(0, 1e-3, 80)
    x = np.polyval(coefficients, t) + rng.normal(0, 2e-6, t.size)
    fit = fit_front(t + 0.5, x)        # the time origin is t_start
    assert fit.degree == degree
    np.testing.assert_allclose(fit.coefficients[:-1], coefficients[:-1], rtol=0.05)


def test_a_kinked_track_is_cut_at_the_kink():
    t = 1e-5 * np.arange(200)
    x = np.where(t < 1e-3, 0.0, 20.0 * (t - 1e-3))           # rest, then 20 m/s
    pieces = split_at_kinks(Trajectory(0, 1, t, x), tolerance=1e-5, min_frames=8)
    assert len(pieces) >= 2
    first = pieces[0]
    assert abs(first.t[-1] - 1e-3) < 3e-5 and np.ptp(first.x) < 1e-5


def test_paper_like_cycles_speeds_kinds_regimes(paper_cycles):
    ds, truth = paper_cycles
    table = analyze(ds).fronts
    assert tuple(table.columns) == FRONT_COLUMNS
    expected = {"forward": ("rayleigh_to_shear", 3), "rebound": ("intersonic", 3)}
    for kind, (regime, n) in expected.items():
        rows = fronts_of(table, kind)
        assert len(rows) == n and set(rows["regime"]) == {regime}
        for tf in truth.of(kind):
            row = match(rows, tf, CAMERA_DX)
            assert row is not None, (kind, tf.t_start)
            mean, top, exit_ = truth_speeds(tf, row)
            assert row.speed_mean == pytest.approx(mean, rel=TOL)
            assert row.speed_max == pytest.approx(top, rel=TOL)
            assert row.speed_at_exit == pytest.approx(exit_, rel=TOL)
            assert row.t_start == pytest.approx(tf.t_start, abs=3 * CAMERA_DT)
            assert row.t_end == pytest.approx(tf.t_end, abs=3 * CAMERA_DT)
    stick = fronts_of(table, "stick")
    assert len(stick) >= 3
    assert np.all(np.abs(stick["speed_mean"] / 1.0 - 1) < TOL)   # |V| = 1 m/s, 4 px of travel
    assert set(table["kind"]) == {"stick", "forward", "rebound"}


@pytest.mark.parametrize("speed, regime", [(12.0, "sub_rayleigh"), (17.6, "rayleigh_to_shear"),
                                           (45.0, "intersonic"), (110.0, "supersonic")])
def test_constant_speed_forward_fronts_in_each_regime(speed, regime):
    dt = min(CAMERA_DT, 0.5 * CAMERA_DX / speed)              # >= 2 frames per pixel
    scene = syn.Scene(syn.ContactPatch(8e-3), (syn.Wave(1e-4, 7.5e-3, -speed, width=1.5e-3),))
    ds, truth = syn.kymograph(scene, syn.frame_times(1e-4 + 16e-3 / speed, dt), dx=CAMERA_DX,
                              speeds=SPEEDS, noise=0.03, seed=2)
    table = analyze(ds).fronts
    assert len(table) == 1 and table["kind"][0] == "forward" and table["regime"][0] == regime
    (tf,) = truth.of("forward")
    assert table["speed_mean"][0] == pytest.approx(speed, rel=TOL)
    assert table["speed_at_exit"][0] == pytest.approx(speed, rel=TOL)
    assert table["ratio_to_rayleigh"][0] == pytest.approx(table["speed_mean"][0] / SPEEDS[0])


def test_all_edges_option_reports_leading_and_trailing_edges(paper_cycles):
    ds, truth = paper_cycles
    default = analyze(ds).fronts
    everything = analyze(ds, edges="all").fronts
    assert len(fronts_of(everything, "forward")) == 2 * len(fronts_of(default, "forward"))


def test_negative_sliding_velocity_mirrors_the_kinds(paper_cycles):
    ds, _ = paper_cycles
    mirrored = ds.isel(x=slice(None, None, -1)).assign_coords(x=-ds["x"].values[::-1])
    mirrored.attrs["sliding_velocity"] = -1.0
    a, b = analyze(ds).fronts, analyze(mirrored).fronts
    assert list(a["kind"]) == list(b["kind"])
    np.testing.assert_allclose(a["speed_mean"], b["speed_mean"], rtol=1e-6)


def test_simulation_resolution_every_truth_front_recovered():
    """1 us frames, 0.05 mm samples, V = 3 m/s: every reported truth front is found, with its
    kind, and its speeds within 2 % (including the stick fronts born where two edges merge)."""
    scene = syn.wave_cycles(n_cycles=3, period=1.0e-3, sliding_velocity=3.0, forward_speed=15.0,
                            forward_acceleration=1e4, rebound_speed=40.0, delay=0.2e-3)
    ds, truth = syn.kymograph(scene, syn.frame_times(3e-3, 1e-6), dx=0.05e-3, speeds=SPEEDS,
                              oversample=4)
    table = analyze(ds).fronts
    reported = [tf for tf in truth.of(None) if tf.t_end - tf.t_start > 20e-6]
    assert len(table) == len(reported) == 12   # 3 cycles x (2 stick, forward, rebound)
    for tf in reported:
        row = match(fronts_of(table, tf.kind), tf, 0.05e-3)
        assert row is not None, (tf.kind, tf.t_start)
        for got, want in zip((row.speed_mean, row.speed_max, row.speed_at_exit),
                             truth_speeds(tf, row)):
            assert got == pytest.approx(want, rel=TOL)
