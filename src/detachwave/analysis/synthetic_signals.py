"""Synthetic force histories, tracked-point motion and nodal forces to go with
:mod:`detachwave.analysis.synthetic` kymographs (all return a new Dataset; SI units).

* :func:`add_force_history`: tangential force with the shape of the paper's Fig. 3c (rise to A,
  plateau A-B, linear drop B-C, equilibrium C-D) from given event times;
* :func:`add_tracked_point`: the bottom point at ``x = 0`` sticks while the scratch point is in
  contact and slips back (relative rate ``open_slip_rate`` x |V|) while detached, lifting by
  ``lift``; ``contact_slip_rate`` adds slip while in contact;
* :func:`add_normal_force_snapshots`: Hertz-like nodal forces, symmetric after indentation and
  tilted by ``bias`` with a spike before the first wave.
"""
from __future__ import annotations

import numpy as np
import xarray as xr


def add_force_history(ds: xr.Dataset, events: list[tuple[float, float, float, float]], *,
                      equilibrium: float = 1.0, plateau: float = 2.0, normal: float = 10.0,
                      noise: float = 0.0, seed: int | None = None, t_rise: float | None = None
                      ) -> xr.Dataset:
    """Add ``tangential_force`` and ``normal_force`` (N/m) with cycles ``(A, B, C, D)`` (s).

    The force rises linearly from ``t_rise`` (default the first frame) and from each D to the
    next A, stays at ``plateau`` from A to B, falls linearly to ``equilibrium`` at C and stays
    there until D.
    """
    time = ds["time"].values
    knots_t, knots_f = [time[0] if t_rise is None else t_rise], [equilibrium]
    for a, b, c, d in events:
        knots_t += [a, b, c, d]
        knots_f += [plateau, plateau, equilibrium, equilibrium]
    force = np.interp(time, knots_t, knots_f)
    rng = np.random.default_rng(seed)
    if noise:
        force = force + rng.normal(0.0, noise, force.shape)
    attrs = {"units": "N/m", "long_name": "tangential force"}
    return ds.assign(tangential_force=("time", force, attrs),
                     normal_force=("time", normal + 0.0 * force,
                                   {"units": "N/m", "long_name": "normal force"}))


def add_tracked_point(ds: xr.Dataset, *, open_slip_rate: float = 1.0,
                      contact_slip_rate: float = 0.0, lift: float = 0.1e-3) -> xr.Dataset:
    """Add ``tracked_ux``, ``tracked_uy``, ``tracked_status`` and ``substrate_displacement`` (m)
    driven by ``scratch_contact`` (in contact where >= 0.5; status 1 stick, or 2 slip when
    ``contact_slip_rate > 0``)."""
    time = ds["time"].values
    v = float(ds.attrs["sliding_velocity"])
    in_contact = np.nan_to_num(ds["scratch_contact"].values) >= 0.5
    dt = np.diff(time, prepend=time[0])
    rate = np.where(in_contact, contact_slip_rate, open_slip_rate) * abs(v)
    slip = np.cumsum(rate * dt) * np.sign(v)
    substrate = v * (time - time[0])
    status = np.where(in_contact, 2 if contact_slip_rate > 0 else 1, 0)

    def var(values, name, units="m"):
        return ("time", values, {"units": units, "long_name": name})
    return ds.assign(tracked_ux=var(substrate - slip, "tangential displacement of the tracked point"),
                     tracked_uy=var(np.where(in_contact, 0.0, lift),
                                    "vertical displacement of the tracked point"),
                     tracked_status=var(status.astype(float), "status of the tracked point", "1"),
                     substrate_displacement=var(substrate, "substrate displacement"))


def add_normal_force_snapshots(ds: xr.Dataset, *, half_width: float = 5e-3, n_nodes: int = 121,
                               total: float = 100.0, bias: float = 0.4,
                               spike_x: float | None = -4.5e-3, spike: float = 3.0) -> xr.Dataset:
    """Add ``node_x0`` (m) and ``node_normal_force(snapshot, node)`` (N/m): a Hertz profile
    ``sqrt(1 - x^2/a^2)``, and before the first wave the same times ``1 + bias x / a`` plus a
    spike of ``spike`` times the local value at the node nearest ``spike_x``. Without the spike
    the biased profile's normalised first moment is ``bias / 4``."""
    x0 = np.linspace(-1.5 * half_width, 1.5 * half_width, n_nodes)
    hertz = np.sqrt(np.clip(1.0 - (x0 / half_width) ** 2, 0.0, None))
    hertz *= total / hertz.sum()
    biased = hertz * (1.0 + bias * x0 / half_width)
    if spike_x is not None:
        k = int(np.argmin(np.abs(x0 - spike_x)))
        biased[k] *= 1.0 + spike
    return ds.assign_coords(snapshot=("snapshot", ["end_of_indentation", "before_first_wave"])).assign(
        node_x0=("node", x0, {"units": "m", "long_name": "initial position of the bottom node"}),
        node_normal_force=(("snapshot", "node"), np.stack([hertz, biased]),
                           {"units": "N/m", "long_name": "normal nodal force"}))
