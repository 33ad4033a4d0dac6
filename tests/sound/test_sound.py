"""The squeak as sound (detachwave.sound) against independent truths: the point dipole's closed
form, the IEC 61672-1 table of the A weighting, the anti-aliasing filter's own response, and
known tones in a synthetic force. Synthetic data only (seconds)."""
import json
import math
import wave

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402
import pytest  # noqa: E402
import xarray as xr  # noqa: E402
from scipy.signal import find_peaks  # noqa: E402

from detachwave.cli import main  # noqa: E402
from detachwave.errors import UserInputError  # noqa: E402
from detachwave.sound import (a_weighting_db, antialias_filter, forces_from_arrays, read_wav,  # noqa: E402
                              render, spectrum)
from detachwave.sound.dipole import derivative_gain_error, read_forces  # noqa: E402
from detachwave.sound.render import (DESIGN_ATTENUATION, repeat_with_crossfades,  # noqa: E402
                                     resample_to_output, steady_window)

C0, R = 343.0, 1.0
FS = 1.0e6                      # Hz, a run's frame rate (1 us frames)


def tone_force(f, amplitude, duration=0.5, rate=FS):
    t = np.arange(0, duration, 1 / rate)
    return t, amplitude * np.sin(2 * np.pi * f * t)


def interior(sound, margin=0.01):
    """The pressure away from the ends (the filter's half-length and the fades)."""
    n = int(margin * sound.rate)
    return sound.pressure[n:-n]


# --- the dipole's closed form -------------------------------------------------------------

@pytest.mark.parametrize("f", [250.0, 1000.0, 5000.0, 15000.0])
def test_a_tone_on_the_axis_has_the_dipole_level(f):
    """F = F0 sin(2 pi f t) normal to the contact, listener on the normal at r:
    p_rms = 2 pi f F0 / (4 pi c0 r sqrt 2). Error budget: the filter's passband ripple (measured
    on its taps), the spline derivative's gain error (theta**4/180 with theta = 2 pi f h, below
    1e-6 here), and the rms of a sine over a window that is not a whole number of periods
    (relative error <= 1/(4 pi f T))."""
    F0 = 2.0
    t, F = tone_force(f, F0)
    sound = render(None, forces=forces_from_arrays(t, force_normal=F), distance=R, c0=C0)
    p = interior(sound)
    expected = 2 * math.pi * f * F0 / (4 * math.pi * C0 * R * math.sqrt(2))
    ripple = sound.metadata["resampling"]["filter"]["passband_ripple"]
    theta = 2 * math.pi * f / FS
    tol = ripple + theta ** 4 / 180 + 1 / (4 * math.pi * f * p.size / sound.rate) + 1e-9
    measured = float(np.sqrt(np.mean(p ** 2)))
    assert abs(measured / expected - 1) <= tol, (measured, expected, tol)
    # the level in dB re 20 uPa from the same closed form (the analysed window is the whole record,
    # its ends included: the filter's start-up over ~0.7 ms of 500 ms bounds the error)
    assert abs(sound.analysis.spl_db - 20 * math.log10(expected / 20e-6)) < 0.02


def test_the_angle_projects_the_force_and_the_level_falls_as_one_over_r():
    f, F0 = 2000.0, 1.0
    t, F = tone_force(f, F0, duration=0.2)
    forces = forces_from_arrays(t, force_x=F)                     # a tangential force only
    on_axis = render(None, forces=forces, distance=1.0)
    at_60 = render(None, forces=forces, distance=1.0, angle_deg=60.0)
    far = render(None, forces=forces, distance=4.0, angle_deg=90.0)
    rms = lambda s: float(np.sqrt(np.mean(interior(s) ** 2)))   # noqa: E731
    expected = 2 * math.pi * f * F0 / (4 * math.pi * C0 * math.sqrt(2))
    assert rms(on_axis) < 1e-9 * expected                        # n . F = 0 on the normal
    assert rms(at_60) == pytest.approx(expected * math.sin(math.radians(60)), rel=1e-3)
    assert rms(far) == pytest.approx(expected / 4.0, rel=1e-3)
    assert far.metadata["listener"]["delay_s"] == pytest.approx(4.0 / C0)


