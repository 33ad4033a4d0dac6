"""No spurious fronts, and the edge cases: no fronts, a front leaving the window, a single frame,
NaN frames, uneven frame times, missing material attributes."""
import numpy as np
import pytest

from analysis_helpers import CAMERA_DT, CAMERA_DX, SPEEDS, fronts_of, match, truth_speeds
from detachwave.analysis import analyze, synthetic as syn
from detachwave.analysis.fronts import FRONT_COLUMNS
from detachwave.errors import UserInputError


def single_wave(speed=20.0, acceleration=0.0, **kwargs):
    scene = syn.Scene(syn.ContactPatch(6e-3), (syn.Wave(1e-4, 5.5e-3, -speed, -acceleration,
                                                        width=1.2e-3),))
    times = kwargs.pop("times", syn.frame_times(1e-4 + 13e-3 / speed, CAMERA_DT))
    return syn.kymograph(scene, times, dx=CAMERA_DX, speeds=SPEEDS, **kwargs)


@pytest.mark.parametrize("kwargs", [dict(level=None), dict(level=0.5, noise=0.3),
                                    dict(level=1.0, noise=0.1), dict(level=0.0, noise=0.1)])
def test_pure_noise_gives_no_front(kwargs):
    ds = syn.pure_noise(400, 200, seed=3, **kwargs)
    analysis = analyze(ds)
    assert len(analysis.fronts) == 0
    assert tuple(analysis.fronts.columns) == FRONT_COLUMNS


def test_steady_contact_gives_no_front():
    scene = syn.Scene(syn.ContactPatch(5e-3))
    ds, truth = syn.kymograph(scene, syn.frame_times(3e-3, CAMERA_DT), noise=0.08, seed=4)
    assert truth.fronts == ()
    analysis = analyze(ds)
    assert len(analysis.fronts) == 0
    assert {p.status for p in analysis.trajectories} <= {"stationary", "short"}


def test_front_leaving_the_window():
    ds, truth = single_wave(acceleration=2e4, x_range=(-3e-3, 8e-3))   # cut at x = -3 mm
    (row,) = analyze(ds).fronts.itertuples()
    (tf,) = truth.of("forward")
    assert tf.t_end < 1e-4 + 9e-3 / 20                                  # the truth is cut too
    assert row.t_end == pytest.approx(tf.t_end, abs=2 * CAMERA_DT)
    assert row.x_end == pytest.approx(-3e-3 + CAMERA_DX, abs=2 * CAMERA_DX)
    assert row.speed_at_exit == pytest.approx(truth_speeds(tf, row)[2], rel=0.02)


def test_nan_frames_and_uneven_times():
    times = syn.frame_times(1e-4 + 13e-3 / 20.0, CAMERA_DT, jitter=0.6, seed=5)
    nan_frames = np.arange(10, 60, 7)
    ds, truth = single_wave(acceleration=1.5e4, times=times, nan_frames=nan_frames, noise=0.05,
                            seed=6)
    analysis = analyze(ds)
    (row,) = analysis.fronts.itertuples()
    (tf,) = truth.of("forward")
    for got, want in zip((row.speed_mean, row.speed_max, row.speed_at_exit), truth_speeds(tf, row)):
        assert got == pytest.approx(want, rel=0.02)
    assert any("NaN frames" in note for note in analysis.notes)


@pytest.mark.parametrize("n_frames", [0, 1])
def test_empty_and_single_frame(n_frames):
    ds, _ = single_wave()
    analysis = analyze(ds.isel(time=slice(20, 20 + n_frames)))
    assert len(analysis.fronts) == 0
    assert tuple(analysis.fronts.columns) == FRONT_COLUMNS
    analysis.summary()


def test_no_front_in_window_after_sliding_start():
    ds, _ = single_wave()
    ds.attrs["sliding_start_time"] = float(ds["time"][-1]) + 1.0
    assert len(analyze(ds).fronts) == 0
    assert len(analyze(ds, t_min=0.0).fronts) == 1


def test_without_material_attributes_regimes_are_unknown():
    ds, truth = single_wave()
    for name in ("rayleigh_wave_speed", "shear_wave_speed", "longitudinal_wave_speed"):
        del ds.attrs[name]
    analysis = analyze(ds)
    (row,) = analysis.fronts.itertuples()
    assert row.regime == "unknown" and np.isnan(row.ratio_to_rayleigh)
    assert row.kind == "forward" and row.speed_mean == pytest.approx(20.0, rel=0.02)


def test_bad_input_is_a_user_error():
    ds, _ = single_wave()
    with pytest.raises(UserInputError, match="contact"):
        analyze(ds.drop_vars("contact"))
    with pytest.raises(UserInputError, match="unknown option"):
        analyze(ds, thresold=0.4)
    bad = ds.copy()
    bad["x"].attrs["units"] = "mm"
    with pytest.raises(UserInputError, match="SI units"):
        analyze(bad)
