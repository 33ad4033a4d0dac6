"""The numbers and figures of the reproduction study (:mod:`detachwave.sweep.reproduce`) and its
page, DIR/reproduction.md.

Everything here is computed from the studies' collected sweeps (DIR/<study>/sweep.csv and
fronts.csv) and the reference run's result.nc, with the analysis, fits, claim rules and figure
functions of the package (:mod:`detachwave.analysis`, :mod:`detachwave.sweep.study`,
:mod:`detachwave.sweep.claims`, :mod:`detachwave.plot.figures`, :mod:`detachwave.plot.report`).

Rules fixed before any number was seen (the constants below; the claims' own thresholds are those
of :mod:`detachwave.sweep.claims`):

* A claim is checked by its rule of :mod:`detachwave.sweep.claims` on every *subset* of the runs:
  claims 1-4 and 7 on each (study, sliding speed) group, claims 5a and 6a on each E slice (one per
  sliding speed), 5b on each density slice, 6b on each E slice. Its verdict is ``reproduced`` when
  every tested subset reproduces it, ``not reproduced`` when none does, ``partly`` otherwise
  (``not tested`` without data). Claims 6a/6b (the scratch-*line* frequency) are measured on the
  3D study when it has two or more moduli done, else on the 2D E sweep (the row says which).
* The measured number of a claim is the statistic named in its row, with a 95 % interval: the
  bootstrap percentile interval (over runs, :data:`N_BOOT` draws, seed 0) of a median, the Wilson
  score interval of a proportion, or the fit's own bootstrap interval of an exponent.
* The master curve: y = (median forward front speed) / c_R against x = V / c_R for every 2D run
  with forward fronts; a polynomial of degree ``min(2, distinct x - 1)`` in ln x is fitted to ln y.
  ``s_curve`` is the rms of the ln-residuals about it (divided by n - parameters); ``s_fixed_V``
  the pooled rms of ln y about its mean within groups of runs at the same V and the same other
  settings (friction, indentation), i.e. the scatter that E makes at fixed V. The runs *collapse*
  when ``s_curve <= COLLAPSE_RATIO * s_fixed_V``: the master curve takes away at least half the
  scatter of speed / c_R at fixed V. When ``s_fixed_V`` is below :data:`FLAT_SCATTER`, speed /
  c_R does not change with E at fixed V (speed ~ sqrt(E) holds at fixed V) and the collapse is not
  tested by these runs.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from detachwave.sweep import claims as cl
from detachwave.sweep.study import SliceFits, finite

N_BOOT = 2000
LEVEL = 0.95
COLLAPSE_RATIO = 0.5          # master curve: s_curve / s_fixed_V at most this
FLAT_SCATTER = 0.05           # master curve: s_fixed_V below this (5 % in ln) = nothing to collapse
E_KEY, RHO_KEY, V_KEY = "material.youngs_modulus", "material.density", "loading.sliding_velocity"
H_KEY = "geometry.element_size_contact"
THREE_D = ("hemisphere", "hemisphere_cap")
# the experiments of the paper (docs/paper.md): materials of E = 0.3 to 1.5 MPa at rho = 1150,
# their forward fronts between c_R and c_p (claim 4), K/mu = 20 (the table of speeds there)
EXPERIMENT_E = (0.3e6, 1.5e6)           # Pa
EXPERIMENT_RHO = 1150.0                 # kg/m^3
EXPERIMENT_K_MU = 20.0
FIGURES = "reproduction"        # DIR/reproduction/: the figures of the page
CLAIM_ORDER = ("1", "2", "3", "4", "5a", "5b", "6a", "6b", "7")


# ---- the data -------------------------------------------------------------------------------------

def study_data(folder: Path) -> tuple[pd.DataFrame, pd.DataFrame, list[SliceFits], dict]:
    """A study's collected table, its fronts, its fits (per slice) and its sweep.json."""
    from detachwave.sweep import store
    from detachwave.sweep.study import sweep_fits

    table = pd.read_csv(folder / "sweep.csv")
    fronts = pd.read_csv(folder / "fronts.csv")
    meta = store.read_json(folder / "sweep.json") or {}
    fits = sweep_fits(table, fronts, list(meta.get("axes", {})), meta.get("mode", "product"),
                      n_boot=N_BOOT)
    return table, fronts, fits, meta


def is_3d(table: pd.DataFrame) -> pd.Series:
    return table["geometry.kind"].astype(str).isin(THREE_D)


# ---- intervals ------------------------------------------------------------------------------------

def median_interval(values, n_boot: int = N_BOOT, level: float = LEVEL, seed: int = 0):
    """(median, low, high): the bootstrap percentile interval of the median of ``values``."""
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return np.nan, np.nan, np.nan
    if v.size == 1:
        return float(v[0]), np.nan, np.nan
    rng = np.random.default_rng(seed)
    draws = np.median(v[rng.integers(0, v.size, size=(n_boot, v.size))], axis=1)
    low, high = np.percentile(draws, [50 * (1 - level), 50 * (1 + level)])
    return float(np.median(v)), float(low), float(high)


def wilson_interval(k: int, n: int, level: float = LEVEL):
    """(k/n, low, high): the Wilson score interval of a proportion."""
    from scipy.stats import norm

    if n == 0:
        return np.nan, np.nan, np.nan
    z = float(norm.ppf(0.5 + level / 2))
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return p, float(centre - half), float(centre + half)


