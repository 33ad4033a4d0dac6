"""Regime map of the 2D half-disk: where do detachment waves appear?

Runs the paper's 2D case (the full half-disk) over the paper's moduli, friction pairs
(mu_s, mu_k), indentation depth and sliding speed, measures every run with
:func:`detachwave.analyze` plus a few raw diagnostics, and classifies it with the rule in
:func:`classify` (also written out in docs/regime-map.md)::

    python examples/regime_map.py            # full map: 3 x 4 x 3 x 3 = 108 runs
    python examples/regime_map.py --jobs 2   # the same on two processes
    python examples/regime_map.py --quick    # smoke path: 2 short runs, < 60 s
    python examples/regime_map.py -o DIR     # where regime_map.csv and regime_map.png go

Each run folder is deleted after it is measured unless ``--keep-runs`` is given.
"""
from __future__ import annotations

import argparse
import concurrent.futures
import itertools
import os
import math
import shutil
import time
from pathlib import Path

import numpy as np

import detachwave as dw
from detachwave.config.load import tomllib
from detachwave.errors import SimulationUnstable
from detachwave.sweep.metrics import number as _f

# ---------------------------------------------------------------------------------------------
# The map
MODULI = [0.3e6, 1.1e6, 1.5e6]                     # Pa, the paper's three materials
FRICTION_PAIRS = [(1.0, 0.8), (1.5, 1.0), (2.0, 1.5), (3.0, 2.0)]
INDENTATIONS = [0.5e-3, 1.0e-3, 2.0e-3]           # m
VELOCITIES = [1.0, 3.0, 8.0]                       # m/s, the experiments' range

# Settings of every map run (coarser than the defaults so that the map fits in ~20 min).
MAP_SETTINGS = {
    "geometry.element_size_contact": 1.5e-4,       # m (default 1.0e-4)
    "loading.sliding_time": 4.0e-3,                # s (default 6.0e-3)
}
# Smoke path: two points, a coarser mesh and a shortened procedure (< 60 s in all).
QUICK_POINTS = [(1.1e6, (1.5, 1.0), 1.0e-3, 3.0), (0.3e6, (1.0, 0.8), 0.5e-3, 1.0)]
QUICK_SETTINGS = {
    "geometry.element_size_contact": 2.0e-4,
    "loading.indentation_time": 1.0e-3,
    "loading.hold_time": 0.5e-3,
    "loading.sliding_time": 2.0e-3,
}
KNOWN_POINT = QUICK_POINTS[0]                      # the defaults' E, (mu_s, mu_k), depth and speed

# ---------------------------------------------------------------------------------------------
# The classification rule (thresholds; see classify()).
STUCK_SLIP_FRACTION = 0.10      # tracked point's slip / substrate travel below this: stuck
FLICKER_GAP = 20e-6             # m, max gap inside the contact below this: flicker only
CROSS_FRACTION = 0.25           # a forward front "crosses" when it runs >= this x contact length
MIN_CROSSING = 3                # >= this many crossing forward fronts: detachment waves
IN_CONTACT_SLIP = 0.5           # slip of the tracked point made in contact above this: whole-contact slip
STICK_TIME_FRACTION = 0.5       # in-contact frames of the tracked point in stick: stick-slip
# The front tracker cuts one visible front into several pieces (at kinks and flicker); forward
# pieces are chained when the next one starts within CHAIN_DT of the previous one's end and
# within CHAIN_DX of where it ended.
CHAIN_DT = 30e-6                # s
CHAIN_DX = 1.0e-3               # m

CLASSES = ("steady_sliding", "stick_slip", "detachment_waves", "stuck", "flicker_only", "unstable",
           "partial_detachment")
COLUMNS = ["youngs_modulus_mpa", "mu_s", "mu_k", "indentation_mm", "velocity", "cls", "n_forward",
           "n_forward_crossing",
           "median_forward_speed", "speed_ratio_rayleigh", "median_piece_speed", "freq_events_hz", "freq_spectral_hz",
           "freq_forward_hz", "mean_ft_fn", "normal_force", "contact_length_mm", "mean_pressure_kpa",
           "max_detach_gap_mm", "slip_over_travel", "slip_fraction_in_contact",
           "stick_time_fraction", "self_contact_ms", "self_contact_events", "end_ms", "wall_time_s",
           "note"]


