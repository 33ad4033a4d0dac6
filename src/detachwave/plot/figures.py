"""Figures of the analysis (the paper's Figs. 2b, 3a-c, 4c, A1).

Each ``plot_*`` function takes ``ax=None`` (a new constrained-layout figure when None) and returns
the Axes; :func:`plot_frequency` draws a whole figure. Axis labels carry a symbol and a unit
(``tangential force $F_t$ (N/m)``), the units of data variables come from their ``units``
attribute (forces are N/m in 2D, N in 3D). Display units: x in mm, t in ms, speeds in m/s
(1 m/s = 1 mm/ms, so the reference slopes on a kymograph read directly), pressure in kPa.
Figures are written with :func:`detachwave.plot.save.save_figure`.

Reference slopes on the kymograph. The lines of c_R, c_s and c_p (and the substrate's V) start at
the start ``(x_start, t_start)`` of the *first forward front* of the analysis (kind ``forward``,
earliest ``t_start``) and run in that front's direction, so a forward front can be compared with
them where it is born. Without a forward front (no analysis, or none found) they start at the
kymograph's centre at mid-sliding (from ``sliding_start_time`` to the last frame) and the
legend's title says so.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import xarray as xr

from detachwave.analysis.kymograph import substrate_direction
from detachwave.config.load import tomllib
from detachwave.plot.pressure import contact_pressure, hertz_line_contact
from detachwave.plot.save import new_figure

KIND_COLOURS = {"stick": "tab:blue", "forward": "tab:red", "rebound": "tab:green"}
STATUS_COLOURS = {0: ("open", "0.6"), 1: ("stick", "tab:blue"), 2: ("slip", "tab:red")}
# attribute, mathtext symbol, colour, dash pattern: c_R and c_s differ by ~5 %, so both colour
# and dashes tell them apart
SPEED_STYLES = (("rayleigh_wave_speed", "$c_R$", "#ff7f0e", (0, (7, 2))),
                ("shear_wave_speed", "$c_s$", "#00b4f0", (0, (5, 1.5, 1, 1.5))),
                ("longitudinal_wave_speed", "$c_p$", "#d62fd6", (0, (1.2, 1.2))))
SUBSTRATE_STYLE = ("0.55", (0, (2, 1)))     # mid grey: seen on open (black) and contact (white)
MAX_IMAGE_FRAMES = 4000
DISAGREEMENT = 0.20      # estimates of the frequency disagree when max/min - 1 exceeds this
FIGSIZE = (6.4, 4.8)


def _axes(ax, size=FIGSIZE):
    if ax is None:
        ax = new_figure(size).subplots()
    return ax


# short names of the schema's variables: the files' long names (CF attributes) are sentences
# that would not fit along an axis
SHORT_NAMES = {"time": "time", "x": "position along the centre line", "contact": "contact fraction",
               "tangential_force": "tangential force", "normal_force": "normal force",
               "node_x0": "initial position", "tracked_ux": "tangential displacement",
               "tracked_uy": "vertical displacement", "node_normal_force": "nodal normal force"}
MAX_LABEL = 48


def display_units(units: str) -> str:
    """Units as read on an axis: CF's ``"N m-1"`` as ``N/m`` (one ``-1`` factor), else as given."""
    parts = str(units).split()
    inverse = [p for p in parts if p.endswith("-1")]
    if len(parts) > 1 and len(inverse) == 1 and not any("-" in p for p in parts if p not in inverse):
        numerator = " ".join(p for p in parts if p not in inverse)
        return f"{numerator}/{inverse[0][:-2]}"
    return str(units)