# --- known tones and a chirp in a synthetic force ------------------------------------------

TONES = (440.0, 1800.0, 4700.0, 11000.0)        # Hz


@pytest.fixture(scope="module")
def synthetic_wav(tmp_path_factory):
    """Four tones whose dipole pressures are equal (F_k ~ 1/f_k), a weaker chirp 2-8 kHz, and a
    30 kHz tone that the 48 kHz rendering must remove; written to a WAV and read back."""
    t = np.arange(0, 1.0, 1 / FS)
    F = sum((0.5 * 1000.0 / f) * np.sin(2 * np.pi * f * t + k) for k, f in enumerate(TONES))
    k_chirp = (8000.0 - 2000.0) / t[-1]
    F = F + 0.02 * np.sin(2 * np.pi * (2000.0 * t + 0.5 * k_chirp * t ** 2))
    F = F + 0.5 * np.sin(2 * np.pi * 30000.0 * t)
    sound = render(None, forces=forces_from_arrays(t, force_normal=F))
    path = tmp_path_factory.mktemp("sound") / "synthetic.wav"
    sound.write(path)
    return sound, path


def test_the_wav_spectrum_peaks_at_the_known_tones_within_one_bin(synthetic_wav):
    sound, path = synthetic_wav
    rate, counts, info, scale = read_wav(path)
    assert rate == 48000
    p = counts * scale
    a = spectrum(p[480:-480], rate)
    peaks, _ = find_peaks(a.psd)
    strongest = peaks[np.argsort(a.psd[peaks])[::-1][:len(TONES)]]
    found = np.sort(a.frequency[strongest])
    for f_true, f_found in zip(TONES, found):
        assert abs(f_found - f_true) <= a.resolution, (f_true, f_found, a.resolution)
    # the 30 kHz force tone, whose dipole pressure would be 68x the audible tones', is gone: above
    # 24 kHz nothing can be represented, and its alias (18 kHz) is below the noise of 16-bit PCM
    k18 = np.argmin(abs(a.frequency - 18000.0))
    tone_level = a.psd[strongest].min()
    assert a.psd[k18 - 2:k18 + 3].max() < tone_level * 10 ** (-DESIGN_ATTENUATION / 10 + 2)


def test_the_wav_is_calibrated_in_pascals_and_marked(synthetic_wav):
    sound, path = synthetic_wav
    rate, counts, info, scale = read_wav(path)
    side = json.loads(path.with_suffix(".json").read_text())
    assert side["wav"]["pascal_per_count"] == pytest.approx(scale, rel=1e-8)
    # the 16-bit file against the float pressure: within the quantisation step (+ edge fades)
    n = int(0.01 * rate)
    err = counts[n:-n] * scale - sound.pressure[n:-n]
    assert np.max(np.abs(err)) <= 0.5 * scale * (1 + 1e-9)
    assert np.max(np.abs(counts)) == round(10 ** (-1 / 20) * 32767)
    assert "pascal_per_count=" in info["ICMT"] and "REPEATED" not in info["ICMT"]
    with wave.open(str(path)) as w:                       # a plain WAV for the standard library
        assert (w.getnchannels(), w.getsampwidth(), w.getframerate()) == (1, 2, 48000)


# --- the A weighting against IEC 61672-1 ------------------------------------------------------

# IEC 61672-1:2013 Table 3 (nominal frequency, A weighting in dB, given to 0.1 dB), computed by
# the standard at the exact base-10 frequencies 1000 * 10**(n/10)
IEC_TABLE = ((31.5, -15, -39.4), (63, -12, -26.2), (125, -9, -16.1), (250, -6, -8.6), (500, -3, -3.2),
             (1000, 0, 0.0), (2000, 3, 1.2), (4000, 6, 1.0), (8000, 9, -1.1), (16000, 12, -6.6))


