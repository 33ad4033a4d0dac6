"""Which setting makes mean Ft/Fn move with the mesh? The suspects of issue 14, one at a time.

Each *setting* is the demo case (the paper's full half-disk, 1 mm indentation, 3 m/s) with
slip-weakening friction and one change; each runs at two (or more) element sizes at the contact.
For every run the table gives the quantities of ``detachwave converge`` (the same analysis,
:func:`detachwave.sweep.converge.level_metrics`, over the common window of the setting's levels)
and the power budget behind the mean friction force:

    V <Ft> = P_friction + P_viscous + P_normal + dE_stored/dt

(P_friction = ALLFD rate, P_viscous = ALLVD rate: bulk viscosity, mesh damping and the Prony
branches, P_normal = V <Ft> - ALLWK rate: the work of the normal contact forces, i.e. the energy
the kinematic contact removes at each landing node; dE_stored/dt = (ALLKE + ALLIE) rate). Rates
are taken over the window from the end of the ramp to the common end. Two further estimates of the
friction coefficient are printed: Ft/Fn over the late window (from 1 ms after the start of
sliding, after the body has sheared up) and the *dissipation* coefficient
``mu_diss = (P_friction + P_viscous + P_normal) / (V <Fn>)``, the steady-state value without the
energy still being stored at the window's end. The standard error of mean Ft/Fn is from batch
means (6 batches).

Usage::

    python examples/convergence_suspects.py -o runs/suspects            # the docs' table (~1 h on one core)
    python examples/convergence_suspects.py -o runs/suspects --quick    # demo-quick times, 0.2 / 0.1 mm (~1-2 min)
    python examples/convergence_suspects.py -o runs/suspects --settings sw,sw_prakash_clifton_10um --sizes 2e-4,1e-4,5e-5

Runs that exist in ``OUT/<setting>/h<size>`` (with a result.nc) are reused; ``--rerun`` redoes
them. Writes ``OUT/suspects.csv`` and ``OUT/suspects.md``. docs/convergence.md gives the table
and what it says. Runs against the installed package (``pip install -e .``).
"""
from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

import detachwave as dw
from detachwave.run.demo import demo_base
from detachwave.sweep.converge import level_metrics

SW = ["contact.friction_law=slip_weakening"]              # D_c = 0.1 mm (the default distance)
PRONY = ["solver.mesh_damping_ratio=0", "material.youngs_modulus=1.222e6",   # docs/viscoelasticity.md
         "material.prony_g=[0.1]", "material.prony_tau=[3e-6]"]
SETTINGS = {
    "coulomb": [],
    "sw": SW,
    "sw_no_damping": SW + ["solver.mesh_damping_ratio=0"],
    "sw_tolerance_0": SW + ["output.contact_tolerance=0"],
    "sw_penalty": SW + ["contact.enforcement=penalty"],
    "sw_dc_0.2mm": SW + ["contact.slip_weakening_distance=2e-4"],
    "sw_prony": SW + PRONY,
    "sw_prakash_clifton": SW + ["contact.normal_stress_regularization=1e-4",      # L = D_c, L / v* = 0.1 ms
                                "contact.normal_stress_reference_velocity=1.0"],
    "sw_prakash_clifton_10um": SW + ["contact.normal_stress_regularization=1e-5",  # L = 10 um, L / v* = 10 us
                                     "contact.normal_stress_reference_velocity=1.0"],
    "sw_prakash_clifton_10um_tolerance_0": SW + ["contact.normal_stress_regularization=1e-5",
                                                 "contact.normal_stress_reference_velocity=1.0",
                                                 "output.contact_tolerance=0"],
    # and the Prony preset instead of the mesh damping
    "sw_prakash_clifton_10um_tolerance_0_prony": SW + ["contact.normal_stress_regularization=1e-5", "contact.normal_stress_reference_velocity=1.0",
                      "output.contact_tolerance=0"] + PRONY,
}
DEFAULT_SETTINGS = ["sw", "sw_no_damping", "sw_tolerance_0", "sw_penalty", "sw_dc_0.2mm", "sw_prony",
                    "sw_prakash_clifton", "sw_prakash_clifton_10um",
                    "sw_prakash_clifton_10um_tolerance_0", "sw_prakash_clifton_10um_tolerance_0_prony"]
QUICK = ["loading.indentation_time=1e-3", "loading.hold_time=0.8e-3", "loading.sliding_time=2.5e-3"]
LATE = 1.0e-3        # s after the start of sliding: the late window of Ft/Fn


def run_one(overrides: list[str], h: float, folder: Path, rerun: bool):
    """result.nc of one run (simulated unless it is there); a blow-up keeps its frames."""
    path = folder / "result.nc"
    if rerun or not path.exists():
        config = dw.load_config(base=demo_base(), overrides=[*overrides,
                                                             f"geometry.element_size_contact={h!r}"])
        try:
            dw.simulate(config, folder, overwrite=True, progress=False, analyze=False)
        except Exception as err:  # noqa: BLE001  (a blow-up is a result: its frames are kept)
            print(f"  {folder}: {type(err).__name__}: {err}")
    return dw.open_result(path) if path.exists() else None