def _interval_text(value, low, high, fmt="{:.3g}", scale=1.0) -> tuple[str, str]:
    if not finite(value):
        return "-", "-"
    shown = fmt.format(value * scale)
    if not (finite(low) and finite(high)):
        return shown, "-"
    return shown, f"[{fmt.format(low * scale)}, {fmt.format(high * scale)}]"


# ---- the claims table -------------------------------------------------------------------------------

def _subsets(table: pd.DataFrame) -> list[tuple[str, pd.DataFrame]]:
    """(label, rows) per (study, sliding speed)."""
    out = []
    for (study, v), rows in table.groupby(["study", V_KEY], sort=True):
        out.append((f"{study}, V = {v:g} m/s", rows))
    return out


def combine(verdicts: list[str]) -> str:
    """The verdict over subsets: reproduced (all tested), not reproduced (none), partly (some)."""
    tested = [v for v in verdicts if v != "not tested"]
    if not tested:
        return "not tested"
    if all(v == "reproduced" for v in tested):
        return "reproduced"
    if not any(v == "reproduced" for v in tested):
        return "not reproduced"
    return "partly"


def _mesh_text(rows: pd.DataFrame) -> str:
    if rows.empty or H_KEY not in rows:
        return "-"
    parts = []
    for three, group in rows.groupby(is_3d(rows)):
        sizes = sorted(group[H_KEY].astype(float).unique())
        parts.append(f"{'3D' if three else '2D'} h = " + ", ".join(f"{h * 1e3:.3g}" for h in sizes) + " mm")
    return "; ".join(parts)


def _measured_1(rows):
    travel = rows[V_KEY].astype(float).abs() * rows["loading.sliding_time"].astype(float)
    moved = rows["slip_total"].astype(float) >= cl.MIN_SLIP_OF_TRAVEL * travel
    return ("median slip in contact / all slip of the tracked point",
            median_interval(rows.loc[moved, "slip_fraction_in_contact"]), "{:.1%}")


def _measured_2(rows):
    ratio = rows["rebound_speed_median"].astype(float) / rows["forward_speed_median"].astype(float)
    return "median rebound / forward front speed", median_interval(ratio), "{:.3g}"


def _measured_3(rows):
    a, b, c = (rows[f"event_{k}"].astype(float) for k in "ABC")
    tested = a.notna()
    ok = (a < b) & (b < c) & (rows["event_plateau_force"].astype(float)
                               > rows["event_equilibrium_force"].astype(float))
    return ("share of runs with A < B < C and the plateau above equilibrium",
            wilson_interval(int((ok & tested).sum()), int(tested.sum())), "{:.0%}")


def _measured_4(rows, fronts):
    fw = fronts[(fronts["kind"] == "forward") & fronts["point"].isin(rows["point"])]
    fw = fw.merge(rows[["point", "rayleigh_wave_speed", "longitudinal_wave_speed"]], on="point")
    inside = (fw["speed_mean"] >= fw["rayleigh_wave_speed"]) & (fw["speed_mean"] <= fw["longitudinal_wave_speed"])
    return ("share of forward fronts with c_R <= v <= c_p", wilson_interval(int(inside.sum()), len(fw)),
            "{:.0%}")


def _measured_7(rows):
    return ("median normal-force asymmetry just before the first wave",
            median_interval(rows["nf_asymmetry_before_wave"]), "{:.3f}")


def _row(number, statement, verdict, measured_name, estimate, fmt, subsets_text, mesh, evidence):
    value, interval = _interval_text(*estimate, fmt=fmt)
    return {"claim": number, "paper": statement, "measured": f"{measured_name}: {value}",
            "interval_95": interval, "verdict": verdict, "mesh": mesh, "subsets": subsets_text,
            "evidence": evidence}


def _fit_slices(fits: list[SliceFits], x: str) -> list[SliceFits]:
    return sorted((f for f in fits if f.x == x), key=lambda f: float(f.fixed.get(V_KEY, np.nan)))


def _slice_label(result: SliceFits) -> str:
    v = result.fixed.get(V_KEY)
    return f"V = {float(v):g} m/s" if finite(v) else f"{len(result.points)} runs"


def combined(data: dict) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The studies' tables and fronts in one, with a ``study`` column and the point ids prefixed
    by the study (``E/E1.1e6_V3-...``: ids are unique within a sweep only)."""
    tables, fronts = [], []
    for name, (table, front, *_rest) in data.items():
        tables.append(table.copy().assign(study=name, point=name + "/" + table["point"].astype(str)))
        fronts.append(front.assign(point=name + "/" + front["point"].astype(str)))
    return pd.concat(tables, ignore_index=True), pd.concat(fronts, ignore_index=True)


def _slice_rows(table: pd.DataFrame, study: str, result: SliceFits) -> pd.DataFrame:
    return table[table["point"].isin([f"{study}/{p}" for p in result.points])]


def exponent_row(number, statement, slices, table, quantity, target, where) -> dict:
    """Claims 5a, 5b, 6a: the claims module's rule on each slice (``(study, SliceFits)``), combined."""
    parts = [(s, cl._exponent_claim(number, statement, s, quantity, target)) for _, s in slices]
    verdict = combine([c.verdict for _, c in parts])
    tested = [(s, c) for s, c in parts if c.verdict != "not tested"]
    measured = "; ".join(f"{_slice_label(s)}: b = {s.fits[quantity].exponent:.3f}" for s, _ in tested)
    interval = "; ".join(f"[{s.fits[quantity].ci_low:.3f}, {s.fits[quantity].ci_high:.3f}]"
                         for s, _ in tested)
    rows = pd.concat([_slice_rows(table, name, s) for name, s in slices]) if slices else table.iloc[:0]
    return {"claim": number, "paper": statement, "measured": f"exponent {measured}" if tested else "-",
            "interval_95": interval or "-", "verdict": verdict, "mesh": _mesh_text(rows),
            "subsets": f"{where}: " + (", ".join(f"{_slice_label(s)} {c.verdict}" for s, c in parts)
                                       or "no slice with two or more values done"),
            "evidence": " | ".join(c.evidence for _, c in parts) or "no slice with two or more values"}