def axis_label(da: xr.DataArray | None, symbol: str | None = None, units: str | None = None,
               name: str | None = None) -> str:
    """``"name $symbol$ (units)"``: the short name of a schema variable (else its long name,
    wrapped at spaces past 48 characters; mathtext holds no spaces) and the units of its
    attributes unless given; dimensionless units ('1' or '') are not shown."""
    import textwrap

    attrs = {} if da is None else da.attrs
    if name is None:
        key = None if da is None else da.name
        name = SHORT_NAMES.get(key) or attrs.get("long_name", key or "")
    shown = display_units(units if units is not None else str(attrs.get("units", "")))
    text = " ".join(p for p in (str(name), f"${symbol}$" if symbol else "") if p)
    text = f"{text} ({shown})" if shown not in ("", "1") else text
    return textwrap.fill(text, MAX_LABEL, break_on_hyphens=False) if len(text) > MAX_LABEL else text


TIME_LABEL = "time $t$ (ms)"


def _legend(ax, title=None, ncols=3, above=True):
    """A legend above the axes (outside the data, inside the figure with constrained layout)."""
    if not ax.get_legend_handles_labels()[0]:
        return None
    if above:
        return ax.legend(loc="lower left", bbox_to_anchor=(0.0, 1.01, 1.0, 0.1), mode="expand",
                         ncols=ncols, fontsize="x-small", borderaxespad=0.0, title=title,
                         title_fontsize="x-small", framealpha=0.9, handlelength=3.5)
    return ax.legend(fontsize="small", title=title, title_fontsize="small")


# --- kymograph --------------------------------------------------------------------------------

