"""The events A, B, C, D of the paper's Fig. 3c, from the fronts and the tangential force.

For the first train of fronts after the start of sliding (``F`` is the tangential force times
``sign(sliding_velocity)``, so the drag of the substrate counts positive):

* **A**: the start of the first ``forward`` front (paper's marker 2);
* the window of the train runs from A to the first ``stick`` front that starts after the first
  forward front has ended (the new stick phase), or to the end of the record;
* ``F_lo`` is the least force in the window (at ``t_lo``), ``F_hi`` the greatest between A and
  ``t_lo``, and ``drop = F_hi - F_lo``;
* **B** (end of the plateau): the last time before ``t_lo`` with ``F >= F_hi - 0.1 drop``;
* **C** (drop finished, equilibrium): the first time after B with ``F <= F_lo + 0.1 drop``;
* **D** (a new stick front (1) begins): the start of the first ``stick`` front at or after C
  (NaN if there is none).

The 10 % criterion makes B and C robust to noise; it places them 10 % of the drop inside the
ramp (for a linear drop lasting ``tau``, B late and C early by ``0.1 tau``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

LEVEL = 0.1


@dataclass(frozen=True)
class ForceEvents:
    """Times (s) of A, B, C, D (NaN where not found) and the force levels (N/m in 2D, N in 3D)."""

    A: float
    B: float
    C: float
    D: float
    plateau_force: float
    equilibrium_force: float

    def summary(self) -> dict:
        return {k: (float(v) if np.isfinite(v) else None) for k, v in self.__dict__.items()}


def _window_end(fronts: pd.DataFrame, first_forward_end: float, t_last: float) -> float:
    stick = fronts[(fronts["kind"] == "stick") & (fronts["t_start"] > first_forward_end)]
    return float(stick["t_start"].min()) if len(stick) else t_last


def locate_events(time: np.ndarray, tangential_force: np.ndarray, fronts: pd.DataFrame,
                  sliding_velocity: float = 1.0) -> ForceEvents | None:
    """Events A-D (module docstring); None without a forward front or a force history.

    Parameters
    ----------
    time : ndarray, shape (T,)
        Times (s), increasing, NaN-free.
    tangential_force : ndarray, shape (T,)
        Tangential force on the elastomer.
    fronts : DataFrame
        The fronts table (columns of fronts.csv).
    """
    forward = fronts[fronts["kind"] == "forward"].sort_values("t_start")
    if len(forward) == 0 or time.size < 3:
        return None
    sign = -1.0 if np.isfinite(sliding_velocity) and sliding_velocity < 0 else 1.0
    force = sign * np.asarray(tangential_force, float)
    a = float(forward["t_start"].iloc[0])
    end = _window_end(fronts, float(forward["t_end"].iloc[0]), float(time[-1]))
    window = np.nonzero((time >= a) & (time <= end))[0]
    if window.size < 3:
        return ForceEvents(a, np.nan, np.nan, np.nan, np.nan, np.nan)
    k_lo = window[int(np.argmin(force[window]))]
    f_lo = force[k_lo]
    f_hi = force[window[0]:k_lo + 1].max()
    drop = f_hi - f_lo
    if drop <= 0:
        return ForceEvents(a, np.nan, np.nan, np.nan, f_hi, f_lo)
    high = np.nonzero(force[window[0]:k_lo + 1] >= f_hi - LEVEL * drop)[0]
    k_b = window[0] + int(high[-1])
    low = np.nonzero(force[k_b:window[-1] + 1] <= f_lo + LEVEL * drop)[0]
    c = float(time[k_b + int(low[0])])
    stick = fronts[(fronts["kind"] == "stick") & (fronts["t_start"] >= c)]
    d = float(stick["t_start"].min()) if len(stick) else np.nan
    return ForceEvents(a, float(time[k_b]), c, d, float(f_hi), float(f_lo))