def claim_rows(data: dict) -> pd.DataFrame:
    """One row per claim of :mod:`detachwave.sweep.claims` (1, 2, 3, 4, 5a, 5b, 6a, 6b, 7):
    the paper's statement, the measured number, its 95 % interval, the verdict, the mesh level
    (element size at the contact), the subsets checked and the claims module's evidence.

    ``data``: ``{study: (table, fronts, fits, meta)}`` as :func:`study_data` gives."""
    if not data:
        raise ValueError("no study")
    table, fronts = combined(data)
    done = table[table["status"] == "done"]
    subsets = _subsets(done)
    rows = []
    checks = {"1": (cl.claim_1, _measured_1), "2": (cl.claim_2, _measured_2),
              "3": (cl.claim_3, _measured_3),
              "4": (lambda t: cl.claim_4(t, fronts), lambda r: _measured_4(r, fronts)),
              "7": (cl.claim_7, _measured_7)}
    for number, (rule, measure) in checks.items():
        parts = [(label, rule(part)) for label, part in subsets]
        tested = [(label, c) for label, c in parts if c.verdict != "not tested"]
        name, estimate, fmt = measure(done)
        statement = parts[0][1].statement if parts else rule(table).statement
        rows.append(_row(number, statement, combine([c.verdict for _, c in parts]), name, estimate, fmt,
                         ", ".join(f"{label} {c.verdict}" for label, c in parts) or "-",
                         _mesh_text(done), " | ".join(f"{label}: {c.evidence}" for label, c in tested)
                         or (parts[0][1].evidence if parts else "no completed run")))
    slices = {x: [(name, s) for name, (_t, _f, fits, _m) in data.items() for s in _fit_slices(fits, x)]
              for x in (E_KEY, RHO_KEY)}
    e_2d = [(n, s) for n, s in slices[E_KEY] if not is_3d(_slice_rows(table, n, s)).any()]
    e_3d = [(n, s) for n, s in slices[E_KEY] if is_3d(_slice_rows(table, n, s)).all()]
    freq, freq_where = (e_3d, "3D study") if e_3d else (e_2d, "2D E sweep (no 3D slice)")
    rows.append(exponent_row("5a", "front speed scales as E^0.5", e_2d, table, "forward_speed", 0.5,
                             "2D E sweep"))
    rows.append(exponent_row("5b", "front speed scales as rho^-0.5 (paper: -0.53)", slices[RHO_KEY],
                             table, "forward_speed", -0.5, "density sweep"))
    rows.append(exponent_row("6a", "frequency scales as E^0.5", freq, table, cl.FREQUENCY, 0.5, freq_where))
    parts = [(s, cl.claim_6b(_slice_rows(table, n, s), s)) for n, s in freq]
    if not parts:
        only = table[is_3d(table)] if is_3d(table).any() else table
        parts = [(None, cl.claim_6b(only, None))]
    f10 = [float(s.fits[cl.FREQUENCY].predict(cl.AUDIBLE_AT_MODULUS)) for s, c in parts
           if s is not None and c.verdict != "not tested" and finite(s.fits[cl.FREQUENCY].exponent)]
    used = pd.concat([_slice_rows(table, n, s) for n, s in freq]) if freq else table.iloc[:0]
    rows.append({"claim": "6b", "paper": parts[0][1].statement,
                 "measured": "fitted f at E = 10 MPa: " + (", ".join(f"{f:.4g} Hz" for f in f10) or "-"),
                 "interval_95": "-", "verdict": combine([c.verdict for _, c in parts]),
                 "mesh": _mesh_text(used),
                 "subsets": f"{freq_where}: " + ", ".join(
                     f"{_slice_label(s) if s else 'all runs'} {c.verdict}" for s, c in parts),
                 "evidence": " | ".join(c.evidence for _, c in parts)})
    out = pd.DataFrame(rows)
    out["order"] = out["claim"].map({c: i for i, c in enumerate(CLAIM_ORDER)})
    return out.sort_values("order").drop(columns="order").reset_index(drop=True)


def untested_claims(reason: str) -> pd.DataFrame:
    """The claims table when no study tests a claim (only parameter studies were run)."""
    return pd.DataFrame([{"claim": c, "paper": "-", "measured": "-", "interval_95": "-",
                          "verdict": "not tested", "mesh": "-", "subsets": "-", "evidence": reason}
                         for c in CLAIM_ORDER])


# ---- exponents ------------------------------------------------------------------------------------