def _draw_image(ax, ds: xr.Dataset, variable: str):
    da = ds[variable].transpose("time", "x")
    stride = max(1, da.sizes["time"] // MAX_IMAGE_FRAMES)
    da = da.isel(time=slice(None, None, stride))
    t, x = da["time"].values * 1e3, da["x"].values * 1e3
    cmap = "gray" if variable == "contact" else "viridis"
    limits = dict(vmin=0.0, vmax=1.0) if variable == "contact" else {}
    steps = np.diff(t)
    if t.size > 1 and np.allclose(steps, steps.mean(), rtol=1e-3):
        half_t, half_x = 0.5 * steps.mean(), 0.5 * (x[1] - x[0]) if x.size > 1 else 0.5
        return ax.imshow(da.values, origin="lower", aspect="auto", cmap=cmap, interpolation="none",
                         extent=(x[0] - half_x, x[-1] + half_x, t[0] - half_t, t[-1] + half_t),
                         **limits)
    return ax.pcolormesh(x, t, da.values, shading="nearest", cmap=cmap, rasterized=True, **limits)


@dataclass(frozen=True)
class SlopeAnchor:
    """Where the reference slopes start: ``t`` (s), ``x`` (m), ``direction`` (+-1 along x) and
    ``source`` (``first forward front`` or ``centre``)."""

    t: float
    x: float
    direction: int
    source: str


def slope_anchor(ds: xr.Dataset, fronts=None) -> SlopeAnchor:
    """Start of the reference slopes: the first forward front's start (earliest ``t_start`` of
    kind ``forward`` in ``fronts``) and its direction; else the kymograph's centre at mid-sliding,
    running against the substrate."""
    if fronts is not None and len(fronts):
        forward = fronts[fronts["kind"] == "forward"]
        if len(forward):
            row = forward.loc[forward["t_start"].idxmin()]
            step = float(row["x_end"]) - float(row["x_start"])
            direction = int(np.sign(step)) if step != 0 else -substrate_direction(ds)
            return SlopeAnchor(float(row["t_start"]), float(row["x_start"]), direction,
                               "first forward front")
    t, x = np.asarray(ds["time"].values, float), np.asarray(ds["x"].values, float)
    t_slide = ds.attrs.get("sliding_start_time")
    t0 = float(t_slide) if t_slide is not None and t[0] <= float(t_slide) < t[-1] else float(t[0])
    return SlopeAnchor(0.5 * (t0 + float(t[-1])), 0.5 * (float(x[0]) + float(x[-1])),
                       -substrate_direction(ds), "centre")


def _contact_ahead(ds: xr.Dataset, anchor: SlopeAnchor) -> float:
    """Distance (mm) from the anchor to the far edge of the contact (contact >= 0.5) in the
    anchor's direction at its frame; the whole kymograph's width when nothing is in contact."""
    x = 1e3 * np.asarray(ds["x"].values, float)
    width = float(x[-1] - x[0])
    if "contact" not in ds:
        return width
    row = np.asarray(ds["contact"].sel(time=anchor.t, method="nearest").transpose("x").values, float)
    touching = x[np.nan_to_num(row) >= 0.5]
    if not touching.size:
        return width
    far = touching.max() if anchor.direction > 0 else touching.min()
    return max(abs(far - 1e3 * anchor.x), 0.1 * width)


def draw_reference_slopes(ax, ds: xr.Dataset, fronts=None) -> SlopeAnchor:
    """Lines of slope c_R, c_s, c_p (and the substrate's V) from :func:`slope_anchor` across 1.5
    times the contact ahead of it (at most to the edge of the kymograph or its last frame); each
    line's gid is ``reference_<attribute>``."""
    x0, x1 = ax.get_xlim()
    t0, t1 = ax.get_ylim()
    anchor = slope_anchor(ds, fronts)
    xa, ta, d = 1e3 * anchor.x, 1e3 * anchor.t, anchor.direction
    room = (x1 - xa) if d > 0 else (xa - x0)
    span = min(room, 1.5 * _contact_ahead(ds, anchor)) if room > 0 else 0.3 * (x1 - x0)
    for name, label, colour, dashes in SPEED_STYLES:
        c = ds.attrs.get(name)
        if c is None or not np.isfinite(float(c)) or float(c) <= 0:
            continue
        c = float(c)
        length = min(span, c * max(t1 - ta, 0.0))       # mm; c in m/s = mm/ms
        line, = ax.plot([xa, xa + d * length], [ta, ta + length / c], color=colour, lw=1.4,
                        linestyle=dashes, label=f"{label} = {c:.3g} m/s")
        line.set_gid(f"reference_{name}")
    v = ds.attrs.get("sliding_velocity")
    if v is not None and np.isfinite(float(v)) and float(v) != 0:
        v = float(v)
        dt = min(0.25 * (t1 - t0), max(t1 - ta, 0.0), 0.5 * (x1 - x0) / abs(v))
        line, = ax.plot([xa, xa + v * dt], [ta, ta + dt], color=SUBSTRATE_STYLE[0], lw=1.6,
                        linestyle=SUBSTRATE_STYLE[1], label=f"substrate $V$ = {v:.3g} m/s")
        line.set_gid("reference_sliding_velocity")
    ax.set_xlim(x0, x1)
    ax.set_ylim(t0, t1)
    return anchor


def _front_lines(ax, fronts) -> None:
    for kind, colour in KIND_COLOURS.items():
        rows = fronts[fronts["kind"] == kind]
        for n, row in enumerate(rows.itertuples()):
            t = np.linspace(row.t_start, row.t_end, 50)
            x = np.polyval(np.array(row.fit_coefficients.split(), float), t - row.t_start)
            ax.plot(x * 1e3, t * 1e3, color=colour, lw=1.0,
                    label=f"{kind} fronts" if n == 0 else None)


def plot_kymograph(ds: xr.Dataset, analysis=None, *, variable: str = "contact", ax=None,
                   reference_speeds: bool = True, colorbar: bool = True):
    """Kymograph ``variable(time, x)`` (x in mm across, t in ms up) with the fitted fronts of
    ``analysis`` by kind and the reference slopes of c_R, c_s, c_p and the substrate's V from
    the start of the first forward front (module docstring)."""
    ax = _axes(ax)
    image = _draw_image(ax, ds, variable)
    if colorbar:
        symbol = "\\phi" if variable == "contact" else None
        ax.figure.colorbar(image, ax=ax, label=axis_label(ds[variable], symbol))
    fronts = analysis.fronts if analysis is not None else None
    if fronts is not None and len(fronts):
        _front_lines(ax, fronts)
    title = None
    if reference_speeds:
        anchor = draw_reference_slopes(ax, ds, fronts)
        if anchor.source != "first forward front":
            title = "slopes from the centre at mid-sliding (no forward front)"
    ax.set_xlabel(axis_label(ds["x"], "x", "mm"))
    ax.set_ylabel(axis_label(ds["time"], "t", "ms"))
    _legend(ax, title=title)
    return ax


# --- speeds, forces, stick-slip ----------------------------------------------------------------

def _robust_limits(values, keep=(), pad=0.1, floor=None, whisker=3.0):
    """(lo, hi) covering every value of ``keep`` and the values of ``values`` inside the Tukey
    fences ``[q1 - whisker IQR, q3 + whisker IQR]`` (outliers left out), padded by ``pad`` of the
    span; None when there is nothing finite."""
    values = np.asarray(values, float)
    values = values[np.isfinite(values)]
    keep = np.asarray([k for k in keep if np.isfinite(k)], float)
    if values.size:
        q1, q3 = np.quantile(values, [0.25, 0.75])
        fence = whisker * (q3 - q1)
        values = values[(values >= q1 - fence) & (values <= q3 + fence)]
    both = np.concatenate([values, keep])
    if not both.size:
        return None
    lo, hi = float(both.min()), float(both.max())
    margin = pad * (hi - lo) if hi > lo else 0.1 * max(abs(hi), 1.0)
    lo, hi = lo - margin, hi + margin
    if floor is not None:
        lo = max(lo, floor)
    return lo, hi


def plot_front_speeds(analysis, ax=None):
    """Speed magnitude |dx/dt| of every front against time (Fig. 3b) with c_R, c_s, c_p as
    horizontal lines; the y-range covers the three lines and the speeds but outliers (Tukey
    fences at 3 IQR)."""
    ax = _axes(ax)
    speeds = []
    for kind, colour in KIND_COLOURS.items():
        rows = analysis.fronts[analysis.fronts["kind"] == kind]
        for n, row in enumerate(rows.itertuples()):
            t = np.linspace(row.t_start, row.t_end, 50)
            v = np.abs(np.polyval(np.polyder(np.array(row.fit_coefficients.split(), float)),
                                  t - row.t_start))
            speeds.append(v)
            ax.plot(t * 1e3, v, color=colour, label=f"{kind} fronts" if n == 0 else None)
    lines = (analysis.speeds.rayleigh, analysis.speeds.shear, analysis.speeds.longitudinal)
    for (_, label, colour, dashes), c in zip(SPEED_STYLES, lines):
        if np.isfinite(c):
            ax.axhline(c, linestyle=dashes, color=colour, lw=1.4, label=f"{label} = {c:.3g} m/s")
    limits = _robust_limits(np.concatenate(speeds) if speeds else [], lines, pad=0.08, floor=0.0)
    if limits is not None:
        ax.set_ylim(*limits)
    ax.set_xlabel(TIME_LABEL)
    ax.set_ylabel("front speed $|v|$ (m/s)")
    _legend(ax)
    return ax


def plot_forces(ds: xr.Dataset, events=None, ax=None):
    """Tangential force F_t (left axis) and normal force F_n (right axis) against time, units
    from the data (N/m in 2D, N in 3D), with the events A-D."""
    ax = _axes(ax)
    t = ds["time"].values * 1e3
    if "tangential_force" in ds:
        ax.plot(t, ds["tangential_force"].values, color="tab:blue", lw=1.0)
        ax.set_ylabel(axis_label(ds["tangential_force"], "F_t"), color="tab:blue")
        ax.tick_params(axis="y", colors="tab:blue")
    if "normal_force" in ds:
        twin = ax.twinx()
        twin.plot(t, ds["normal_force"].values, color="tab:gray", lw=0.8)
        twin.set_ylabel(axis_label(ds["normal_force"], "F_n"), color="tab:gray")
        twin.tick_params(axis="y", colors="tab:gray")
    if events is not None:
        for name in "ABCD":
            value = getattr(events, name)
            if np.isfinite(value):
                ax.axvline(value * 1e3, color="k", ls=":", lw=0.8)
                ax.annotate(name, (value * 1e3, 1.0), xycoords=("data", "axes fraction"),
                            xytext=(0, 2), textcoords="offset points", ha="center", va="bottom")
    ax.set_xlabel(axis_label(ds["time"], "t", "ms"))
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
    ax.set_xlabel(axis_label(ds["tracked_ux"], "u_x", "mm"))
    ax.set_ylabel(axis_label(ds["tracked_uy"], "u_y", "mm"))
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize="small", markerscale=3)
    return ax


