"""Figures of the analysis (the paper's Figs. 2b, 3a-c, 4c, A1). Each takes ``ax=None`` (a new
figure when None) and returns the Axes; labels and units come from the data's attributes. Display
units: x in mm, t in ms, speeds in m/s (1 m/s = 1 mm/ms, so reference slopes read directly)."""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")  # noqa: E402  (batch figures; never plt.show())
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402

from detachwave.analysis.kymograph import label_from_attrs, substrate_direction  # noqa: E402

KIND_COLOURS = {"stick": "tab:blue", "forward": "tab:red", "rebound": "tab:green"}
STATUS_COLOURS = {0: ("open", "0.6"), 1: ("stick", "tab:blue"), 2: ("slip", "tab:red")}
SPEED_STYLES = (("rayleigh_wave_speed", "$c_R$", "tab:orange"),
                ("shear_wave_speed", "$c_s$", "tab:purple"),
                ("longitudinal_wave_speed", "$c_p$", "tab:brown"))
MAX_IMAGE_FRAMES = 4000


def _axes(ax):
    if ax is None:
        _, ax = plt.subplots(figsize=(6.4, 4.8), constrained_layout=True)
    return ax


def _draw_image(ax, ds: xr.Dataset, variable: str):
    da = ds[variable].transpose("time", "x")
    stride = max(1, da.sizes["time"] // MAX_IMAGE_FRAMES)
    da = da.isel(time=slice(None, None, stride))
    t, x = da["time"].values * 1e3, da["x"].values * 1e3
    cmap = "gray" if variable == "contact" else "viridis"
    steps = np.diff(t)
    if t.size > 1 and np.allclose(steps, steps.mean(), rtol=1e-3):
        half_t, half_x = 0.5 * steps.mean(), 0.5 * (x[1] - x[0]) if x.size > 1 else 0.5
        return ax.imshow(da.values, origin="lower", aspect="auto", cmap=cmap, interpolation="none",
                         extent=(x[0] - half_x, x[-1] + half_x, t[0] - half_t, t[-1] + half_t))
    return ax.pcolormesh(x, t, da.values, shading="nearest", cmap=cmap, rasterized=True)


def _reference_slopes(ax, ds: xr.Dataset) -> None:
    """Dashed lines with the slopes of c_R, c_s, c_p (forward direction) and the substrate's."""
    x0, x1 = ax.get_xlim()
    t0, t1 = ax.get_ylim()
    d = substrate_direction(ds)
    t_anchor, x_anchor = t0 + 0.15 * (t1 - t0), x0 + (0.9 if d > 0 else 0.1) * (x1 - x0)
    t_slide = ds.attrs.get("sliding_start_time")          # s: draw the slopes where the fronts are
    if t_slide is not None and t0 < 1e3 * float(t_slide) < t1 - 0.3 * (t1 - t0):
        t_anchor = 1e3 * float(t_slide) + 0.05 * (t1 - t0)
    span = 0.8 * (x1 - x0)
    for name, label, colour in SPEED_STYLES:
        c = ds.attrs.get(name)
        if c:
            dt = span / float(c)
            ax.plot([x_anchor, x_anchor - d * span], [t_anchor, t_anchor + dt], "--",
                    color=colour, lw=1.2, label=f"{label} = {float(c):.3g} m/s")
    v = ds.attrs.get("sliding_velocity")
    if v:
        dt = min(0.3 * (t1 - t0), 0.4 * span / abs(float(v)))
        x_start = x0 + 0.1 * (x1 - x0) if v > 0 else x1 - 0.1 * (x1 - x0)
        ax.plot([x_start, x_start + float(v) * dt], [t_anchor, t_anchor + dt], ":", color="w",
                lw=1.5, label=f"substrate V = {float(v):.3g} m/s")
    ax.set_xlim(x0, x1)
    ax.set_ylim(t0, t1)


def _front_lines(ax, fronts) -> None:
    for kind, colour in KIND_COLOURS.items():
        rows = fronts[fronts["kind"] == kind]
        for n, row in enumerate(rows.itertuples()):
            t = np.linspace(row.t_start, row.t_end, 50)
            x = np.polyval(np.array(row.fit_coefficients.split(), float), t - row.t_start)
            ax.plot(x * 1e3, t * 1e3, color=colour, lw=1.0, label=f"front: {kind}" if n == 0 else None)


def plot_kymograph(ds: xr.Dataset, analysis=None, *, variable: str = "contact", ax=None,
                   reference_speeds: bool = True, colorbar: bool = True):
    """Kymograph ``variable(time, x)`` (x in mm across, t in ms up) with the reference slopes of
    c_R, c_s, c_p and the substrate speed, and the fitted fronts of ``analysis`` by kind."""
    ax = _axes(ax)
    image = _draw_image(ax, ds, variable)
    if colorbar:
        ax.figure.colorbar(image, ax=ax, label=label_from_attrs(ds[variable]))
    if analysis is not None and len(analysis.fronts):
        _front_lines(ax, analysis.fronts)
    if reference_speeds:
        _reference_slopes(ax, ds)
    ax.set_xlabel(label_from_attrs(ds["x"], "mm"))
    ax.set_ylabel(label_from_attrs(ds["time"], "ms"))
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper left", fontsize="x-small", framealpha=0.7)
    return ax


def plot_front_speeds(analysis, ax=None):
    """Speed magnitude of every front against time (Fig. 3b) with c_R, c_s, c_p as lines."""
    ax = _axes(ax)
    for kind, colour in KIND_COLOURS.items():
        rows = analysis.fronts[analysis.fronts["kind"] == kind]
        for n, row in enumerate(rows.itertuples()):
            t = np.linspace(row.t_start, row.t_end, 50)
            v = np.polyval(np.polyder(np.array(row.fit_coefficients.split(), float)), t - row.t_start)
            ax.plot(t * 1e3, np.abs(v), color=colour, label=kind if n == 0 else None)
    for (name, label, colour), c in zip(SPEED_STYLES, (analysis.speeds.rayleigh,
                                                       analysis.speeds.shear,
                                                       analysis.speeds.longitudinal)):
        if np.isfinite(c):
            ax.axhline(c, ls="--", color=colour, lw=1.0, label=label)
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("front speed (m/s)")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize="small")
    return ax


