"""Stick-slip of the tracked bottom point (the paper's Fig. 2b and claim 1).

The point's *slip* is its motion relative to the substrate, ``s(t) = u_x(t) - u_sub(t)``. Over
each frame interval the slip increment ``|s_{k+1} - s_k|`` counts as *in contact* when the
point's status is stick or slip (1 or 2) at both ends of the interval, as *detached* otherwise.
The claim "the point never slips while in contact" reads ``fraction_in_contact`` close to 0.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import xarray as xr

STATUS_NAMES = {0: "open", 1: "stick", 2: "slip"}
NEEDED = ("tracked_ux", "tracked_status", "substrate_displacement")


@dataclass(frozen=True)
class StickSlip:
    """Slip bookkeeping of the tracked point (lengths in m).

    Attributes
    ----------
    slip_total, slip_in_contact : float
        Summed |slip increments|, all and in contact.
    fraction_in_contact : float
        ``slip_in_contact / slip_total`` (NaN when there is no slip).
    time_fraction : dict
        Fraction of the frames in each status (open, stick, slip).
    """

    slip_total: float
    slip_in_contact: float
    fraction_in_contact: float
    time_fraction: dict

    def summary(self) -> dict:
        f = self.fraction_in_contact
        return {"slip_total": self.slip_total, "slip_in_contact": self.slip_in_contact,
                "fraction_in_contact": float(f) if np.isfinite(f) else None,
                "time_fraction": self.time_fraction}


def slip_fraction(ux: np.ndarray, substrate: np.ndarray, status: np.ndarray) -> StickSlip:
    """Slip split by contact status; arrays of shape (T,) (m, m, 0/1/2), NaN-free."""
    slip = np.abs(np.diff(ux - substrate))
    in_contact = (status[:-1] > 0) & (status[1:] > 0)
    total = float(slip.sum())
    inside = float(slip[in_contact].sum())
    counts = {name: float(np.mean(status == code)) for code, name in STATUS_NAMES.items()}
    return StickSlip(total, inside, inside / total if total > 0 else np.nan, counts)


def analyze_stick_slip(ds: xr.Dataset, t_min: float | None = None,
                       t_max: float | None = None) -> StickSlip | None:
    """:func:`slip_fraction` of the tracked point for ``t_min <= t <= t_max`` (s); None if data
    are absent."""
    if any(name not in ds.data_vars for name in NEEDED):
        return None
    time = np.asarray(ds["time"].values, float)
    arrays = [np.asarray(ds[name].values, float) for name in NEEDED]
    keep = ((time >= (-np.inf if t_min is None else t_min)) & (time <= (np.inf if t_max is None else t_max))
            & np.all(np.isfinite(arrays), axis=0))
    if np.count_nonzero(keep) < 2:
        return None
    ux, status, substrate = (a[keep] for a in arrays)
    return slip_fraction(ux, substrate, np.rint(status).astype(int))