def classify(m: dict) -> str:
    """Class of one run from its metrics ``m`` (the rule, in order; the first that applies wins).

    1. ``unstable``: the solver raised SimulationUnstable.
    2. ``stuck``: the tracked bottom point slipped less than STUCK_SLIP_FRACTION of the substrate's
       travel after the ramp (the contact does not move relative to the substrate).
    3. ``flicker_only``: the largest gap inside the contact (between its first and last contacting
       sample, each frame after the ramp) stays below FLICKER_GAP.
    4. ``detachment_waves``: at least MIN_CROSSING forward fronts (chained pieces, see
       :func:`chain_fronts`) each run over at least CROSS_FRACTION of the median contact length.
    5. ``partial_detachment``: the tracked point makes less than IN_CONTACT_SLIP of its slip in
       contact (the slip comes with detachments) but fewer fronts cross the contact.
    6. ``stick_slip``: the contact slips as a whole (slip in contact >= IN_CONTACT_SLIP) and the
       tracked point is in stick for >= STICK_TIME_FRACTION of its in-contact frames;
    7. ``steady_sliding``: whole-contact slip, mostly slipping.
    """
    if m["cls_hint"] == "unstable":
        return "unstable"
    if m["slip_over_travel"] < STUCK_SLIP_FRACTION:
        return "stuck"
    if m["max_detach_gap_mm"] * 1e-3 < FLICKER_GAP:
        return "flicker_only"
    if m["n_forward_crossing"] >= MIN_CROSSING:
        return "detachment_waves"
    if m["slip_fraction_in_contact"] < IN_CONTACT_SLIP:
        return "partial_detachment"
    if m["stick_time_fraction"] >= STICK_TIME_FRACTION:
        return "stick_slip"
    return "steady_sliding"


def chain_fronts(forward) -> list[list]:
    """Forward pieces (rows of the fronts table) chained into whole fronts: a piece continues a
    chain when it starts at most CHAIN_DT after (or 10 us before) the chain's last piece ends,
    within CHAIN_DX of that end, and ends later."""
    chains: list[list] = []
    for _, f in forward.sort_values("t_start").iterrows():
        for chain in chains:
            last = chain[-1]
            if (-10e-6 <= f.t_start - last.t_end <= CHAIN_DT
                    and abs(f.x_start - last.x_end) <= CHAIN_DX and f.t_end > last.t_end):
                chain.append(f)
                break
        else:
            chains.append([f])
    return chains


def measure(ds) -> dict:
    """Metrics of one finished run (SI units unless the name says otherwise)."""
    an = dw.analyze(ds)
    t = np.asarray(ds["time"].values, float)
    t_slide = float(ds.attrs["sliding_start_time"])
    ramp = float(tomllib.loads(ds.attrs["config"])["loading"]["ramp_time"])
    after = t >= t_slide + ramp
    length = np.asarray(ds["contact_length"].values, float)
    l_med = float(np.nanmedian(length[after])) if after.any() else math.nan

    fronts = an.fronts
    fw = fronts[fronts["kind"] == "forward"]
    crossing = [c for c in chain_fronts(fw)
                if abs(c[-1].x_end - c[0].x_start) >= CROSS_FRACTION * l_med]
    # mean speed of a whole front over its run, and the pieces' own mean speeds
    speeds = np.array([abs(c[-1].x_end - c[0].x_start) / (c[-1].t_end - c[0].t_start)
                       for c in crossing])
    pieces = np.array([f.speed_mean for c in crossing for f in c], float)
    c_r = float(ds.attrs["rayleigh_wave_speed"])
    v_med = float(np.median(speeds)) if speeds.size else math.nan

    ft = np.asarray(ds["tangential_force"].values, float)[after]
    fn = np.asarray(ds["normal_force"].values, float)[after]
    ok = np.isfinite(ft) & np.isfinite(fn)
    ft_fn = float(np.mean(np.abs(ft[ok])) / np.mean(fn[ok])) if ok.any() else math.nan

    contact = np.asarray(ds["contact"].values, float)[after]
    gap = np.asarray(ds["gap"].values, float)[after]
    max_gap = 0.0
    for c_row, g_row in zip(contact, gap):
        on = np.flatnonzero(c_row > 0.5)
        if on.size >= 2:
            inside = g_row[on[0]:on[-1] + 1]
            if np.isfinite(inside).any():
                max_gap = max(max_gap, float(np.nanmax(inside)))

    sub = np.asarray(ds["substrate_displacement"].values, float)[after]
    ux = np.asarray(ds["tracked_ux"].values, float)[after]
    status = np.rint(np.asarray(ds["tracked_status"].values, float)[after]).astype(int)
    travel = float(sub[-1] - sub[0]) if sub.size else math.nan
    slip = float(np.sum(np.abs(np.diff(ux - sub)))) if sub.size > 1 else 0.0
    in_contact = status > 0
    stick_time = float(np.mean(status[in_contact] == 1)) if in_contact.any() else math.nan
    ss = an.stick_slip

    freq = an.frequency
    fold = _f(ds.attrs.get("self_contact_time", -1.0))
    fn_mean = float(np.mean(fn[ok])) if ok.any() else math.nan
    return {
        "n_forward": int(len(fw)), "n_forward_crossing": int(len(crossing)),
        "median_forward_speed": v_med, "speed_ratio_rayleigh": v_med / c_r,
        "median_piece_speed": float(np.median(pieces)) if pieces.size else math.nan,
        "freq_events_hz": _f(freq.mean) if freq else math.nan,
        "freq_spectral_hz": _f(freq.spectral_peak) if freq else math.nan,
        "freq_forward_hz": _f(freq.front_mean) if freq else math.nan,
        "mean_ft_fn": ft_fn, "normal_force": fn_mean,
        "contact_length_mm": l_med * 1e3, "mean_pressure_kpa": fn_mean / l_med * 1e-3,
        "max_detach_gap_mm": max_gap * 1e3,
        "slip_over_travel": slip / travel if travel > 0 else math.nan,
        "slip_fraction_in_contact": _f(ss.fraction_in_contact) if ss else math.nan,
        "stick_time_fraction": stick_time,
        "self_contact_ms": (fold - float(ds.attrs["sliding_start_time"])) * 1e3 if fold >= 0 else math.nan,
        "self_contact_events": int(ds.attrs.get("self_contact_events", 0)),
        "end_ms": (float(t[-1]) - float(ds.attrs["sliding_start_time"])) * 1e3,
        "cls_hint": "",
    }