def test_a_weighting_matches_the_iec_61672_table():
    exact = np.array([1000.0 * 10 ** (n / 10) for _, n, _ in IEC_TABLE])
    table = np.array([a for _, _, a in IEC_TABLE])
    deviation = np.abs(a_weighting_db(exact) - table)
    assert deviation.max() <= 0.05 + 1e-9, deviation        # the table's rounding to 0.1 dB
    assert a_weighting_db(1000.0) == 0.0


def test_dba_of_tones_is_their_level_plus_the_weighting():
    """L_A - L_p of a tone is A(f). The PSD spreads a tone over the Hann window's spectral
    window, whose power has the second moment df**2/3 (df the bin width); where the weighting
    grows as A**2 ~ f**n the weighted power is then high by n(n-1)/6 (df/f)**2 (a second-order
    Taylor term); n from the IEC table's slope (63 -> 125 Hz: 10.1 dB over log10(125/63): n = 3.4;
    flat within 0.3 dB/octave above 1 kHz: n < 0.1)."""
    for f, n in ((100.0, 10.1 / 10 / math.log10(125 / 63)), (1000.0, 0.1), (6300.0, 0.1)):
        t, F = tone_force(f, 1.0, duration=0.5)
        s = render(None, forces=forces_from_arrays(t, force_normal=F))
        df = s.analysis.resolution
        tol = 10 * math.log10(1 + abs(n * (n - 1)) / 6 * (df / f) ** 2) + 0.002   # + Welch vs time rms
        assert s.analysis.spl_a_db - s.analysis.spl_db == pytest.approx(float(a_weighting_db(f)), abs=tol)
        assert abs(s.analysis.dominant_frequency - f) <= s.analysis.resolution


# --- the resampling filter ---------------------------------------------------------------------

def test_resampling_keeps_a_tone_within_the_ripple_and_removes_one_above_24_khz():
    rate = 21 * 48000.0
    filt = antialias_filter(rate)
    assert filt.stopband_attenuation_db >= 80.0
    assert filt.passband_ripple <= 1e-4
    t = np.arange(0, 0.2, 1 / rate)
    n = int(0.01 * 48000)
    for f in (1000.0, 12000.0, 19900.0):
        out, _ = resample_to_output(np.sin(2 * np.pi * f * t), rate, 21)
        tt = np.arange(out.size) / 48000.0
        basis = np.column_stack([np.cos(2 * np.pi * f * tt), np.sin(2 * np.pi * f * tt)])[n:-n]
        amp = np.hypot(*np.linalg.lstsq(basis, out[n:-n], rcond=None)[0])
        assert abs(amp - 1) <= filt.passband_ripple + 1e-6, (f, amp)
    for f in (24500.0, 30000.0, 100000.0):
        out, _ = resample_to_output(np.sin(2 * np.pi * f * t), rate, 21)
        attenuation = -20 * math.log10(np.sqrt(2 * np.mean(out[n:-n] ** 2)))
        assert attenuation >= filt.stopband_attenuation_db - 0.5, (f, attenuation)


def test_the_spline_derivative_on_the_solver_s_uneven_frames():
    """Frames at the first step past each 1 us mark, steps of 0.91 us (as a real run): the
    derivative's gain at 20 kHz is exact to 1e-4."""
    dt = 0.9105e-6
    steps = np.arange(0, 0.02, dt)
    marks = np.unique(np.searchsorted(steps, np.arange(0, 0.0199, 1e-6)))
    assert abs(derivative_gain_error(steps[marks], 20000.0)) < 1e-4


# --- the steady part, repeated -----------------------------------------------------------------