def exponents_table(data: dict) -> pd.DataFrame:
    """Every study's fitted exponents, one row per (study, abscissa, slice, quantity)."""
    rows = []
    for name, (_t, _f, fits, _m) in data.items():
        for result in fits:
            for quantity in ("forward_speed", "front_frequency", "frequency", "c_R"):
                fit = result.fits.get(quantity)
                if fit is None:
                    continue
                rows.append({"study": name, "x": {E_KEY: "E", RHO_KEY: "rho"}[result.x],
                             "V (m/s)": result.fixed.get(V_KEY, np.nan), "quantity": quantity,
                             "exponent": fit.exponent, "ci_low": fit.ci_low, "ci_high": fit.ci_high,
                             "n_values": fit.n_groups, "n_samples": fit.n_samples, "method": fit.method})
    return pd.DataFrame(rows)


# ---- the master curve -------------------------------------------------------------------------------

MASTER_GROUP = ("contact.static_friction", "contact.kinetic_friction", "contact.friction_law",
                "loading.indentation_depth", "material.bulk_to_shear_ratio", "geometry.kind",
                H_KEY, V_KEY)


def master_points(table: pd.DataFrame) -> pd.DataFrame:
    """Per completed run: x = V / c_R, y = median forward speed / c_R, the indentation strain
    (indentation depth / radius) and the friction pair; ``in_fit`` for the 2D runs with fronts."""
    done = table[table["status"] == "done"].copy()
    c_r = done["rayleigh_wave_speed"].astype(float)
    done["x"] = done[V_KEY].astype(float).abs() / c_r
    done["y"] = done["forward_speed_median"].astype(float) / c_r
    done["strain"] = done["loading.indentation_depth"].astype(float) / done["geometry.radius"].astype(float)
    done["friction"] = [f"({s:g}, {k:g})" for s, k in zip(done["contact.static_friction"],
                                                         done["contact.kinetic_friction"])]
    for key, name in (("contact.friction_law", ""), ("material.bulk_to_shear_ratio", "K/mu = ")):
        if key in done and done[key].nunique() > 1:       # the marker tells these apart too
            done["friction"] += [f", {name}{v:g}" if isinstance(v, float) else f", {name}{v}"
                                 for v in done[key]]
    done["three_d"] = is_3d(done)
    done["in_fit"] = ~done["three_d"] & np.isfinite(done["y"]) & (done["y"] > 0) & (done["x"] > 0)
    return done


def master_curve(table: pd.DataFrame) -> dict:
    """The collapse numbers of the module docstring: the fitted curve's coefficients (ln y
    against powers of ln x, highest first), ``s_curve``, ``s_fixed_V``, their ratio, the counts
    and the statement."""
    pts = master_points(table)
    fit = pts[pts["in_fit"]]
    lx, ly = np.log(fit["x"].to_numpy(float)), np.log(fit["y"].to_numpy(float))
    out = {"n_runs": int(len(fit)), "n_3d_shown": int((pts["three_d"] & np.isfinite(pts["y"])).sum()),
           "coefficients": [], "s_curve": np.nan, "s_fixed_V": np.nan, "ratio": np.nan,
           "n_groups_fixed_V": 0, "collapse": None}
    distinct = np.unique(np.round(lx, 12)).size
    degree = min(2, distinct - 1)
    if degree >= 1 and len(fit) > degree + 1:
        coef = np.polyfit(lx, ly, degree)
        resid = ly - np.polyval(coef, lx)
        out["coefficients"] = [float(c) for c in coef]
        out["s_curve"] = float(np.sqrt(np.sum(resid ** 2) / (len(fit) - degree - 1)))
    keys = [k for k in MASTER_GROUP if k in fit]
    ss, dof, groups = 0.0, 0, 0
    for _, rows in fit.groupby(keys, sort=True, dropna=False):
        if len(rows) >= 2:
            v = np.log(rows["y"].to_numpy(float))
            ss += float(np.sum((v - v.mean()) ** 2))
            dof += len(v) - 1
            groups += 1
    if dof:
        out["s_fixed_V"] = float(np.sqrt(ss / dof))
        out["n_groups_fixed_V"] = groups
    if finite(out["s_curve"]) and finite(out["s_fixed_V"]) and out["s_fixed_V"] > 0:
        out["ratio"] = out["s_curve"] / out["s_fixed_V"]
    out["statement"] = master_statement(out)
    if finite(out["ratio"]) and out["s_fixed_V"] >= FLAT_SCATTER:
        out["collapse"] = bool(out["ratio"] <= COLLAPSE_RATIO)
    return out


def master_statement(m: dict) -> str:
    if not (finite(m["s_curve"]) and finite(m["s_fixed_V"])):
        return (f"not computed: {m['n_runs']} 2D runs with forward fronts (a curve needs two or more "
                "values of V / c_R and more runs than parameters; the scatter at fixed V needs two or "
                "more runs at the same V and settings)")
    head = (f"scatter of ln(v / c_R) about the master curve s_curve = {m['s_curve']:.3f}, at fixed V "
            f"(across E and density) s_fixed_V = {m['s_fixed_V']:.3f} ({m['n_groups_fixed_V']} groups), ratio "
            f"{m['ratio']:.2f} ({m['n_runs']} 2D runs)")
    if m["s_fixed_V"] < FLAT_SCATTER:
        return (head + f": speed / c_R changes by less than {FLAT_SCATTER:.0%} with E at fixed V, so "
                "v ~ sqrt(E) holds at fixed V and these runs do not test the collapse")
    if m["ratio"] <= COLLAPSE_RATIO:
        return (head + f" <= {COLLAPSE_RATIO}: the runs collapse on one curve of V / c_R, so speed / "
                "c_R is set by V / c_R and at fixed V the exponent against E departs from 0.5 wherever "
                "that curve is not flat")
    return (head + f" > {COLLAPSE_RATIO}: the runs do not collapse on a curve of V / c_R alone")