# --- normal force / contact pressure -----------------------------------------------------------

def _config_value(ds: xr.Dataset, section: str, key: str):
    """``section.key`` of the run's config (the ``config`` attribute, TOML); None if absent."""
    text = ds.attrs.get("config")
    if not text:
        return None
    try:
        return tomllib.loads(str(text)).get(section, {}).get(key)
    except tomllib.TOMLDecodeError:
        return None


CYLINDERS = ("half_disk", "half_disk_cap")   # 2D geometries with a circular contact surface


def hertz_parameters(ds: xr.Dataset) -> dict | None:
    """``{radius, youngs_modulus, poisson_ratio}`` (m, Pa, 1) of a 2D run from its attributes
    (``radius`` or the config's ``geometry.radius``); None when one is missing or the geometry is
    not a half-disk (full or cap)."""
    kind = _config_value(ds, "geometry", "kind")
    if kind is not None and kind not in CYLINDERS:
        return None
    radius = ds.attrs.get("radius", _config_value(ds, "geometry", "radius"))
    values = {"radius": radius, "youngs_modulus": ds.attrs.get("youngs_modulus"),
              "poisson_ratio": ds.attrs.get("poisson_ratio")}
    try:
        values = {k: float(v) for k, v in values.items()}
    except (TypeError, ValueError):
        return None
    ok = all(np.isfinite(v) for v in values.values()) and values["radius"] > 0 \
        and values["youngs_modulus"] > 0 and -1 < values["poisson_ratio"] < 0.5
    return values if ok else None