def test_repeated_copies_keep_the_level_and_are_marked(tmp_path):
    rng = np.random.default_rng(0)
    seg = rng.normal(size=4800)                     # 0.1 s of noise (no phase across junctions)
    out, junctions, xfade = repeat_with_crossfades(seg, 48000.0, 2.0)
    assert out.size == 96000 and len(junctions) >= 19
    assert xfade == pytest.approx(0.01)
    # equal-power crossfades: the level of incoherent copies stays (within the noise of its estimate)
    assert np.sqrt(np.mean(out[4800:-4800] ** 2)) == pytest.approx(np.sqrt(np.mean(seg ** 2)), rel=0.03)


def run_like(duration=0.012, f=3000.0, slide_start=0.004):
    """A result-like dataset (2D units, N/m) with a tone in the normal force from the sliding
    start on, and the attributes a run has."""
    t = np.arange(0, duration, 1e-6)
    on = t >= slide_start
    fn = 1000.0 + 50.0 * np.sin(2 * np.pi * f * t) * on
    ds = xr.Dataset({"normal_force": ("time", fn, {"units": "N m-1"}),
                     "tangential_force": ("time", 0.7 * fn, {"units": "N m-1"}),
                     "contact_length": ("time", np.full_like(t, 0.0095), {"units": "m"})},
                    coords={"time": ("time", t, {"units": "s"})},
                    attrs={"sliding_start_time": slide_start, "dimension": 2,
                           "config": "[loading]\nramp_time = 0.0001\n"})
    return ds


def test_repeat_to_renders_the_steady_part_marked_in_the_files(tmp_path):
    ds = run_like()
    window = steady_window(ds, {"A": 0.005, "D": None})
    assert window.start == pytest.approx(0.005) and "event A" in window.rule
    assert "ramp" in steady_window(ds, None).rule
    s = render(ds, repeat_to=1.0)
    assert s.repeated and s.pressure.size == 48000
    path = tmp_path / "rep.wav"
    s.write(path)
    rate, counts, info, scale = read_wav(path)
    assert "REPEATED" in info["INAM"] and "REPEATED" in info["ICMT"]
    side = json.loads(path.with_suffix(".json").read_text())
    assert side["repeated"] is True and side["repeat"]["duration_s"] == 1.0
    assert side["force"]["depth_m"] == pytest.approx(0.0095)
    # 2D: 50 N/m x 9.5 mm = 0.475 N at 3 kHz on the axis
    expected = 2 * math.pi * 3000.0 * 0.475 / (4 * math.pi * C0 * math.sqrt(2))
    assert s.analysis.p_rms == pytest.approx(expected, rel=0.02)
    from detachwave.sound.figures import write_figures
    for p in write_figures(s, tmp_path / "rep"):
        assert p.stat().st_size > 10000


# --- bad input ---------------------------------------------------------------------------------

def test_bad_input_is_a_user_error(tmp_path, capsys):
    ds = run_like()
    good = tmp_path / "result.nc"
    ds.to_netcdf(good, engine="h5netcdf")
    no_force = tmp_path / "kymo.nc"
    ds.drop_vars(["normal_force", "tangential_force"]).to_netcdf(no_force, engine="h5netcdf")
    with pytest.raises(UserInputError, match="normal_force"):
        read_forces(xr.open_dataset(no_force, engine="h5netcdf"), source=str(no_force))
    cases = [
        ([str(no_force), "-o", str(tmp_path / "a.wav")], "no contact force history"),
        ([str(good), "-o", str(tmp_path / "b.wav"), "--distance", "-1"], "--distance"),
        ([str(good), "-o", str(tmp_path / "c.wav"), "--depth", "0"], "--depth"),
        ([str(good), "-o", str(tmp_path / "d.mp3")], ".wav"),
        ([str(tmp_path / "missing.nc"), "-o", str(tmp_path / "e.wav")], "no such file"),
        ([str(good), "-o", "/proc/f.wav"], "cannot be written"),
        ([str(good), "-o", str(tmp_path / "g.wav"), "--repeat-to", "-2"], "--repeat-to"),
        ([str(good), "-o", str(tmp_path / "h.wav"), "--angle", "200"], "--angle"),
    ]
    for args, words in cases:
        assert main(["sound", *args]) == 2, args
        err = capsys.readouterr().err
        assert words in err and "Traceback" not in err, (args, err)
    out = tmp_path / "ok.wav"
    assert main(["sound", str(good), "-o", str(out), "--no-figures"]) == 0
    capsys.readouterr()
    assert main(["sound", str(good), "-o", str(out), "--no-figures"]) == 2     # exists
    assert "--overwrite" in capsys.readouterr().err
    assert main(["sound", str(good), "-o", str(out), "--no-figures", "--overwrite"]) == 0


