"""What the paper left unstated, measured: the *parameter studies* of a reproduction preset.

A study is a parameter study when one of its axes is not Young's modulus, the density or the
sliding speed (e.g. the preset's ``unstated`` study: K/mu, the friction pair and law, the
indentation, one at a time from the reference run). Such a study tests none of the paper's
claims as stated (they are about the paper's settings), so it is left out of the claims table
and of the exponents, and shown on the page in its own table, one row per run:

* the run's settings (the study's axes) and its wave speeds c_R, c_p;
* the forward fronts: how many, the median of their mean speeds v in m/s, v / c_R, v / c_p and the
  fastest front's mean speed / c_p; the rebound fronts: how many, their median speed / the
  forward median; the scratch-line frequency; mean Ft/Fn; the tracked point's slip in contact;
* three answers per run, each the verdict of the paper's own rule of
  :mod:`detachwave.sweep.claims` applied to that one run (no threshold of this module):
  "fronts between c_R and c_p" (claim 4: its median forward speed inside [c_R, c_p] and at least
  ``FRACTION_INSIDE_MIN`` of its forward fronts inside; the paper's "approaching the longitudinal
  wave velocity"), "rebound faster than forward" (claim 2's part of that name: median rebound
  speed above the median forward speed) and "no slip in contact" (claim 1: slip while in contact
  at most ``SLIP_IN_CONTACT_MAX`` of the tracked point's slip).

The master curve (:mod:`detachwave.sweep.reproduce_figures`) draws the parameter studies' runs
with the others but fits and scores the collapse on the claims studies only, so its numbers are
those of the E and density sweeps.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from detachwave.sweep import claims as cl

E_KEY, RHO_KEY, V_KEY = "material.youngs_modulus", "material.density", "loading.sliding_velocity"
CLAIM_AXES = (E_KEY, RHO_KEY, V_KEY)
FIGURE = "unstated_fronts"
# short column names of the usual axes (any other axis is shown under its own key)
SHORT = {"material.bulk_to_shear_ratio": "K/mu", "contact.static_friction": "mu_s",
         "contact.kinetic_friction": "mu_k", "contact.friction_law": "friction law",
         "contact.slip_weakening_distance": "D_c (mm)", "loading.indentation_depth": "indentation (mm)",
         "material.youngs_modulus": "E (MPa)", "material.density": "rho (kg/m^3)",
         "loading.sliding_velocity": "V (m/s)", "contact.normal_stress_regularization": "L (mm)"}
SCALE = {"contact.slip_weakening_distance": 1e3, "loading.indentation_depth": 1e3,
         "material.youngs_modulus": 1e-6, "contact.normal_stress_regularization": 1e3}
ANSWERS = ("fronts between c_R and c_p", "rebound faster than forward", "no slip in contact")


def is_parameter_study(axes) -> bool:
    """True when the study sweeps a key other than E, the density and the sliding speed."""
    return any(key not in CLAIM_AXES for key in axes)


def split(data: dict) -> tuple[dict, dict]:
    """``{study: (table, fronts, fits, meta)}`` into (claims studies, parameter studies)."""
    claims, parameters = {}, {}
    for name, item in data.items():
        (parameters if is_parameter_study(item[3].get("axes", {})) else claims)[name] = item
    return claims, parameters


def _value(key: str, value):
    if isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool):
        return float(value) * SCALE.get(key, 1.0)
    return value


def run_answers(row: pd.DataFrame, fronts: pd.DataFrame) -> dict[str, str]:
    """The three answers of the module docstring for a one-run table (the claims' own rules)."""
    answers = {ANSWERS[0]: cl.claim_4(row, fronts).verdict, ANSWERS[2]: cl.claim_1(row).verdict}
    d = row[row["status"] == "done"]
    if d.empty or not (d["n_rebound"].astype(float) > 0).any() or not (d["n_forward"].astype(float) > 0).any():
        answers[ANSWERS[1]] = "not tested"
    else:
        faster = cl.claim_2_parts(d)["rebound faster than forward"]
        answers[ANSWERS[1]] = "reproduced" if bool(faster.all()) else "not reproduced"
    word = {"reproduced": "yes", "not reproduced": "no", "not tested": "-"}
    return {k: word[answers[k]] for k in ANSWERS}


def parameter_table(study: str, table: pd.DataFrame, fronts: pd.DataFrame, axes: dict) -> pd.DataFrame:
    """One row per run of a parameter study (module docstring), in the order of its plan."""
    rows = []
    for _, run in table.sort_values("index").iterrows():
        one = table[table["point"] == run["point"]]
        row = {"study": study}
        for key in axes:
            row[SHORT.get(key, key)] = _value(key, run[key])
        done = run["status"] == "done"
        c_r, c_p = float(run["rayleigh_wave_speed"]), float(run["longitudinal_wave_speed"])
        v = float(run["forward_speed_median"]) if done else np.nan
        rebound = float(run["rebound_speed_median"]) if done else np.nan
        ft, fn = float(run.get("tangential_force_mean", np.nan)), float(run.get("normal_force_mean", np.nan))
        row.update({"status": run["status"], "c_R (m/s)": c_r, "c_p (m/s)": c_p,
                    "forward fronts": run["n_forward"] if done else np.nan,
                    "forward median (m/s)": v, "v / c_R": v / c_r, "v / c_p": v / c_p,
                    "fastest forward / c_p": (float(run["forward_speed_max"]) / c_p) if done else np.nan,
                    "rebound fronts": run["n_rebound"] if done else np.nan,
                    "rebound / forward": rebound / v if done and v > 0 else np.nan,
                    "crossing frequency (Hz)": float(run["front_frequency"]) if done else np.nan,
                    "Ft/Fn": abs(ft / fn) if done and fn else np.nan,
                    "slip in contact": float(run["slip_fraction_in_contact"]) if done else np.nan})
        row.update(run_answers(one, fronts) if done else {k: "-" for k in ANSWERS})
        row["point"] = run["point"]
        rows.append(row)
    return pd.DataFrame(rows)


def parameter_tables(parameters: dict) -> dict[str, pd.DataFrame]:
    """:func:`parameter_table` of every parameter study."""
    return {name: parameter_table(name, table, fronts, meta.get("axes", {}))
            for name, (table, fronts, _fits, meta) in parameters.items()}


def run_label(row: pd.Series, axes: dict, reference: pd.Series | None) -> str:
    """The settings of a run that differ from the study's first run ("reference" for that one;
    every setting without a reference)."""
    return _label_from_columns(row, [SHORT.get(k, k) for k in axes], reference)


def summary(frame: pd.DataFrame, axes: dict) -> str:
    """One sentence per answer: which runs give yes (by their label)."""
    if frame.empty:
        return "no run"
    ref = frame.iloc[0]
    labels = [run_label(r, axes, ref) for _, r in frame.iterrows()]
    parts = []
    for answer in ANSWERS:
        yes = [lab for lab, (_, r) in zip(labels, frame.iterrows()) if r[answer] == "yes"]
        tested = int((frame[answer] != "-").sum())
        parts.append(f"{answer}: {len(yes)} of {tested} runs" + (f" ({'; '.join(yes)})" if yes else ""))
    return "; ".join(parts)


def figure_parameters(frames: dict[str, pd.DataFrame], axes: dict[str, dict]):
    """Front speeds / c_R of every parameter-study run: the forward median (filled circle), the
    fastest forward front (triangle), the rebound median (square), with each run's c_p / c_R
    (a horizontal tick) and c_R (dotted); one column of markers per run, labelled by what it
    changes."""
    from detachwave.plot.save import new_figure

    labels, rows = [], []
    for name, frame in frames.items():
        ref = frame.iloc[0] if len(frame) else None
        for _, r in frame.iterrows():
            labels.append(run_label(r, axes[name], ref) + (f" ({name})" if len(frames) > 1 else ""))
            rows.append(r)
    n = max(len(rows), 1)
    fig = new_figure((max(6.4, 0.75 * n + 2.0), 5.2))
    ax = fig.subplots()
    x = np.arange(len(rows))
    if rows:
        df = pd.DataFrame(rows)
        c_r = df["c_R (m/s)"].to_numpy(float)
        fwd = df["v / c_R"].to_numpy(float)
        fastest = df["fastest forward / c_p"].to_numpy(float) * df["c_p (m/s)"].to_numpy(float) / c_r
        rebound = df["rebound / forward"].to_numpy(float) * fwd
        ax.plot(x, fwd, "o", color="tab:blue", label="forward fronts, median $v / c_R$")
        ax.plot(x, fastest, "^", color="tab:blue", mfc="none", label="fastest forward front / $c_R$")
        ax.plot(x, rebound, "s", color="tab:red", label="rebound fronts, median / $c_R$")
        ax.plot(x, df["c_p (m/s)"].to_numpy(float) / c_r, "_", color="0.2", ms=22, mew=1.5,
                label="$c_p / c_R$ of the run")
        ax.axhline(1.0, color="0.6", lw=0.8, ls=":", label="$c_R$")
        ax.set_yscale("log")
        failed = ~df["status"].eq("done").to_numpy()
        for i in np.flatnonzero(failed):
            ax.annotate("failed", (x[i], 1.0), ha="center", va="bottom", fontsize="small", rotation=90)
    else:
        ax.text(0.5, 0.5, "no run", ha="center", va="center", transform=ax.transAxes)
    ax.set_xticks(x, labels, rotation=30, ha="right", fontsize="small")
    ax.set_xlim(-0.6, len(rows) - 0.4)
    ax.set_xlabel("run (the setting it changes from the reference)")
    ax.set_ylabel("front speed / Rayleigh speed $v / c_R$ (1)")
    ax.legend(fontsize="x-small", loc="best")
    return fig


def parameters_under_refinement(levels: list[dict]) -> pd.DataFrame:
    """Each parameter-study run at every level (matched by its position in the study's plan,
    the same at every level): v / c_R, the rebound / forward ratio, the slip in contact and the
    three answers per level, and for each answer whether it is the same at the two finest."""
    per_level = [numbers.get("parameters") or {} for numbers in levels]
    rows = []
    for study in per_level[-1]:
        frames = [pd.DataFrame(p.get(study) or []) for p in per_level]
        if frames[-1].empty:
            continue
        columns = list(frames[-1].columns)          # parameter_table's: study, the axes, status, ...
        axes = columns[columns.index("study") + 1:columns.index("status")]
        ref = frames[-1].iloc[0]
        for i, (_, run) in enumerate(frames[-1].iterrows()):
            row = {"study": study, "run": _label_from_columns(run, axes, ref)}
            for k, frame in enumerate(frames):
                r = frame.iloc[i] if i < len(frame) else None
                for column in ("v / c_R", "rebound / forward", "slip in contact"):
                    row[f"level {k}: {column}"] = r[column] if r is not None else np.nan
                for answer in ANSWERS:
                    row[f"level {k}: {answer}"] = r[answer] if r is not None else "-"
            if len(frames) >= 2:
                for answer in ANSWERS:
                    a, b = row[f"level {len(frames) - 2}: {answer}"], row[f"level {len(frames) - 1}: {answer}"]
                    row[f"{answer}: holds"] = "-" if "-" in (a, b) else ("yes" if a == b else f"no: {a} -> {b}")
            rows.append(row)
    return pd.DataFrame(rows)


def _label_from_columns(run: pd.Series, columns: list[str], ref: pd.Series | None) -> str:
    changed = [c for c in columns if ref is None or run[c] != ref[c]]
    if not changed:
        return "reference"
    return ", ".join(f"{c} = {run[c]:g}" if isinstance(run[c], (int, float)) else f"{run[c]}"
                     for c in changed)