def _is_line_load(ds: xr.Dataset) -> bool:
    units = str(ds["node_normal_force"].attrs.get("units", "N/m")).replace(" ", "")
    return int(ds.attrs.get("dimension", 2)) == 2 and units in ("N/m", "N.m-1", "Nm-1")


def plot_normal_force(ds: xr.Dataset, snapshot: str, ax=None, hertz: bool = True):
    """The normal load along the bottom at one snapshot against the nodes' initial x (Fig. A1).

    2D (forces in N/m): the contact pressure p = f / tributary length
    (:func:`detachwave.plot.pressure.contact_pressure`) in kPa, with the Hertz pressure of the
    same load P' = sum f overlaid when R, E and nu are known (:func:`hertz_parameters`). 3D: the
    nodal force (N), since the nodes' tributary areas are not in the result file.
    """
    ax = _axes(ax)
    force = np.asarray(ds["node_normal_force"].sel(snapshot=snapshot).values, float)
    x = np.asarray(ds["node_x0"].values, float)
    good = np.isfinite(force)
    x, force = x[good], force[good]
    if force.sum() < 0:                       # compressive load drawn positive
        force = -force
    order = np.argsort(x)
    x, force = x[order], force[order]
    ax.set_title(snapshot.replace("_", " "), fontsize="medium")
    ax.set_xlabel(axis_label(ds["node_x0"], "x_0", "mm"))
    ax.axvline(0.0, color="0.7", lw=0.6)
    if not _is_line_load(ds) or x.size < 2:
        ax.plot(x * 1e3, force, ".", ms=3)          # 3D: many nodes share an x
        ax.set_ylabel(axis_label(ds["node_normal_force"], "f_n"))
        return ax
    pressure = contact_pressure(x, force)
    scale, unit = 1e-3, "kPa"               # one unit for every snapshot (panels share y)
    ax.plot(x * 1e3, pressure * scale, ".-", ms=3, lw=0.8, color="tab:blue",
            label="FE nodes ($f_n$ / tributary length)")
    params = hertz_parameters(ds) if hertz else None
    load = float(force.sum())
    if params is not None and load > 0:
        h = hertz_line_contact(load, **params)
        grid = np.linspace(-1.2 * h.half_width, 1.2 * h.half_width, 401)
        ax.plot(grid * 1e3, h.pressure(grid) * scale, "--", color="k", lw=1.0,
                label=f"Hertz: $P'$ = {load:.4g} N/m, $b$ = {h.half_width * 1e3:.3g} mm, "
                      f"$p_0$ = {h.peak * scale:.3g} {unit}")
    ax.set_ylabel(f"contact pressure $p$ ({unit})")
    loaded = x[pressure > 1e-3 * np.nanmax(pressure)] if np.nanmax(pressure) > 0 else x
    half = max(np.abs(loaded).max(), h.half_width if params is not None and load > 0 else 0.0)
    ax.set_xlim(-1.6e3 * half, 1.6e3 * half)           # the contact, not the whole bottom
    ax.legend(fontsize="x-small", loc="upper right")
    return ax