# --- figures and 3D ------------------------------------------------------------------------------

def outside(fig) -> list[str]:
    """Artists whose rendered extent leaves the figure (1 px tolerance; as tests/test_figures.py)."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    W, H = fig.bbox.width, fig.bbox.height
    boxes = [(f"axes {k}", ax.get_tightbbox(renderer)) for k, ax in enumerate(fig.axes)]
    return [name for name, b in boxes if b.x0 < -1 or b.y0 < -1 or b.x1 > W + 1 or b.y1 > H + 1]


@pytest.mark.parametrize("repeat", [None, 0.5])
def test_figures_are_not_clipped_and_label_symbols_with_units(repeat, tmp_path):
    from detachwave.plot.save import new_figure
    from detachwave.sound.figures import plot_spectrum, plot_waveform_and_spectrogram, write_figures
    s = render(run_like(), repeat_to=repeat)
    fig = new_figure((6.4, 4.4))
    ax = plot_spectrum(s, fig.subplots())
    assert outside(fig) == []
    assert ax.get_xlabel() == "frequency $f$ (Hz)" and "dB re (20 µPa)²/Hz" in ax.get_ylabel()
    assert "audible band 20 Hz–20 kHz" in [t.get_text() for t in ax.get_legend().get_texts()]
    fig = plot_waveform_and_spectrogram(s, new_figure((6.4, 5.6)))
    assert outside(fig) == []
    labels = [a.get_ylabel() for a in fig.axes]
    assert "pressure $p$ (Pa)" in labels and "frequency $f$ (Hz)" in labels
    assert fig.axes[1].get_xlabel() == "time at the listener $t$ (ms)"
    assert ("repeated" in fig.axes[0].get_title()) == (repeat is not None)
    paths = write_figures(s, tmp_path / "sq", "svg")
    assert [p.suffix for p in paths] == [".svg", ".svg"]


def test_3d_forces_are_used_as_newtons_and_the_azimuth_picks_f_y():
    f = 2500.0
    t = np.arange(0, 0.1, 1e-6)
    wave_y = np.sin(2 * np.pi * f * t)
    ds = xr.Dataset({"normal_force": ("time", np.full_like(t, 8.0), {"units": "N"}),
                     "tangential_force": ("time", np.full_like(t, 5.0), {"units": "N"}),
                     "tangential_force_y": ("time", wave_y, {"units": "N"})},
                    coords={"time": t})
    forces = read_forces(ds)
    assert forces.dim == 3 and forces.depth is None
    along_y = render(ds, angle_deg=90.0, azimuth_deg=90.0)
    along_x = render(ds, angle_deg=90.0, azimuth_deg=0.0)
    expected = 2 * math.pi * f / (4 * math.pi * C0 * math.sqrt(2))
    assert float(np.sqrt(np.mean(interior(along_y) ** 2))) == pytest.approx(expected, rel=1e-3)
    assert float(np.sqrt(np.mean(interior(along_x) ** 2))) < 1e-6 * expected
