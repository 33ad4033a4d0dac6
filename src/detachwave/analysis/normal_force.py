"""Distribution of the normal nodal force along the bottom (the paper's Fig. A1, claim 7).

For each snapshot (``end_of_indentation``, ``before_first_wave``), with ``f_i >= 0`` the normal
forces (the sign is flipped if they sum negative) at initial positions ``x_i``:

* ``centroid`` = sum f x / sum f (m), and ``first_moment`` = centroid / a, with ``a`` half the
  extent of the loaded nodes (``f > 1e-3 max f``): 0 for a symmetric distribution, +-1 when all
  load sits at one edge;
* ``asymmetry`` = sum |f(x) - f(-x)| / (2 sum f), with f(-x) linearly interpolated: 0 symmetric,
  1 fully one-sided;
* ``peak_x`` and ``peak_to_mean`` (peak force over the mean of the loaded nodes): the spike near
  the detachment origin before the first wave.
"""
from __future__ import annotations

import numpy as np
import xarray as xr

SNAPSHOTS = ("end_of_indentation", "before_first_wave")


def force_bias(x0: np.ndarray, force: np.ndarray) -> dict:
    """Symmetry measures (module docstring) of nodal forces ``force`` (n,) at ``x0`` (n,) m."""
    order = np.argsort(x0)
    x, f = np.asarray(x0, float)[order], np.asarray(force, float)[order]
    good = np.isfinite(f)
    x, f = x[good], f[good]
    total = f.sum()
    if x.size < 3 or total == 0:
        return {}
    f = f * np.sign(total)
    total = abs(total)
    loaded = f > 1e-3 * f.max()
    half = 0.5 * (x[loaded].max() - x[loaded].min())
    centroid = float(np.sum(f * x) / total)
    mirrored = np.interp(-x, x, f, left=0.0, right=0.0)
    k = int(np.argmax(f))
    return {"total": float(total), "centroid": centroid,
            "first_moment": centroid / half if half > 0 else 0.0,
            "asymmetry": float(np.sum(np.abs(f - mirrored)) / (2 * total)),
            "peak_x": float(x[k]), "peak_to_mean": float(f[k] / f[loaded].mean()),
            "loaded_half_width": float(half)}


def analyze_normal_force(ds: xr.Dataset) -> dict | None:
    """:func:`force_bias` per snapshot ``{name: {...}}``; None without ``node_normal_force``."""
    if "node_normal_force" not in ds.data_vars or "node_x0" not in ds.data_vars:
        return None
    da = ds["node_normal_force"]
    if "snapshot" not in da.dims:
        return None
    x0 = np.asarray(ds["node_x0"].values, float)
    out = {}
    for name in np.asarray(da["snapshot"].values).astype(str):
        bias = force_bias(x0, np.asarray(da.sel(snapshot=name).transpose(..., "node").values))
        if bias:
            out[name] = bias
    return out or None