def run_point(modulus, pair, depth, velocity, settings: dict, work: Path, keep: bool = False) -> dict:
    """Simulate and measure one point; returns a row of COLUMNS."""
    mu_s, mu_k = pair
    name = f"E{modulus * 1e-6:g}MPa_mus{mu_s:g}_muk{mu_k:g}_d{depth * 1e3:g}mm_V{velocity:g}"
    overrides = [f"material.youngs_modulus={modulus}",
                 f"contact.static_friction={mu_s}", f"contact.kinetic_friction={mu_k}",
                 f"loading.indentation_depth={depth}", f"loading.sliding_velocity={velocity}"]
    overrides += [f"{k}={v}" for k, v in settings.items()]
    out = work / name
    row = {"youngs_modulus_mpa": modulus * 1e-6, "mu_s": mu_s, "mu_k": mu_k,
           "indentation_mm": depth * 1e3, "velocity": velocity, "note": ""}
    start = time.perf_counter()
    try:
        ds = dw.simulate(dw.load_config(overrides=overrides), out, progress=False,
                         overwrite=True, analyze=False)
        row["wall_time_s"] = time.perf_counter() - start
        row.update(measure(ds))
    except SimulationUnstable as err:
        row["wall_time_s"] = time.perf_counter() - start
        row["note"] = " ".join(str(err).split())[:300]
        row.update({k: math.nan for k in COLUMNS if k not in row})
        row["cls_hint"] = "unstable"
        try:  # when it blew up and whether the surface had folded before
            part = dw.open_result(out / "result.nc")
            t0 = float(part.attrs.get("sliding_start_time", math.nan))
            row["end_ms"] = (float(part["time"].values[-1]) - t0) * 1e3
            fold = _f(part.attrs.get("self_contact_time", -1.0))
            row["self_contact_ms"] = (fold - t0) * 1e3 if fold >= 0 else math.nan
        except Exception:  # noqa: BLE001 - partial file unreadable: leave NaN
            pass
    row["cls"] = classify(row)
    row.pop("cls_hint", None)
    if not keep:
        shutil.rmtree(out, ignore_errors=True)
    return row


