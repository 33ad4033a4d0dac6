"""The quantities a convergence study compares, measured on one run (:func:`level_metrics`):
used by :mod:`detachwave.sweep.converge` for its levels and by :mod:`detachwave.sweep.noise` for
their round-off reruns."""
from __future__ import annotations

import math

import numpy as np

# quantity -> (unit, description); the order of the tables
QUANTITIES = {
    "onset_time": ("s", "onset of the first forward front after the start of sliding"),
    "forward_speed_median": ("m/s", "median speed of the forward fronts"),
    "forward_speed_max": ("m/s", "speed of the fastest forward front (its mean speed)"),
    "rebound_speed_median": ("m/s", "median speed of the rebound fronts"),
    "front_frequency": ("Hz", "frequency of forward fronts crossing the scratch point x = 0"),
    "ft_fn_mean": ("1", "mean Ft/Fn over sliding after the ramp"),
    "slip_fraction_in_contact": ("1", "fraction of the tracked point's slip made in contact"),
    "contact_length_mean": ("m", "mean contact length over sliding after the ramp"),
}
# quantities compared by their absolute change (a fraction near 0 has no useful relative change)
ABSOLUTE = ("slip_fraction_in_contact",)


def number(value) -> float:
    """``value`` as a finite float, NaN when it is none (None, text, inf)."""
    try:
        value = float(value)
    except (TypeError, ValueError):
        return math.nan
    return value if math.isfinite(value) else math.nan


def level_metrics(ds, analysis, ramp_time: float, t_max: float) -> dict:
    """The quantities of one level (SI; :data:`QUANTITIES`) from its result and analysis."""
    t0 = float(ds.attrs.get("sliding_start_time", 0.0))
    fronts = analysis.fronts
    forward = fronts[fronts["kind"] == "forward"]
    rebound = fronts[fronts["kind"] == "rebound"]
    out = {"n_forward": int(len(forward)), "n_rebound": int(len(rebound)),
           "onset_time": float(forward["t_start"].min()) - t0 if len(forward) else math.nan,
           "forward_speed_median": float(forward["speed_mean"].median()) if len(forward) else math.nan,
           "forward_speed_max": float(forward["speed_mean"].max()) if len(forward) else math.nan,
           "rebound_speed_median": float(rebound["speed_mean"].median()) if len(rebound) else math.nan}
    freq = analysis.frequency
    out["front_frequency"] = number(freq.front_mean) if freq is not None else math.nan
    out["front_frequency_uncertainty"] = number(freq.front_uncertainty) if freq is not None else math.nan
    out["front_crossings"] = int(freq.front_crossing_times.size) if freq is not None else 0
    ss = analysis.stick_slip
    out["slip_fraction_in_contact"] = number(ss.fraction_in_contact) if ss is not None else math.nan
    time = np.asarray(ds["time"].values, float)
    keep = (time >= t0 + ramp_time) & (time <= t_max * (1 + 1e-12))
    ft = np.asarray(ds["tangential_force"].values, float)[keep]
    fn = np.asarray(ds["normal_force"].values, float)[keep]
    ok = np.isfinite(ft) & np.isfinite(fn) & (fn != 0)
    out["ft_fn_mean"] = float(np.mean(ft[ok] / fn[ok])) if ok.any() else math.nan
    length = np.asarray(ds["contact_length"].values, float)[keep]
    length = length[np.isfinite(length)]
    out["contact_length_mean"] = float(length.mean()) if length.size else math.nan
    for name in ("n_elements", "time_step", "n_steps", "wall_time"):
        out[name] = number(ds.attrs.get(name))
    return out
