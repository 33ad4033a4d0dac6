"""The squeak of a simulated run: the sound demo's quick config (coarse mesh, 10 ms of sliding).

Measured by hand (docs/sound.md), on the run's steady part (from event D, 6.62 ms, to 11.9 ms):
dominant frequency of the on-axis pressure 2977 Hz (one Welch segment, 189 Hz bins), forward
fronts crossing x = 0 at 2045 +- 393 Hz (20 crossings); the 50 ms sound demo: 2730 Hz against
1981 +- 140 Hz. The contact force of these runs is periodic at the stick-slip cycle (671 Hz in the
50 ms run, the scratch signal's spectral peak), the front crossings come at about its third
harmonic and the dipole's pressure (which weights the force spectrum by f) peaks at its fourth,
so the issue's "dominant frequency within 10 % of the crossing frequency" is not met.
"""
import math

import numpy as np
import pytest
from scipy.signal import welch

import detachwave as dw
from detachwave.sound import render
from detachwave.sound.commands import sound_demo_base

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    config = dw.load_config(base=sound_demo_base(quick=True))
    ds = dw.simulate(config, tmp_path_factory.mktemp("squeak") / "run", progress=False, analyze=False)
    analysis = dw.analyze(ds)
    summary = {"events": analysis.events.summary() if analysis.events is not None else None,
               "frequency": {"forward_front_frequency": analysis.frequency.front_mean}}
    return ds, render(ds, summary=summary), analysis


def test_the_wav_of_a_run_matches_an_independent_estimate_of_its_spectrum(run):
    """Reference: the normal force (times the same depth) linearly interpolated to 500 kHz,
    central differences (np.gradient), Welch at 500 kHz with the same bin width, no resampling.
    Dominant frequency within one bin; the pressure's mean square below 20 kHz within 5 % (the
    reference's central differences and linear interpolation lose up to ~2 % at 20 kHz with
    2 us frames; both PSDs are estimates over the same few segments)."""
    ds, sound, _ = run
    t0, t1 = sound.metadata["analysis_window_s"]
    depth = sound.metadata["force"]["depth_m"]
    fs = 500e3
    tu = np.arange(t0, t1, 1 / fs)
    force = np.interp(tu, ds.time.values, ds.normal_force.values) * depth
    p_ref = np.gradient(force, 1 / fs) / (4 * math.pi * 343.0 * 1.0)
    nper = int(round(fs / sound.analysis.resolution))
    f, psd = welch(p_ref - p_ref.mean(), fs=fs, window="hann", nperseg=min(nper, p_ref.size),
                   noverlap=min(nper, p_ref.size) // 2, detrend=False)
    band = (f >= 20) & (f <= 20000)
    f_ref = f[band][np.argmax(psd[band])]
    assert abs(sound.analysis.dominant_frequency - f_ref) <= sound.analysis.resolution, (
        sound.analysis.dominant_frequency, f_ref)
    a = sound.analysis
    ours = np.sum(a.psd[(a.frequency >= 20) & (a.frequency <= 20000)]) * a.resolution
    ref = np.sum(psd[band]) * (f[1] - f[0])
    assert ours == pytest.approx(ref, rel=0.05)


@pytest.mark.xfail(strict=True, reason="not met: measured dominant frequency 2977 Hz against front crossings "
                   "2045 Hz (+46 %) on this run, 2730 against 1981 Hz (+38 %) on the 50 ms sound demo; the "
                   "pressure peaks at a higher harmonic of the stick-slip cycle than the crossings "
                   "(module docstring, docs/sound.md)")
def test_the_dominant_frequency_is_the_front_crossing_frequency(run):
    _, sound, analysis = run
    crossing = analysis.frequency.front_mean
    assert abs(sound.analysis.dominant_frequency / crossing - 1) < 0.10