def batch_se(x: np.ndarray, n: int = 6) -> float:
    means = np.array([b.mean() for b in np.array_split(x, n) if b.size])
    return float(means.std(ddof=1) / np.sqrt(means.size)) if means.size > 1 else math.nan


def budget(ds, t_end: float, ramp: float) -> dict:
    """Power budget (W/m) and friction estimates over [sliding start + ramp, t_end]."""
    t = np.asarray(ds["time"].values, float)
    t0, v = float(ds.attrs["sliding_start_time"]), float(ds.attrs["sliding_velocity"])
    keep = (t >= t0 + ramp) & (t <= t_end * (1 + 1e-12))
    i0, i1 = np.flatnonzero(keep)[[0, -1]]
    span = t[i1] - t[i0]
    ft = np.asarray(ds["tangential_force"].values, float)
    fn = np.asarray(ds["normal_force"].values, float)
    rate = {n: float(ds[n].values[i1] - ds[n].values[i0]) / span
            for n in ("ALLWK", "ALLFD", "ALLVD", "ALLKE", "ALLIE")}
    p_in = float(ft[keep].mean()) * v
    p_normal = p_in - rate["ALLWK"]
    # batch means of mu_diss: the same budget over 6 consecutive pieces of the window
    pieces = np.array_split(np.flatnonzero(keep), 6)
    mu_b = []
    for idx in pieces:
        a, b = idx[0], idx[-1]
        dt_b = t[b] - t[a]
        d = {n: float(ds[n].values[b] - ds[n].values[a]) / dt_b for n in ("ALLWK", "ALLFD", "ALLVD")}
        p_n = float(ft[idx].mean()) * v - d["ALLWK"]
        mu_b.append((d["ALLFD"] + d["ALLVD"] + p_n) / (v * float(fn[idx].mean())))
    mu_b = np.array(mu_b)
    late = (t >= t0 + LATE) & (t <= t_end * (1 + 1e-12)) & (fn != 0)
    fn_mean = float(fn[keep].mean())
    return {
        "ft_fn_se": batch_se(ft[keep & (fn != 0)] / fn[keep & (fn != 0)]),
        "ft_fn_late": float(np.mean(ft[late] / fn[late])),
        "mu_diss_se": float(mu_b.std(ddof=1) / np.sqrt(mu_b.size)),
        "mu_diss": (rate["ALLFD"] + rate["ALLVD"] + p_normal) / (v * fn_mean),
        "normal_force_mean": fn_mean, "power_in": p_in, "power_friction": rate["ALLFD"],
        "power_viscous": rate["ALLVD"], "power_normal": p_normal,
        "power_stored": rate["ALLKE"] + rate["ALLIE"],
        "energy_error": float(np.nanmax(np.abs(ds["ETOTAL"].values)) /
                              np.nanmax(np.abs(ds["ALLWK"].values))),
    }


def measure(setting: str, sizes: list[float], out: Path, quick: bool, rerun: bool) -> list[dict]:
    overrides = SETTINGS[setting] + (QUICK if quick else [])
    runs = [(h, run_one(overrides, h, out / setting / f"h{h * 1e3:g}mm", rerun)) for h in sizes]
    ends = [float(ds["time"].values[-1]) for _, ds in runs if ds is not None]
    t_end = min(ends) if ends else math.nan
    rows = []
    for h, ds in runs:
        row = {"setting": setting, "h_contact_m": h}
        cache = out / setting / f"h{h * 1e3:g}mm" / "suspects_row.json"
        if ds is not None and not rerun and cache.exists():
            kept = json.loads(cache.read_text())
            if kept.get("window_end_s") == t_end:         # measured over the same window
                rows.append(kept)
                continue
        if ds is None:
            rows.append({**row, "status": "no result"})
            continue
        ramp = float(dw.load_config(base=demo_base(), overrides=overrides).loading.ramp_time)
        analysis = dw.analyze(ds, t_max=t_end)
        m = level_metrics(ds, analysis, ramp, t_end)
        row.update({
            "status": str(ds.attrs.get("termination", "")), "end_s": float(ds["time"].values[-1]),
            "window_end_s": t_end, "n_elements": m["n_elements"], "time_step_s": m["time_step"],
            "wall_s": m["wall_time"], "N_c": float(ds.attrs.get("cohesive_zone_elements", math.nan)),
            "cohesive_zone_m": float(ds.attrs.get("cohesive_zone_length", math.nan)),
            "ft_fn_mean": m["ft_fn_mean"], **budget(ds, t_end, ramp),
            "onset_s": m["onset_time"], "forward_speed_median_m_s": m["forward_speed_median"],
            "n_forward": m["n_forward"], "n_rebound": m["n_rebound"],
            "front_frequency_hz": m["front_frequency"],
            "front_frequency_se_hz": m["front_frequency_uncertainty"],
            "slip_fraction_in_contact": m["slip_fraction_in_contact"],
            "open_time_fraction": (float(analysis.stick_slip.time_fraction.get("open", math.nan))
                                   if analysis.stick_slip is not None else math.nan),
            "contact_loss_rate_hz": (float(analysis.frequency.mean)
                                     if analysis.frequency is not None else math.nan),
            "contact_length_mean_m": m["contact_length_mean"]})
        rows.append(row)
        cache.write_text(json.dumps(row, default=float))
        print(f"  {setting} h={h * 1e3:g} mm: Ft/Fn {row['ft_fn_mean']:.3f} +- {row['ft_fn_se']:.3f}, "
              f"mu_diss {row['mu_diss']:.3f}, N_c {row['N_c']:.1f}, {row['status']}")
    return rows


