"""Scratch-point frequency: event rate and spectral peak within 2 % of the known train period."""
import numpy as np
import pytest

from analysis_helpers import CAMERA_DT, CAMERA_DX, SPEEDS
from detachwave.analysis import analyze, synthetic as syn
from detachwave.analysis.frequency import detachment_events, mean_frequency, spectral_peak

PERIOD = 0.8e-3


def trains(rebound_speed=None, n_cycles=24, jitter=0.0):
    scene = syn.wave_cycles(n_cycles=n_cycles, period=PERIOD, sliding_velocity=1.0,
                            forward_speed=18.0, forward_acceleration=1e4,
                            rebound_speed=rebound_speed, half_width=4e-3, delay=0.1e-3)
    times = syn.frame_times(n_cycles * PERIOD, CAMERA_DT, jitter=jitter, seed=7)
    return syn.kymograph(scene, times, dx=CAMERA_DX, speeds=SPEEDS, noise=0.05, seed=8)


def test_event_times_interpolate_the_crossing():
    t = np.linspace(0, 1, 11)
    c = np.array([1, 1, 1, 0.8, 0.2, 0, 0, 1, 1, 0, 0], float)
    np.testing.assert_allclose(detachment_events(t, c), [0.35, 0.85])


def test_mean_frequency_and_standard_error():
    f, err = mean_frequency(np.array([0.0, 1.0, 2.1, 2.9]))
    assert f == pytest.approx(1 / np.mean([1.0, 1.1, 0.8]))
    assert err == pytest.approx(f ** 2 * np.std([1.0, 1.1, 0.8], ddof=1) / np.sqrt(3))
    assert np.isnan(mean_frequency(np.array([0.0, 1.0]))[0])


def test_spectral_peak_of_a_sine_on_uneven_times():
    t = np.sort(np.random.default_rng(0).uniform(0, 0.02, 4000))
    _, _, peak, resolution = spectral_peak(t, np.sin(2 * np.pi * 1234.0 * t))
    assert peak == pytest.approx(1234.0, rel=0.005) and resolution == pytest.approx(50, rel=0.01)


@pytest.mark.parametrize("jitter", [0.0, 0.5])
def test_one_front_per_cycle_both_methods_agree_with_the_period(jitter):
    ds, truth = trains(jitter=jitter)
    frequency = analyze(ds).frequency
    assert frequency.source == "scratch_contact"
    assert frequency.event_times.size == truth.scratch_crossings.size
    for f in (frequency.mean, frequency.spectral_peak, frequency.front_mean):
        assert f == pytest.approx(1 / PERIOD, rel=0.02)
    assert frequency.consistent and frequency.events_per_cycle == 1


def test_forward_and_rebound_count_twice_at_the_scratch_point():
    ds, truth = trains(rebound_speed=45.0)
    frequency = analyze(ds).frequency
    assert frequency.mean == pytest.approx(2 / PERIOD, rel=0.02)       # two detachments a cycle
    assert frequency.spectral_peak == pytest.approx(1 / PERIOD, rel=0.02)
    assert frequency.front_mean == pytest.approx(1 / PERIOD, rel=0.02)  # forward fronts only
    assert frequency.events_per_cycle == 2 and not frequency.consistent


def test_kymograph_column_stands_in_for_a_missing_scratch_signal():
    ds, _ = trains(n_cycles=12)
    frequency = analyze(ds.drop_vars("scratch_contact")).frequency
    assert frequency.source.startswith("contact at x")
    assert frequency.mean == pytest.approx(1 / PERIOD, rel=0.02)