# --- frequency ---------------------------------------------------------------------------------

def frequency_estimates(frequency) -> dict:
    """The finite frequency estimates (Hz) of a FrequencyResult by name."""
    values = {"event rate": frequency.mean, "spectral peak": frequency.spectral_peak,
              "forward-front crossings": frequency.front_mean}
    return {k: float(v) for k, v in values.items() if v is not None and np.isfinite(v) and v > 0}


def frequency_disagreement(frequency, tolerance: float = DISAGREEMENT) -> str | None:
    """A note when the estimates of :func:`frequency_estimates` differ by more than
    ``tolerance`` (largest / smallest - 1), None when they agree (or fewer than two exist)."""
    estimates = frequency_estimates(frequency)
    if len(estimates) < 2:
        return None
    values = np.array(list(estimates.values()))
    spread = values.max() / values.min() - 1.0
    if spread <= tolerance:
        return None
    listed = ", ".join(f"{k} {v:.4g} Hz" for k, v in estimates.items())
    note = f"estimates disagree by {100 * spread:.0f} %: {listed}"
    if "event rate" in estimates and "spectral peak" in estimates:
        ratio = estimates["event rate"] / estimates["spectral peak"]
        if ratio >= 1.5:
            note += (f"; event rate / spectral peak = {ratio:.2f} (more than one contact loss "
                     "per cycle at the scratch point)")
    return note


def plot_spectrum(frequency, ax=None):
    """Periodogram of the scratch signal with the spectral peak, the event rate (+- 1 s.e.) and
    the forward-front crossing rate; the power axis spans 6 decades below its maximum in view."""
    ax = _axes(ax)
    f = frequency.spectrum_frequency / 1e3
    estimates = frequency_estimates(frequency)
    f_max = 5 * max(estimates.values()) / 1e3 if estimates else (f[-1] if f.size else 1.0)
    if f.size > 1:
        ax.semilogy(f[1:], np.where(frequency.spectrum_power[1:] > 0, frequency.spectrum_power[1:],
                                    np.nan), lw=0.8, color="k")
        shown = frequency.spectrum_power[(f > 0) & (f <= f_max)]
        shown = shown[np.isfinite(shown) & (shown > 0)]
        if shown.size:
            top = 2.0 * shown.max()
            ax.set_ylim(max(float(np.quantile(shown, 0.02)), top * 1e-6), top)
    if np.isfinite(frequency.spectral_peak):
        ax.axvline(frequency.spectral_peak / 1e3, color="tab:red", ls="--",
                   label=f"spectral peak {frequency.spectral_peak:.4g} Hz")
    if np.isfinite(frequency.mean):
        lo = (frequency.mean - frequency.uncertainty) / 1e3
        hi = (frequency.mean + frequency.uncertainty) / 1e3
        ax.axvspan(lo, hi, color="tab:blue", alpha=0.3,
                   label=f"event rate {frequency.mean:.4g} $\\pm$ {frequency.uncertainty:.2g} Hz")
    if np.isfinite(frequency.front_mean):
        ax.axvline(frequency.front_mean / 1e3, color="tab:green", ls=":",
                   label=f"forward-front crossings {frequency.front_mean:.4g} Hz")
    ax.set_xlim(0, max(f_max, 1e-3))
    ax.set_xlabel("frequency $f$ (kHz)")
    ax.set_ylabel("power spectral density $S$ (1/Hz)")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize="x-small")
    return ax