# ---- figures ------------------------------------------------------------------------------------------

def _new(size=(6.4, 4.8)):
    from detachwave.plot.save import new_figure
    return new_figure(size)


def _plain_log_ticks(axis, values) -> None:
    """Plain-number ticks on a log axis whose data span less than a decade (where matplotlib's
    log ticks leave one labelled tick or labels like 1.2 x 10^0)."""
    from matplotlib.ticker import FuncFormatter, MaxNLocator, NullFormatter, NullLocator

    v = np.asarray(values, float)
    v = v[np.isfinite(v) & (v > 0)]
    if v.size and v.max() / v.min() < 10.0:
        axis.set_major_locator(MaxNLocator(nbins=6))
        axis.set_major_formatter(FuncFormatter(lambda x, _: f"{x:g}"))
        axis.set_minor_locator(NullLocator())
        axis.set_minor_formatter(NullFormatter())


def figure_master_curve(table: pd.DataFrame, m: dict, unfitted=()):
    """Front speed / c_R against V / c_R: colour = indentation strain, marker = friction pair
    (with the law and K/mu where they vary), open markers = 3D runs, small black-edged markers =
    the runs of the studies named in ``unfitted`` (parameter studies); neither is in the fit, the
    fitted curve dashed."""
    from matplotlib import colormaps
    from matplotlib.colors import Normalize

    pts = master_points(table)
    pts = pts[np.isfinite(pts["y"]) & (pts["y"] > 0)]
    if unfitted and "study" in pts:
        pts["in_fit"] &= ~pts["study"].isin(list(unfitted))
    fig = _new((6.8, 4.8))
    ax = fig.subplots()
    markers = "osD^vP*X"
    strain = pts["strain"].to_numpy(float)
    norm = Normalize(np.nanmin(strain) if strain.size else 0, np.nanmax(strain) if strain.size else 1)
    cmap = colormaps["viridis"]
    for n, (friction, rows) in enumerate(pts.groupby("friction", sort=True)):
        for (three, fitted), sub in rows.groupby(["three_d", "in_fit"]):
            colours = cmap(norm(sub["strain"].to_numpy(float)))
            ax.scatter(sub["x"], sub["y"], marker=markers[n % len(markers)], s=36 if fitted or three else 20,
                       c=colours if not three else "none", edgecolors=colours if fitted or three else "k",
                       linewidths=0.8, label=f"$(\\mu_s, \\mu_k)$ = {friction}" + (" 3D" if three else "")
                       + ("" if fitted or three else " (not fitted)"))
    if m["coefficients"] and len(pts[pts["in_fit"]]):
        x = pts.loc[pts["in_fit"], "x"].to_numpy(float)
        grid = np.geomspace(x.min(), x.max(), 100)
        ax.plot(grid, np.exp(np.polyval(m["coefficients"], np.log(grid))), "k--", lw=1.0,
                label=f"fit, $s_{{curve}}$ = {m['s_curve']:.3f}")
    for level, name in ((1.0, "$c_R$"),):
        ax.axhline(level, color="0.6", lw=0.8, ls=":")
        ax.annotate(name, (1.0, level), xycoords=("axes fraction", "data"), ha="right", va="bottom",
                    fontsize="small")
    if len(pts):
        from matplotlib.cm import ScalarMappable
        fig.colorbar(ScalarMappable(norm, cmap), ax=ax, label=r"indentation strain $\delta / R$ (1)")
        ax.set(xscale="log", yscale="log")
        _plain_log_ticks(ax.yaxis, pts["y"].to_numpy(float))
        handles, labels = ax.get_legend_handles_labels()
        if len(handles) > 4:                    # many groups: below the axes, off the points
            fig.set_figheight(fig.get_figheight() + 0.16 * len(handles))
            fig.legend(handles, labels, loc="outside lower center", ncols=1, fontsize="x-small")
        else:
            ax.legend(fontsize="x-small")
    else:
        ax.text(0.5, 0.5, "no run with forward fronts", ha="center", va="center", transform=ax.transAxes)
    ax.set_xlabel(r"sliding speed / Rayleigh speed $V / c_R$ (1)")
    ax.set_ylabel(r"forward front speed / Rayleigh speed $v / c_R$ (1)")
    return fig