def markdown(table: pd.DataFrame) -> str:
    def f(x, spec, scale=1.0):
        return "-" if x is None or not np.isfinite(x) else format(x * scale, spec)
    head = ("| setting | h (mm) | N_c | end | Ft/Fn (+- SE) | Ft/Fn late | mu_diss | P fric / visc / normal / stored (W/m) "
            "| onset (ms) | fwd median (m/s) | crossing freq. (Hz) | energy error |")
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for _, r in table.iterrows():
        if r.get("status") == "no result":
            lines.append(f"| {r.setting} | {r.h_contact_m * 1e3:g} | - | no result |" + " - |" * 8)
            continue
        lines.append(
            f"| {r.setting} | {r.h_contact_m * 1e3:g} | {f(r.N_c, '.1f')} | "
            f"{r.status} {f(r.end_s, '.2f', 1e3)} ms | {f(r.ft_fn_mean, '.3f')} +- {f(r.ft_fn_se, '.3f')} | "
            f"{f(r.ft_fn_late, '.3f')} | {f(r.mu_diss, '.3f')} +- {f(r.mu_diss_se, '.3f')} | "
            f"{f(r.power_friction, '.0f')} / {f(r.power_viscous, '.0f')} / {f(r.power_normal, '.0f')} / "
            f"{f(r.power_stored, '.0f')} | {f(r.onset_s, '.3f', 1e3)} | {f(r.forward_speed_median_m_s, '.2f')} | "
            f"{f(r.front_frequency_hz, '.0f')} +- {f(r.front_frequency_se_hz, '.0f')} | "
            f"{f(r.energy_error, '.2%')} |")
    return "\n".join(lines) + "\n"


def changes(table: pd.DataFrame) -> str:
    """Relative change between the two finest levels of each setting (finer minus coarser, over finer)."""
    cols = ["ft_fn_mean", "ft_fn_late", "mu_diss", "onset_s", "forward_speed_median_m_s", "front_frequency_hz"]
    lines = ["| setting | " + " | ".join(cols) + " | Ft/Fn change / combined SE | mu_diss change / combined SE |",
             "|" + "---|" * (len(cols) + 3)]
    for setting, g in table.groupby("setting", sort=False):
        g = g.sort_values("h_contact_m")
        if len(g) < 2 or "ft_fn_mean" not in g:
            continue
        fine, coarse = g.iloc[0], g.iloc[1]
        rel = [(fine[c] - coarse[c]) / fine[c] if np.isfinite(fine[c]) and fine[c] else math.nan for c in cols]
        z = (fine.ft_fn_mean - coarse.ft_fn_mean) / math.hypot(fine.ft_fn_se, coarse.ft_fn_se)
        zd = (fine.mu_diss - coarse.mu_diss) / math.hypot(fine.mu_diss_se, coarse.mu_diss_se)
        lines.append(f"| {setting} | " + " | ".join("-" if not np.isfinite(x) else f"{x:+.1%}" for x in rel)
                     + f" | {z:+.1f} | {zd:+.1f} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("-o", "--out", default="runs/convergence_suspects", help="output folder")
    parser.add_argument("--quick", action="store_true",
                        help="demo-quick loading times at 0.2 and 0.1 mm, settings sw and sw_prakash_clifton_10um_tolerance_0")
    parser.add_argument("--settings", help=f"comma-separated, of {', '.join(SETTINGS)}")
    parser.add_argument("--sizes", help="element sizes at the contact (m), comma-separated")
    parser.add_argument("--rerun", action="store_true", help="rerun existing runs")
    args = parser.parse_args(argv)
    out = Path(args.out)
    settings = (args.settings.split(",") if args.settings
                else ["sw", "sw_prakash_clifton_10um_tolerance_0"] if args.quick else DEFAULT_SETTINGS)
    unknown = [s for s in settings if s not in SETTINGS]
    if unknown:
        parser.error(f"unknown setting(s) {unknown}; known: {', '.join(SETTINGS)}")
    sizes = ([float(s) for s in args.sizes.split(",")] if args.sizes
             else [2e-4, 1e-4] if args.quick else [1e-4, 5e-5])
    rows = []
    for setting in settings:
        rows += measure(setting, sizes, out, args.quick, args.rerun)
    table = pd.DataFrame(rows)
    out.mkdir(parents=True, exist_ok=True)
    table.to_csv(out / "suspects.csv", index=False, float_format="%.6g")
    text = markdown(table) + "\nBetween the two finest levels:\n\n" + changes(table)
    (out / "suspects.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