def plot_event_rate(frequency, ax=None):
    """Instantaneous detachment rate 1 / (interval between events) at the interval's midpoint,
    with the estimates as horizontal lines. The y-range covers every estimate and the rates but
    outliers (Tukey fences at 3 IQR); those are drawn as triangles at the edge and counted."""
    ax = _axes(ax)
    events = np.sort(np.asarray(frequency.event_times, float))
    rate = 1.0 / np.diff(events) if events.size > 1 else np.zeros(0)
    mid = 0.5 * (events[1:] + events[:-1]) * 1e3
    styles = {"event rate": ("tab:blue", "-"), "spectral peak": ("tab:red", "--"),
              "forward-front crossings": ("tab:green", ":")}
    estimates = frequency_estimates(frequency)
    for name, value in estimates.items():
        colour, ls = styles[name]
        ax.axhline(value, color=colour, ls=ls, lw=1.2, label=f"{name} {value:.4g} Hz")
    limits = _robust_limits(rate, estimates.values(), floor=0.0)
    if limits is not None:
        lo, hi = limits
        inside = (rate >= lo) & (rate <= hi)
        ax.plot(mid[inside], rate[inside], "o", ms=3, color="k", label="1 / interval")
        if (~inside).any():
            edge = np.where(rate[~inside] > hi, hi, lo)
            ax.plot(mid[~inside], edge, "^" if np.all(rate[~inside] > hi) else "v", ms=5,
                    color="0.4", clip_on=False,
                    label=f"{int((~inside).sum())} off-scale (up to {rate.max():.3g} Hz)")
        ax.set_ylim(lo, hi)
    ax.set_xlabel(TIME_LABEL)
    ax.set_ylabel("detachment rate $f$ (Hz)")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize="x-small", loc="best")
    return ax


def plot_scratch(time, contact, event_times, ax=None):
    """Scratch-point contact against time (ms) with the detachment events marked."""
    ax = _axes(ax)
    ax.plot(np.asarray(time) * 1e3, contact, lw=0.8, color="k")
    ax.plot(np.asarray(event_times) * 1e3, np.full(len(event_times), 0.5), "v", color="tab:red",
            label="detachment events")
    ax.set_xlabel(TIME_LABEL)
    ax.set_ylabel("contact fraction $\\phi$ at $x$ = 0")
    ax.set_ylim(-0.05, 1.05)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize="x-small", loc="lower right")
    return ax


def plot_frequency(fig, frequency, signal=None):
    """The frequency figure on ``fig``: the scratch signal ``(time, contact, source)`` (if
    given), the instantaneous rate and the periodogram; a red note above them when the
    estimates disagree (:func:`frequency_disagreement`). Returns the Axes."""
    rows = 3 if signal is not None else 2
    axes = list(np.atleast_1d(fig.subplots(rows, 1)))
    if signal is not None:
        plot_scratch(signal[0], signal[1], frequency.event_times, ax=axes[0])
    plot_event_rate(frequency, ax=axes[-2])
    plot_spectrum(frequency, ax=axes[-1])
    note = frequency_disagreement(frequency)
    if note:
        fig.suptitle(note, color="tab:red", fontsize="small", wrap=True)
    return axes
