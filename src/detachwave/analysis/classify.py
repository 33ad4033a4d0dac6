"""The paper's three kinds of fronts and the regime of a speed against c_R, c_s, c_p.

Kinds (lab frame; ``d = sign(sliding_velocity)`` is the substrate's direction, +1 when unknown):

* ``forward`` (paper's marker 2): the front runs against the substrate (``v d < 0``): detachment
  moving in the direction of the elastomer's motion relative to the substrate, releasing stress;
* ``stick`` (marker 1): the front runs with the substrate (``v d > 0``) at a speed below
  ``split_speed``: a contact line carried by the stuck surface, speed close to |V|;
* ``rebound`` (marker 3): the front runs with the substrate faster than ``split_speed``: the
  reflection of a forward front running back.

``split_speed`` is the geometric mean ``sqrt(|V| c_R)`` when both are known (it sits a factor
sqrt(c_R/|V|), typically 2 to 4, away from both |V| and c_R), ``3 |V|`` without c_R,
``0.3 c_R`` without V, and 0 (every front with the substrate is a rebound) without either.

Regimes of a speed magnitude s: ``sub_rayleigh`` (s < c_R), ``rayleigh_to_shear`` (c_R <= s < c_s),
``intersonic`` (c_s <= s < c_p), ``supersonic`` (s >= c_p); ``unknown`` without wave speeds.
"""
from __future__ import annotations

import numpy as np

from detachwave.analysis.kymograph import CharacteristicSpeeds

KINDS = ("stick", "forward", "rebound")
REGIMES = ("sub_rayleigh", "rayleigh_to_shear", "intersonic", "supersonic")
UNKNOWN = "unknown"


def split_speed(sliding_velocity: float, speeds: CharacteristicSpeeds) -> float:
    """Speed (m/s) separating ``stick`` from ``rebound`` fronts (see the module docstring)."""
    v = abs(sliding_velocity) if np.isfinite(sliding_velocity) else np.nan
    c_r = speeds.rayleigh
    if np.isfinite(v) and v > 0 and np.isfinite(c_r):
        return float(np.sqrt(v * c_r))
    if np.isfinite(v) and v > 0:
        return 3.0 * v
    if np.isfinite(c_r):
        return 0.3 * c_r
    return 0.0


def front_kind(velocity: float, speed: float, sliding_velocity: float,
               speeds: CharacteristicSpeeds) -> str:
    """Kind of a front with signed mean velocity ``velocity`` and speed magnitude ``speed`` (m/s)."""
    direction = -1.0 if np.isfinite(sliding_velocity) and sliding_velocity < 0 else 1.0
    if velocity * direction < 0:
        return "forward"
    return "stick" if speed < split_speed(sliding_velocity, speeds) else "rebound"


def regime(speed: float, speeds: CharacteristicSpeeds) -> str:
    """Regime of a speed magnitude (m/s) against c_R, c_s, c_p; ``unknown`` if they are not known."""
    if not speeds.known or not np.isfinite(speed):
        return UNKNOWN
    bounds = np.array([speeds.rayleigh, speeds.shear, speeds.longitudinal])
    return REGIMES[int(np.searchsorted(bounds, abs(speed), side="right"))]


def speed_ratios(speed: float, speeds: CharacteristicSpeeds) -> tuple[float, float, float]:
    """``speed / c_R``, ``speed / c_s``, ``speed / c_p`` (NaN where a wave speed is unknown)."""
    return (speed / speeds.rayleigh, speed / speeds.shear, speed / speeds.longitudinal)
