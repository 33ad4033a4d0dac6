"""Does a pendulum pass on a heavy arm give the fronts of the constant-speed (two-step) model?

A heavy arm keeps its speed (the speed check of tests/run/test_pendulum.py: the gap to the free arm
falls as 1/I), but a pass still differs from the two-step model by its arc: the interference
grows and falls as the sample swings by. On a long arm the arc is flat near its lowest point:
with L the arm's length, V the speed and d the interference, the rigid sample's depth is
d - (V (t - t_b))^2 / (2 L), within ``DEPTH_FRACTION`` of d for |t - t_b| < w =
sqrt(2 L (1 - DEPTH_FRACTION) d) / V. So the fronts of that window are compared with those of a
two-step run at indentation d and speed V, over a window of the same length that starts
``SETTLE`` after its start of sliding (the two-step run indents from rest, the pass arrives
already sliding: the start-up transients differ and are left out).

Measured for each element size at the contact (the same analysis, ``detachwave.analysis.analyze``
with ``t_min``/``t_max``, default options): forward and rebound front counts and median speeds,
the forward fronts' crossing frequency at x = 0, and mean Ft/Fn over the window; the changes
pass -> two-step are set against the tolerances of the convergence study (docs/convergence.md):
median forward speed 3 %, rebound 5 %, crossing frequency 5 % or within the combined standard
errors, mean Ft/Fn 3 %.

Usage::

    python examples/pendulum_heavy_arm.py -o runs/heavy_arm                 # 0.1 mm (~2 min on one core)
    python examples/pendulum_heavy_arm.py -o runs/heavy_arm --sizes 1e-4,5e-5
    python examples/pendulum_heavy_arm.py -o runs/heavy_arm_deep --sizes 1e-4,5e-5 --interference 1e-3 \
        --arm-length 2 --depth-fraction 0.95                                   # the demo's depth

Runs that exist (``OUT/<case>/h<size>mm/result.nc``) are reused. Writes ``OUT/heavy_arm.csv`` and
``OUT/heavy_arm.md``; docs/pendulum.md gives the table. Runs against the installed package.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import pandas as pd

import detachwave as dw
from detachwave.analysis import analyze
from detachwave.sweep.document import markdown_table

ARM_LENGTH = 5.0           # m: a flat arc (the paper's arm is 0.63 m)
ARM_MASS = 1.0e6           # kg per metre of depth: the speed changes by ~1e-7 of V over the pass
SPEED = 3.0                # m/s
INTERFERENCE = 1.0e-4      # m, the pass's lowest point below first touch = the two-step indentation
DEPTH_FRACTION = 0.9       # the window: the rigid depth within 10 % of d
SETTLE = 1.0e-3            # s after the two-step start of sliding before its window opens
TOLERANCE = {"forward_median_speed": 0.03, "rebound_median_speed": 0.05, "crossing_frequency": 0.05,
             "ft_fn": 0.03}


def half_window() -> float:
    """w (s): the half-length of the near-constant-depth window around the lowest point."""
    return math.sqrt(2 * ARM_LENGTH * (1 - DEPTH_FRACTION) * INTERFERENCE) / SPEED


def configure(arm_length: float, interference: float, depth_fraction: float) -> None:
    """Set the case (the module's constants) from the command line."""
    global ARM_LENGTH, INTERFERENCE, DEPTH_FRACTION
    ARM_LENGTH, INTERFERENCE, DEPTH_FRACTION = arm_length, interference, depth_fraction


def overrides(case: str, h: float) -> list[str]:
    common = [f"geometry.element_size_contact={h!r}", "output.frame_interval=2e-6"]
    if case == "pendulum":
        return common + ["loading.mode=pendulum", f"loading.arm_length={ARM_LENGTH!r}",
                         f"loading.arm_mass={ARM_MASS!r}", f"loading.pendulum_interference={INTERFERENCE!r}",
                         f"loading.pendulum_speed={SPEED!r}", "loading.pendulum_start_gap=5e-6",
                         # from the start to the window's end and 0.2 ms beyond (not the whole pass)
                         f"loading.pendulum_time={pendulum_end()!r}"]
    return common + [f"loading.indentation_depth={INTERFERENCE!r}", f"loading.sliding_velocity={SPEED!r}",
                     f"loading.sliding_time={SETTLE + 2 * half_window() + 1e-4!r}"]


def pendulum_end() -> float:
    """The pass's duration (s): from 5 um above the glass to the window's end + 0.2 ms."""
    approach = math.sqrt(2 * ARM_LENGTH * (INTERFERENCE + 5e-6)) / SPEED
    return approach + half_window() + 2e-4


def run(case: str, h: float, folder: Path):
    path = folder / "result.nc"
    if not path.exists():
        config = dw.load_config(overrides=overrides(case, h))
        dw.simulate(config, folder, overwrite=True, progress=False, analyze=False)
    return dw.open_result(path)


def window(ds, case: str) -> tuple[float, float]:
    if case == "pendulum":
        t_b = float(ds.attrs["pendulum_bottom_time"])
        return t_b - half_window(), t_b + half_window()
    t0 = float(ds.attrs["sliding_start_time"]) + SETTLE
    return t0, t0 + 2 * half_window()


def measure(ds, case: str) -> dict:
    t0, t1 = window(ds, case)
    a = analyze(ds, t_min=t0, t_max=t1)
    fronts = a.fronts
    row = {"window_start_s": t0, "window_end_s": t1}
    for kind in ("forward", "rebound"):
        sel = fronts[fronts["kind"] == kind] if len(fronts) else fronts
        row[f"{kind}_fronts"] = int(len(sel))
        row[f"{kind}_median_speed"] = float(sel["speed_mean"].median()) if len(sel) else math.nan
    f = a.frequency
    ok = f is not None and np.size(f.front_crossing_times) >= 3
    row["crossing_frequency"] = float(f.front_mean) if ok else math.nan
    row["crossing_frequency_se"] = float(f.front_uncertainty) if ok else math.nan
    t = np.asarray(ds["time"].values, float)
    keep = (t >= t0) & (t <= t1) & (np.asarray(ds["normal_force"].values) != 0)
    row["ft_fn"] = float(np.mean(ds["tangential_force"].values[keep] / ds["normal_force"].values[keep]))
    row["normal_force_mean"] = float(np.mean(ds["normal_force"].values[keep]))
    if "sample_speed" in ds:
        v = np.asarray(ds["sample_speed"].values, float)[keep]
        row["speed_spread"] = float((v.max() - v.min()) / SPEED)
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--out", type=Path, required=True)
    ap.add_argument("--sizes", default="1e-4", help="element sizes at the contact (m), comma-separated")
    ap.add_argument("--interference", type=float, default=INTERFERENCE, help="d (m): the pass's depth at "
                    "its lowest point and the two-step indentation")
    ap.add_argument("--arm-length", type=float, default=ARM_LENGTH, help="L (m)")
    ap.add_argument("--depth-fraction", type=float, default=DEPTH_FRACTION, help="the window: rigid depth "
                    "above this fraction of d")
    args = ap.parse_args()
    configure(args.arm_length, args.interference, args.depth_fraction)
    rows = []
    for h in (float(s) for s in args.sizes.split(",")):
        measured = {}
        for case in ("pendulum", "two_step"):
            ds = run(case, h, args.out / case / f"h{h * 1e3:g}mm")
            measured[case] = measure(ds, case)
            rows.append({"h_contact_m": h, "case": case, **measured[case]})
        p, s = measured["pendulum"], measured["two_step"]
        change = {"h_contact_m": h, "case": "change (two-step - pass) / two-step"}
        for key in TOLERANCE:
            change[key] = (s[key] - p[key]) / s[key] if s[key] else math.nan
        se = math.hypot(p["crossing_frequency_se"], s["crossing_frequency_se"])
        change["crossing_frequency_se"] = (s["crossing_frequency"] - p["crossing_frequency"]) / se if se else math.nan
        rows.append(change)
        verdict = {k: abs(change[k]) <= tol for k, tol in TOLERANCE.items()}
        verdict["crossing_frequency"] |= abs(change["crossing_frequency_se"]) <= 1
        rows.append({"h_contact_m": h, "case": "within tolerance", **{k: bool(v) for k, v in verdict.items()}})
    table = pd.DataFrame(rows)
    args.out.mkdir(parents=True, exist_ok=True)
    table.to_csv(args.out / "heavy_arm.csv", index=False)
    (args.out / "heavy_arm.md").write_text(markdown_table(table) + "\n")
    print(table.to_string(index=False))


if __name__ == "__main__":
    main()