def plot_map(df, path: Path, settings: dict) -> None:
    """One panel per (modulus, indentation): colour = class, text = median crossing-front speed."""
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    colours = {"steady_sliding": "#9ecae1", "stick_slip": "#fdd0a2", "detachment_waves": "#74c476",
               "stuck": "#969696", "flicker_only": "#dadaeb", "unstable": "#fb6a4a",
               "partial_detachment": "#fdae6b"}
    cmap = ListedColormap([colours[c] for c in CLASSES])
    moduli = sorted(df["youngs_modulus_mpa"].unique())
    depths = sorted(df["indentation_mm"].unique())
    pairs = sorted({(a, b) for a, b in zip(df["mu_s"], df["mu_k"])})
    vels = sorted(df["velocity"].unique())
    fig, axes = plt.subplots(len(moduli), len(depths), figsize=(4.0 * len(depths), 3.3 * len(moduli) + 1.0),
                             squeeze=False, layout="constrained")
    for row_axes, modulus in zip(axes, moduli):
        for ax, depth in zip(row_axes, depths):
            grid = np.full((len(pairs), len(vels)), np.nan)
            sel = df[(df["indentation_mm"] == depth) & (df["youngs_modulus_mpa"] == modulus)]
            for _, r in sel.iterrows():
                i, j = pairs.index((r["mu_s"], r["mu_k"])), vels.index(r["velocity"])
                grid[i, j] = CLASSES.index(r["cls"])
                v = r["median_forward_speed"]
                text = r["cls"].replace("_", "\n") if r["cls"] != "detachment_waves" else ""
                if np.isfinite(v) and r["cls"] == "detachment_waves":
                    text = f"{v:.1f} m/s\n({int(r['n_forward_crossing'])} fronts)"
                elif np.isfinite(v) and r["cls"] != "unstable":
                    text += f"\n{v:.1f} m/s"
                ax.text(j, i, text, ha="center", va="center", fontsize=7)
            ax.imshow(np.ma.masked_invalid(grid), cmap=cmap, vmin=-0.5, vmax=len(CLASSES) - 0.5,
                      origin="lower", aspect="auto")
            ax.set_xticks(range(len(vels)), [f"{v:g}" for v in vels])
            ax.set_yticks(range(len(pairs)), [f"({a:g}, {b:g})" for a, b in pairs])
            ax.set_xlabel("sliding speed $V$ (m/s)")
            ax.set_ylabel(r"$(\mu_s, \mu_k)$")
            ax.set_title(f"$E$ = {modulus:g} MPa, indentation {depth:g} mm", fontsize=9)
    fig.legend(handles=[Patch(color=colours[c], label=c) for c in CLASSES], loc="outside lower center",
               ncol=4, fontsize=8, frameon=False)
    s = ", ".join(f"{k.split('.')[-1]}={v:g}" for k, v in settings.items())
    fig.suptitle(f"detachwave 2D full half-disk regime map ({s}); text: median speed of the crossing "
                 "forward fronts", fontsize=9)
    fig.savefig(path, dpi=130)
    plt.close(fig)


def _run_row(args) -> dict:
    """One point in a worker process (one numba thread each)."""
    return run_point(*args)


def main(quick: bool = False, out="regime-map", keep_runs: bool = False, verbose: bool = True,
         jobs: int = 1):
    """Run the map (or the smoke path), write ``out/regime_map.csv`` and ``out/regime_map.png``;
    returns the table (pandas DataFrame). ``jobs`` > 1 runs the points in that many processes."""
    import pandas as pd

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    work = out / "runs"
    if quick:
        points, settings = QUICK_POINTS, QUICK_SETTINGS
    else:
        points = list(itertools.product(MODULI, FRICTION_PAIRS, INDENTATIONS, VELOCITIES))
        settings = MAP_SETTINGS
    tasks = [(*p, settings, work, keep_runs) for p in points]
    rows, start = [], time.perf_counter()
    if jobs > 1:
        os.environ.setdefault("NUMBA_NUM_THREADS", "1")
        pool = concurrent.futures.ProcessPoolExecutor(jobs)
        results = pool.map(_run_row, tasks)
    else:
        pool, results = None, map(_run_row, tasks)
    for k, row in enumerate(results, 1):
        rows.append(row)
        if verbose:
            print(f"[{k}/{len(points)}] E={row['youngs_modulus_mpa']:g} MPa mu=({row['mu_s']:g},"
                  f"{row['mu_k']:g}) d={row['indentation_mm']:g} mm V={row['velocity']:g} m/s -> "
                  f"{row['cls']:16s} fronts={row['n_forward_crossing']} "
                  f"v={row['median_forward_speed']:.1f} p={row['mean_pressure_kpa']:.0f} kPa "
                  f"self-contact={row['self_contact_events']} ({row['wall_time_s']:.0f} s) "
                  f"{row['note'][:80]}", flush=True)
        df = pd.DataFrame(rows, columns=COLUMNS)
        df.to_csv(out / "regime_map.csv", index=False)     # written after every point
    if pool is not None:
        pool.shutdown()
    if not keep_runs:
        shutil.rmtree(work, ignore_errors=True)
    plot_map(df, out / "regime_map.png", settings)
    if verbose:
        print(f"total wall time {time.perf_counter() - start:.0f} s -> {out / 'regime_map.csv'}")
    return df


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smoke path (2 short runs)")
    parser.add_argument("-o", "--out", default="regime-map", help="output folder")
    parser.add_argument("--keep-runs", action="store_true", help="keep every run folder")
    parser.add_argument("--jobs", type=int, default=1, help="processes (one numba thread each)")
    args = parser.parse_args()
    main(quick=args.quick, out=args.out, keep_runs=args.keep_runs, jobs=args.jobs)