def plot_forces(ds: xr.Dataset, events=None, ax=None):
    """Tangential force (left axis) and normal force (right axis) against time, events A-D."""
    ax = _axes(ax)
    t = ds["time"].values * 1e3
    if "tangential_force" in ds:
        ax.plot(t, ds["tangential_force"].values, color="tab:blue", lw=1.0)
        ax.set_ylabel(label_from_attrs(ds["tangential_force"]), color="tab:blue")
    if "normal_force" in ds:
        twin = ax.twinx()
        twin.plot(t, ds["normal_force"].values, color="tab:gray", lw=0.8)
        twin.set_ylabel(label_from_attrs(ds["normal_force"]), color="tab:gray")
    if events is not None:
        for name in "ABCD":
            value = getattr(events, name)
            if np.isfinite(value):
                ax.axvline(value * 1e3, color="k", ls=":", lw=0.8)
                ax.annotate(name, (value * 1e3, 1.0), xycoords=("data", "axes fraction"),
                            ha="center", va="bottom")
    ax.set_xlabel(label_from_attrs(ds["time"], "ms"))
    return ax


def plot_stick_slip(ds: xr.Dataset, ax=None):
    """Vertical against tangential displacement of the tracked point, by status (Fig. 2b)."""
    ax = _axes(ax)
    ux, uy = ds["tracked_ux"].values * 1e3, ds["tracked_uy"].values * 1e3
    status = np.rint(ds["tracked_status"].values) if "tracked_status" in ds else np.zeros(ux.size)
    for code, (name, colour) in STATUS_COLOURS.items():
        mask = status == code
        if mask.any():
            ax.scatter(ux[mask], uy[mask], s=4, color=colour, label=name)
    ax.set_xlabel(label_from_attrs(ds["tracked_ux"], "mm"))
    ax.set_ylabel(label_from_attrs(ds["tracked_uy"], "mm"))
    ax.legend(fontsize="small", markerscale=3)
    return ax


def plot_normal_force(ds: xr.Dataset, snapshot: str, ax=None):
    """Normal nodal force along the bottom at one snapshot against the nodes' initial x (Fig. A1)."""
    ax = _axes(ax)
    force = ds["node_normal_force"].sel(snapshot=snapshot)
    x = ds["node_x0"].values * 1e3
    order = np.argsort(x)
    ax.plot(x[order], force.values[order], ".-", ms=3, lw=0.8)
    ax.axvline(0.0, color="0.7", lw=0.6)
    ax.set_title(snapshot.replace("_", " "), fontsize="medium")
    ax.set_xlabel(label_from_attrs(ds["node_x0"], "mm"))
    ax.set_ylabel(label_from_attrs(ds["node_normal_force"]))
    return ax


def plot_spectrum(frequency, ax=None):
    """Periodogram of the scratch signal with its peak and the event rate (+- 1 s.e.)."""
    ax = _axes(ax)
    f = frequency.spectrum_frequency / 1e3
    if f.size:
        ax.semilogy(f[1:], frequency.spectrum_power[1:] + 1e-300, lw=0.8, color="k")
    if np.isfinite(frequency.spectral_peak):
        ax.axvline(frequency.spectral_peak / 1e3, color="tab:red", ls="--",
                   label=f"spectral peak {frequency.spectral_peak:.4g} Hz")
    if np.isfinite(frequency.mean):
        lo, hi = (frequency.mean - frequency.uncertainty) / 1e3, (frequency.mean + frequency.uncertainty) / 1e3
        ax.axvspan(lo, hi, color="tab:blue", alpha=0.3,
                   label=f"event rate {frequency.mean:.4g} +- {frequency.uncertainty:.2g} Hz")
    ax.set_xlim(0, max(5 * (frequency.spectral_peak if np.isfinite(frequency.spectral_peak)
                            else 1e3) / 1e3, 1e-3))
    ax.set_xlabel("frequency (kHz)")
    ax.set_ylabel("power spectral density (1/Hz)")
    ax.legend(fontsize="small")
    return ax


def plot_scratch(time, contact, event_times, ax=None):
    """Scratch-point contact against time (ms) with the detachment events marked."""
    ax = _axes(ax)
    ax.plot(np.asarray(time) * 1e3, contact, lw=0.8, color="k")
    ax.plot(np.asarray(event_times) * 1e3, np.full(len(event_times), 0.5), "v", color="tab:red",
            label="detachment events")
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("contact fraction at the scratch point")
    ax.legend(fontsize="small")
    return ax
