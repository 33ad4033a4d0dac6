"""The JSON digest of an :class:`~detachwave.analysis.api.Analysis` (summary.json)."""
from __future__ import annotations

import dataclasses

import numpy as np

from detachwave._version import __version__
from detachwave.analysis.classify import KINDS


def _num(value):
    value = float(value)
    return value if np.isfinite(value) else None


def _kind_stats(fronts, kind: str) -> dict:
    rows = fronts[fronts["kind"] == kind]
    out = {"count": int(len(rows))}
    if len(rows):
        for column in ("speed_mean", "speed_max", "speed_at_exit", "ratio_to_rayleigh",
                       "ratio_to_shear", "ratio_to_longitudinal"):
            out[column] = {"median": _num(rows[column].median()), "min": _num(rows[column].min()),
                           "max": _num(rows[column].max())}
        out["regimes"] = {k: int(v) for k, v in rows["regime"].value_counts().items()}
    return out


def summarize(analysis) -> dict:
    """JSON-serialisable dict: fronts by kind, wave speeds, frequency, events, stick-slip, bias."""
    fronts = analysis.fronts
    return {
        "detachwave_version": __version__,
        "window": [_num(t) for t in analysis.window],
        "sliding_velocity": _num(analysis.sliding_velocity),
        "wave_speeds": analysis.speeds.as_dict(),
        "n_fronts": int(len(fronts)),
        "fronts_by_kind": {kind: _kind_stats(fronts, kind) for kind in KINDS},
        "frequency": analysis.frequency.summary() if analysis.frequency else None,
        "events": analysis.events.summary() if analysis.events else None,
        "stick_slip": analysis.stick_slip.summary() if analysis.stick_slip else None,
        "normal_force_bias": analysis.normal_force_bias,
        "options": dataclasses.asdict(analysis.options),
        "notes": list(analysis.notes),
    }