def figure_speed_vs_E(table: pd.DataFrame, fronts: pd.DataFrame, fits: list[SliceFits]):
    """Fig. 4a: mean forward speed per run against E, one colour per sliding speed with its fit,
    the c_R, c_s, c_p lines of the runs' material, and the experimental band of the paper (its
    materials' fronts between c_R and c_p, docs/paper.md)."""
    from detachwave.material.neo_hookean import NeoHookean
    from detachwave.plot.report import SPEED_LINES, _fit_line

    fig = _new((6.8, 5.0))
    ax = fig.subplots()
    e_grid = np.geomspace(*EXPERIMENT_E, 30)
    band = [NeoHookean.from_inputs(e, EXPERIMENT_RHO, bulk_to_shear_ratio=EXPERIMENT_K_MU).speeds
            for e in e_grid]
    if band:
        ax.fill_between(e_grid * 1e-6, [s.rayleigh for s in band], [s.longitudinal for s in band],
                        color="0.85", label="experiment (paper): $c_R \\leq v \\leq c_p$, E = 0.3-1.5 MPa")
    colours = ("tab:blue", "tab:red", "tab:green", "tab:purple", "tab:brown")
    done = table[table["status"] == "done"].sort_values(E_KEY)
    for n, result in enumerate(fits):
        rows = done[done["point"].isin(result.points)]
        colour = colours[n % len(colours)]
        x = rows[E_KEY].to_numpy(float)
        ax.errorbar(x * 1e-6, rows["forward_speed_mean"], yerr=rows["forward_speed_std"], fmt="o",
                    color=colour, capsize=3, label=f"{_slice_label(result)}")
        _fit_line(ax, x, result.fits.get("forward_speed"), 1e-6, _slice_label(result), colour)
    if len(done):
        first = done.drop_duplicates(E_KEY)
        for column, name, colour in SPEED_LINES:
            ax.plot(first[E_KEY] * 1e-6, first[column], "-", color=colour, lw=1.2, label=name)
    ax.set_xlabel("Young's modulus $E$ (MPa)")
    ax.set_ylabel("forward front speed $v$ (m/s)")
    ys = [np.asarray(line.get_ydata(), float) for line in ax.lines]
    if any(np.any(np.isfinite(y) & (y > 0)) for y in ys):
        ax.set(xscale="log", yscale="log")
    ax.legend(fontsize="x-small")
    return fig


def figure_scaling(table, fronts, result: SliceFits | None, what: str):
    """Fig. 4b (``what="speed"``) or 4c (``"frequency"``: forward fronts crossing the scratch
    line) with :mod:`detachwave.plot.report`'s panels."""
    from dataclasses import replace

    from detachwave.plot.report import plot_frequency_scaling, plot_speed_scaling

    fig = _new((6.0, 4.5))
    ax = fig.subplots()
    if result is None:
        ax.text(0.5, 0.5, "no slice with two or more values", ha="center", va="center",
                transform=ax.transAxes)
        ax.set_xlabel("Young's modulus $E$ (MPa)" if what == "frequency" else r"density $\rho$ (kg/m$^3$)")
        ax.set_ylabel("frequency $f$ (Hz)" if what == "frequency" else "forward front speed $v$ (m/s)")
        return fig
    if what == "speed":
        plot_speed_scaling(table, fronts, result, ax=ax)
    else:
        # the report's panel draws the fit named "frequency": give it the scratch-line fronts' fit
        shown = replace(result, fits={**result.fits, "frequency": result.fits[cl.FREQUENCY]})
        plot_frequency_scaling(table, shown, ax=ax, column=cl.FREQUENCY)
        ax.set_ylabel("scratch-line front frequency $f$ (Hz)")
    return fig


def reference_point(preset, data: dict) -> tuple[str, str] | None:
    """(study, point id) of the preset's [reference]: the done point of that study nearest to the
    reference values (relative distance summed over the given keys); None without one."""
    ref = dict(preset.reference)
    study = ref.pop("study", next(iter(data), None))
    if study not in data:
        return None
    table = data[study][0]
    done = table[table["status"] == "done"]
    if done.empty:
        return None
    distance = np.zeros(len(done))
    for key, value in ref.items():
        if key in done:
            distance += np.abs(done[key].astype(float).to_numpy() / float(value) - 1.0)
    return study, str(done["point"].iloc[int(np.argmin(distance))])


def reference_figures(folder: Path) -> dict:
    """Figs. 2b, 3a-c and A1 of one run folder: ``{name: (figure, caption)}``."""
    from detachwave.analysis import analyze
    from detachwave.plot import figures as fg
    from detachwave.run.recorder import open_result

    out = {}
    with open_result(folder / "result.nc") as ds:
        ds = ds.load()
    analysis = analyze(ds)
    if "tracked_ux" in ds and "tracked_uy" in ds:
        fig = _new()
        fg.plot_stick_slip(ds, ax=fig.subplots())
        out["fig2b_stick_slip"] = (fig, "Fig. 2b: the tracked bottom point, vertical against "
                                   "tangential displacement, by contact status")
    fig = _new((7.0, 12.0))
    a, b, c = fig.subplots(3, 1)
    fg.plot_kymograph(ds, analysis, ax=a)
    if len(analysis.fronts):
        fg.plot_front_speeds(analysis, ax=b)
    else:
        b.text(0.5, 0.5, "no fronts", ha="center", va="center", transform=b.transAxes)
        b.set_xlabel(fg.TIME_LABEL)
        b.set_ylabel("front speed $|v|$ (m/s)")
    fg.plot_forces(ds, analysis.events, ax=c)
    out["fig3_kymograph_speeds_force"] = (fig, "Fig. 3a-c: kymograph with the fitted fronts and the "
                                          "c_R, c_s, c_p slopes; the fronts' speeds against time "
                                          "with c_R, c_s, c_p; the tangential force with the events A-D")
    if "node_normal_force" in ds and "snapshot" in ds["node_normal_force"].dims:
        names = [str(s) for s in ds["node_normal_force"]["snapshot"].values]
        fig = _new((4.5 * len(names), 4.0))
        for ax, name in zip(np.atleast_1d(fig.subplots(1, len(names), sharey=True)), names):
            fg.plot_normal_force(ds, name, ax=ax)
        out["figA1_normal_force"] = (fig, "Fig. A1: the normal load along the bottom at the "
                                     "snapshots (after indentation, just before the first wave)")
    return out


