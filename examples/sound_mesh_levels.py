"""The squeak's pitch against the front-crossing frequency at one mesh level (docs/sound.md).

Runs the quick sound demo's case (10 ms of sliding; ``detachwave.sound.commands.sound_demo_base``)
with the element size at the contact given on the command line, renders its sound and prints the
WAV's dominant frequency, the forward fronts' crossing frequency at x = 0, the peak of the normal
force's own spectrum (Welch, the sound's bin width) and the scratch signal's spectral peak::

    python examples/sound_mesh_levels.py 2e-4 runs/sound-0.2mm
    python examples/sound_mesh_levels.py 1e-4 runs/sound-0.1mm

About 1 min (0.2 mm) and 3 min (0.1 mm) on one free core. Runs against the installed package.
"""
from __future__ import annotations

import sys

import numpy as np
from scipy.signal import welch

import detachwave as dw
from detachwave.sound import render
from detachwave.sound.commands import sound_demo_base


def main(h: float, out: str) -> None:
    base = sound_demo_base(quick=True)
    base["geometry"]["element_size_contact"] = h
    base["output"]["kymograph_spacing"] = min(h, 2e-4)
    ds = dw.simulate(dw.load_config(base=base), out, progress=False, analyze=False, overwrite=True)
    a = dw.analyze(ds)
    summary = {"events": a.events.summary() if a.events is not None else None,
               "frequency": {"forward_front_frequency": a.frequency.front_mean}}
    sound = render(ds, summary=summary)
    t0, t1 = sound.metadata["analysis_window_s"]
    t = ds.time.values
    keep = (t >= t0) & (t <= t1)
    fs = 1 / np.median(np.diff(t[keep]))
    fn = ds.normal_force.values[keep]
    f, p = welch(fn - fn.mean(), fs=fs, nperseg=min(fn.size, int(fs / sound.analysis.resolution)))
    band = (f > 100) & (f < 20000)
    print(f"h = {h} m: dominant {sound.analysis.dominant_frequency:.0f} Hz ({sound.analysis.resolution:.0f} Hz bins), "
          f"forward fronts crossing x = 0 {a.frequency.front_mean:.0f} +- {a.frequency.front_uncertainty:.0f} Hz "
          f"({a.frequency.front_crossing_times.size} crossings), normal-force spectrum peak "
          f"{f[band][np.argmax(p[band])]:.0f} Hz, scratch spectral peak {a.frequency.spectral_peak:.0f} Hz, "
          f"steady window {t0 * 1e3:.2f}-{t1 * 1e3:.2f} ms")


if __name__ == "__main__":
    main(float(sys.argv[1]), sys.argv[2])
