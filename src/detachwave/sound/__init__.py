"""The squeak as sound: the far-field pressure of a run's fluctuating contact force (a compact
dipole, Curle's approximation), rendered to a calibrated 48 kHz WAV with its spectrum,
spectrogram, dominant frequency and levels in dB and dB(A) (docs/sound.md).

``detachwave sound RESULT.nc -o squeak.wav`` on the command line; in Python::

    from detachwave.sound import render
    sound = render("runs/demo/result.nc", distance=1.0)
    sound.write("squeak.wav")            # and squeak.json, the calibration and metadata
    print(sound.analysis.dominant_frequency, sound.analysis.spl_db, sound.analysis.spl_a_db)
"""
from detachwave.sound.dipole import (C0_AIR, OUTPUT_RATE, P_REF, ForceSeries, far_field_pressure,
                                     forces_from_arrays, read_forces)
from detachwave.sound.render import Sound, antialias_filter, read_wav, render, steady_window
from detachwave.sound.spectrum import Spectrum, spectrum
from detachwave.sound.weighting import a_weighting_db, a_weighting_gain

__all__ = ["C0_AIR", "OUTPUT_RATE", "P_REF", "ForceSeries", "Sound", "Spectrum", "a_weighting_db",
           "a_weighting_gain", "antialias_filter", "far_field_pressure", "forces_from_arrays",
           "read_forces", "read_wav", "render", "spectrum", "steady_window"]