def all_figures(preset, data: dict, m: dict, unfitted=()) -> tuple[dict, dict]:
    """Every figure: ``{name: (figure, caption)}`` and notes on what could not be drawn;
    ``unfitted``: the parameter studies (drawn on the master curve, not fitted)."""
    from detachwave.sweep.study import best_slice

    figs, notes = {}, {}
    ref = reference_point(preset, data)
    if ref is None:
        notes["reference"] = "no completed reference run: Figs. 2b, 3a-c and A1 are missing"
    else:
        from detachwave.sweep import store
        folder = store.point_dir(data[ref[0]][3].get("_folder"), ref[1])
        try:
            for name, (fig, caption) in reference_figures(folder).items():
                figs[name] = (fig, f"{caption} (run {ref[1]} of study {ref[0]})")
        except (OSError, ValueError, KeyError) as err:
            notes["reference"] = f"the reference run {ref[1]} could not be drawn: {type(err).__name__}: {err}"
    if "E" in data:
        t, f, fits, _ = data["E"]
        figs["fig4a_speed_vs_E"] = (figure_speed_vs_E(t, f, _fit_slices(fits, E_KEY)),
                                    "Fig. 4a: forward front speed against E at each sliding speed, "
                                    "with the fits, c_R, c_s, c_p and the experimental band")
    if "rho" in data:
        t, f, fits, _ = data["rho"]
        figs["fig4b_speed_vs_rho"] = (figure_scaling(t, f, best_slice(fits, RHO_KEY), "speed"),
                                      "Fig. 4b: forward front speed against density, with the fit")
    source = "3d" if "3d" in data and best_slice(data["3d"][2], E_KEY) is not None else "E"
    if source in data:
        t, f, fits, _ = data[source]
        chosen = best_slice(fits, E_KEY)
        at = f", {_slice_label(chosen)}" if chosen is not None else ""
        figs["fig4c_frequency_vs_E"] = (figure_scaling(t, f, chosen, "frequency"),
                                        "Fig. 4c: frequency of forward fronts crossing the scratch "
                                        f"line against E ({'3D runs' if source == '3d' else '2D runs: no 3D slice'}{at})")
    table, _ = combined(data)
    figs["master_curve"] = (figure_master_curve(table, m, unfitted),
                            "The master curve: forward front speed / c_R against V / c_R, every run "
                            "(the fit: the E and density studies' 2D runs)")
    return figs, notes


# ---- the page -----------------------------------------------------------------------------------------

def _settings_table(preset) -> pd.DataFrame:
    """The preset's keys: those every study shares once (study "all"), then each study's own."""
    studies = preset.studies
    common = {k: v for k, v in studies[0].fixed.items()
              if all(k in s.fixed and s.fixed[k] == v for s in studies)} if studies else {}
    rows = [{"study": "all", "key": k, "value": json.dumps(v)} for k, v in common.items()]
    for study in studies:
        rows += [{"study": study.name, "key": k, "value": json.dumps(v)}
                 for k, v in study.fixed.items() if k not in common]
        rows += [{"study": study.name, "key": f"{k} (axis)", "value": json.dumps(v)}
                 for k, v in study.axes.items()]
    return pd.DataFrame(rows)


def commit_text() -> str:
    """The git commit of the code, shortened to 12 digits (+dirty), or "unknown", for a page."""
    from detachwave.sweep.converge import git_commit
    commit = git_commit()
    return commit[:12] + ("+dirty" if commit.endswith("+dirty") else "")


def write_page(preset, out_dir: Path, outcomes, *, figure_format: str = "png",
               command: str = "detachwave reproduce", full_cost: tuple = ()) -> Path:
    """DIR/reproduction.md (+ reproduction.json and the figures in DIR/reproduction/);
    ``full_cost``: the lines of the full variant's estimated cost, shown on the page."""
    from detachwave._version import __version__
    from detachwave.plot.report import _save
    from detachwave.sweep import store
    from detachwave.sweep.document import Block, to_markdown

    out_dir = Path(out_dir)
    data = {}
    for o in outcomes:
        table, fronts, fits, meta = study_data(o.folder)
        meta["_folder"] = o.folder
        data[o.name] = (table, fronts, fits, meta)
    from detachwave.sweep import reproduce_parameters as P

    claims_data, parameter_data = P.split(data)
    claims = (claim_rows(claims_data) if claims_data else
              untested_claims("no claims study (only parameter studies ran)"))
    exponents = exponents_table(claims_data)
    every, _ = combined(data)
    m = master_curve(combined(claims_data)[0] if claims_data else every.iloc[:0])
    figs, notes = all_figures(preset, data, m, unfitted=tuple(parameter_data))
    parameters = P.parameter_tables(parameter_data)
    if parameters:
        figs[P.FIGURE] = (P.figure_parameters(parameters, {n: d[3].get("axes", {}) for n, d
                                                           in parameter_data.items()}),
                          "The parameter studies: front speeds / c_R of every run, with its c_p / c_R")
    folder = out_dir / FIGURES
    folder.mkdir(exist_ok=True)
    shown = {}
    for name, (fig, caption) in figs.items():
        path, suffix = _save(fig, folder / name, figure_format)
        shown[name] = (f"{FIGURES}/{path}", caption + suffix)
    from detachwave.sweep.converge import _jsonable
    commit = commit_text()
    blocks = [Block("heading", "The reproduction study" + (" (QUICK VARIANT)" if preset.quick else ""), 1),
              Block("text", f"Generated by `{command}` (detachwave {__version__}"
                    + (f", commit {commit}" if commit != "unknown" else "") + f", {store.now()}): not written by hand. "
                    f"Preset `{preset.name}` ({preset.source.name}): {preset.description}.")]
    if preset.quick:
        blocks.append(Block("text", "**This is the quick variant (`--quick`): coarse meshes and short "
                            "runs made to test the pipeline in CI. Its numbers are unconverged and are "
                            f"not evidence for or against any claim.** ({preset.quick_description})"))
    runs = ", ".join(f"{o.name}: {o.total} runs ({o.failed} failed)" for o in outcomes)
    worker = every["run_time"].astype(float).sum()
    blocks += [Block("text", f"Studies: {runs}; worker time {worker:.0f} s in all. Each study is a sweep "
                     "folder with its own report: " + ", ".join(f"`{o.name}/report/report.md`"
                                                              for o in outcomes) + "."),
               Block("heading", "Claims of the paper"),
               Block("text", "Each claim's rule is that of detachwave.sweep.claims, applied to every subset "
                     "of the runs (a study at one sliding speed, or a fitted slice); reproduced = every "
                     "tested subset, partly = some, not reproduced = none. Rules and intervals: "
                     "detachwave/sweep/reproduce_figures.py. `mesh` is the element size at the contact."),
               Block("table", claims[["claim", "paper", "measured", "interval_95", "verdict", "mesh",
                                      "subsets"]]),
               Block("heading", "Exponents y = A x^b (95 % bootstrap intervals)"),
               Block("table", exponents) if len(exponents) else Block("text", "no fit: no slice with two "
                                                                       "or more values done"),
               Block("heading", "The master curve"),
               Block("text", f"{m['statement']}. Rule: module docstring of "
                     "detachwave.sweep.reproduce_figures (COLLAPSE_RATIO = "
                     f"{COLLAPSE_RATIO}, FLAT_SCATTER = {FLAT_SCATTER}).")]
    if "master_curve" in shown:
        blocks += [Block("image", shown["master_curve"][0], alt=shown["master_curve"][1]),
                   Block("text", shown["master_curve"][1])]
    if parameters:
        blocks += [Block("heading", "What the paper left unstated: the parameter studies"),
                   Block("text", "A study with an axis other than E, density and the sliding speed "
                         "(module docstring of detachwave.sweep.reproduce_parameters) is left out of the "
                         "claims and exponents above and of the master curve's fit (its runs are drawn "
                         "there, marked not fitted). Per run: its wave speeds, its fronts, and three "
                         "answers, each the paper's own rule of detachwave.sweep.claims applied to that "
                         "run alone: fronts between c_R and c_p (claim 4), rebound faster than forward "
                         "(claim 2's part), no slip in contact (claim 1); - = not tested (no such fronts, "
                         "or a failed run).")]
        for name, frame in parameters.items():
            axes = parameter_data[name][3].get("axes", {})
            blocks += [Block("text", f"Study `{name}` ({len(frame)} runs, the first is the reference "
                             f"the others change one setting from): {P.summary(frame, axes)}."),
                       Block("table", frame.drop(columns=["study"]))]
        blocks += [Block("image", shown[P.FIGURE][0], alt=shown[P.FIGURE][1]),
                   Block("text", shown[P.FIGURE][1])]
    blocks.append(Block("heading", "The paper's figures"))
    for name, (path, caption) in shown.items():
        if name not in ("master_curve", P.FIGURE):
            blocks += [Block("text", caption), Block("image", path, alt=caption)]
    for note in notes.values():
        blocks.append(Block("text", f"Missing: {note}."))
    blocks += [Block("heading", "Run settings (the preset)"), Block("table", _settings_table(preset)),
               Block("heading", "Evidence of the claims (detachwave.sweep.claims)"),
               Block("table", claims[["claim", "evidence"]]),
               Block("heading", "Cost"),
               Block("text", f"Worker time of these runs: {worker:.0f} s. Estimated cost of the full "
                     f"variant of preset `{preset.name}` (detachwave.run.estimate, as `--dry-run` "
                     "prints it): " + ("; ".join(full_cost) or "not computed") + "."),
               Block("heading", "Commands"),
               Block("text", f"`{command}` made this page; rerun it to resume. Each study's report: "
                     + ", ".join(f"`detachwave report DIR/{o.name}`" for o in outcomes) + ". The cost of "
                     f"the full variant: `detachwave reproduce -o DIR --preset {preset.name} --dry-run`. "
                     "docs/reproduction.md is a verbatim copy of this page with its figures "
                     "(`cp DIR/reproduction.md docs/ && cp -r DIR/reproduction docs/`), to be made "
                     "from the full variant (without --quick).")]
    page = out_dir / "reproduction.md"
    page.write_text(to_markdown(blocks))
    numbers = {"preset": preset.name, "quick": preset.quick, "command": command,
               "claims": claims.to_dict("records"), "exponents": exponents.to_dict("records"),
               "master_curve": m, "figures": {k: v[0] for k, v in shown.items()}, "notes": notes,
               "parameters": {name: frame.to_dict("records") for name, frame in parameters.items()}}
    (out_dir / "reproduction.json").write_text(json.dumps(_jsonable(numbers), indent=2, default=str) + "\n")
    return page
