"""The reproduction study at several mesh levels: ``detachwave reproduce --levels N [--ratio r]``.

A claim counts only once it survives refinement. With ``--levels N`` every study of the preset
runs at N element sizes at the contact, ``h_k = h_0 / r^k`` (``h_0``: the study's own
``geometry.element_size_contact``, from the preset or the package default; the far size is kept
unless it would fall below ``h_k``; everything else, the kymograph spacing included, is the same
at every level, as in ``detachwave converge``). Each level is a whole reproduction folder
(``DIR/level<k>/``: its sweeps, its page, its figures), and DIR/reproduction.md sets them side by
side:

* **claims under refinement**: each claim's measured number, interval and verdict at every level,
  and whether the verdict *holds* (is the same at the two finest levels);
* **exponents under refinement**: each fitted exponent with its 95 % interval at every level, the
  change between the two finest and whether their intervals overlap;
* **runs under refinement**: every run of the finest level against the same point (the same axis
  values) one level coarser: median forward speed, forward-front crossing frequency and mean
  Ft/Fn, their relative changes, and a figure of each against the coarser level's;
* the master curve's collapse numbers at every level.

``--studies E,rho`` runs a subset of the preset's studies and ``--only section.key=values`` a
slice of them (``--only loading.sliding_velocity=3``: the points at 3 m/s), at one level or at
several: the cheap way to ask first whether one slice survives refinement.

Nothing here re-decides a claim: the verdicts are those of each level's page
(:mod:`detachwave.sweep.reproduce_figures`), and "holds" only compares them.
"""
from __future__ import annotations

import dataclasses
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pandas as pd

from detachwave.errors import UserInputError

CONTACT_KEY = "geometry.element_size_contact"
FAR_KEY = "geometry.element_size_far"
LEVEL_DIR = "level{}"
FIGURES = "refinement"            # DIR/refinement/: the figures of the levels page (DIR/reproduction/ is a single level's)
RUN_QUANTITIES = (("forward_speed_median", "median forward speed", "m/s"),
                  ("front_frequency", "forward-front crossing frequency", "Hz"),
                  ("friction_ratio", "mean Ft/Fn", "1"))
SYMBOLS = {"forward_speed_median": ("$v_f$", "log"), "front_frequency": ("$f$", "log"),
           "friction_ratio": ("$F_t / F_n$", "linear")}      # the figure's axis symbol and scale


def check_levels(levels, ratio) -> None:
    """``--levels`` a whole number >= 1, ``--ratio`` a finite number > 1."""
    if isinstance(levels, bool) or not isinstance(levels, int) or levels < 1:
        raise UserInputError(f"--levels {levels!r}: the number of mesh levels must be a whole number "
                             ">= 1 (1: the preset's mesh only; 2 or more: each study also at h / ratio, "
                             "h / ratio^2, ...)")
    from detachwave.sweep.converge import check_ratio
    check_ratio(ratio)


def select_studies(preset, names: list[str] | None):
    """The preset with only the studies ``names`` (in the preset's order); unknown names refused."""
    if not names:
        return preset
    have = [s.name for s in preset.studies]
    unknown = [n for n in names if n not in have]
    if unknown:
        raise UserInputError(f"--studies: {', '.join(unknown)} is not a study of preset "
                             f"'{preset.name}' ({', '.join(have) or 'none'}); give a comma-separated "
                             "subset of those")
    kept = [s for s in preset.studies if s.name in names]
    text = preset.text + f"\n# --studies {','.join(s.name for s in kept)}\n"
    return dataclasses.replace(preset, studies=kept, text=text)


def _same(a, b) -> bool:
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        return math.isclose(float(a), float(b), rel_tol=1e-12, abs_tol=0.0)
    return a == b


def restrict(preset, only: list[str] | None):
    """The preset with only the points whose ``section.key`` is one of the given values
    (``--only loading.sliding_velocity=3`` or ``=[1.0, 3.0]``): a study sweeping the key keeps
    those values of its axis; a study that fixes it (in its set, or at the package default) is
    kept when its value is one of them and left out otherwise. In a study of mode "zip" the
    runs at the kept positions of the key's axis are kept (every axis alike)."""
    if not only:
        return preset
    from detachwave.config.load import default_dict, parse_override
    from detachwave.sweep.plan import check_key

    defaults = default_dict()
    studies = list(preset.studies)
    for item in only:
        section, key, value = parse_override(item)
        name = f"{section}.{key}"
        check_key(name, "--only")
        values = value if isinstance(value, list) else [value]
        kept = []
        for study in studies:
            if name in study.axes:
                keep = [i for i, v in enumerate(study.axes[name]) if any(_same(v, w) for w in values)]
                if not keep:
                    raise UserInputError(f"--only {item}: study '{study.name}' sweeps {name} over "
                                         f"{study.axes[name]}, none of which is {values}")
                if study.mode == "zip":             # the runs at those positions, every axis alike
                    axes = {k: [v[i] for i in keep] for k, v in study.axes.items()}
                else:
                    axes = {**study.axes, name: [study.axes[name][i] for i in keep]}
                kept.append(dataclasses.replace(study, axes=axes))
            else:
                fixed = study.fixed.get(name, defaults[section][key])
                if any(_same(fixed, w) for w in values):
                    kept.append(study)
        if not kept:
            raise UserInputError(f"--only {item}: no study of preset '{preset.name}' has a point with "
                                 f"{name} in {values}")
        studies = kept
    text = preset.text + "".join(f"\n# --only {item}" for item in only) + "\n"
    return dataclasses.replace(preset, studies=studies, text=text)


def narrow(preset, studies: list[str] | None, only: list[str] | None):
    """:func:`select_studies` then :func:`restrict`: the part of the preset that ``--studies``
    and ``--only`` ask for."""
    return restrict(select_studies(preset, studies), only)


def study_sizes(study) -> tuple[float, float]:
    """``(element_size_contact, element_size_far)`` (m) of a study: its fixed values over the
    sweeps' base (the package defaults)."""
    from detachwave.config.load import default_dict

    geometry = default_dict()["geometry"]
    h = float(study.fixed.get(CONTACT_KEY, geometry["element_size_contact"]))
    far = float(study.fixed.get(FAR_KEY, geometry["element_size_far"]))
    return h, far


def refine(preset, level: int, ratio: float):
    """The preset at mesh level ``level`` (0 = as given): every study's contact size divided by
    ``ratio ** level`` (the far size raised to it where it would be smaller); the preset's text
    gets the level, so that a level folder is tied to its level."""
    if level == 0:
        return preset
    from detachwave.sweep.converge import level_sizes

    studies = []
    for study in preset.studies:
        if CONTACT_KEY in study.axes or FAR_KEY in study.axes:
            raise UserInputError(f"preset '{preset.name}', study '{study.name}': --levels refines "
                                 f"{CONTACT_KEY}, which this study sweeps as an axis; run it without "
                                 "--levels, or fix the size in the study's [set]")
        h0, far0 = study_sizes(study)
        h, far = level_sizes(h0, far0, level + 1, ratio)[level]
        fixed = {**study.fixed, CONTACT_KEY: h}
        if far != far0 or FAR_KEY in study.fixed:
            fixed[FAR_KEY] = far
        studies.append(dataclasses.replace(study, fixed=fixed))
    text = preset.text + f"\n# mesh level {level} of --ratio {ratio:g}\n"
    return dataclasses.replace(preset, name=f"{preset.name}, level {level}", text=text, studies=studies)


def level_folder(out_dir: Path, level: int) -> Path:
    return Path(out_dir) / LEVEL_DIR.format(level)


def sizes_table(presets: list) -> pd.DataFrame:
    """Element sizes at the contact (mm) of every study at every level."""
    rows = []
    for study_index, study in enumerate(presets[0].studies):
        row = {"study": study.name}
        for k, p in enumerate(presets):
            row[f"level {k}: h (mm)"] = study_sizes(p.studies[study_index])[0] * 1e3
        rows.append(row)
    return pd.DataFrame(rows)


# ---- comparing the levels ------------------------------------------------------------------------

def read_numbers(folder: Path) -> dict:
    """The numbers of one level's page (its reproduction.json)."""
    path = Path(folder) / "reproduction.json"
    if not path.is_file():
        raise UserInputError(f"'{path}' is missing: the level's reproduction page was not written")
    return json.loads(path.read_text())


def holds(verdicts: list[str]) -> str:
    """Whether the verdict of the two finest levels is the same ("yes: reproduced at both" /
    "no: partly -> not reproduced")."""
    if len(verdicts) < 2:
        return "- (one level)"
    a, b = verdicts[-2], verdicts[-1]
    if a == b == "not tested":
        return "- (not tested)"
    return f"yes: {b} at both" if a == b else f"no: {a} -> {b}"


def claims_under_refinement(levels: list[dict]) -> pd.DataFrame:
    """One row per claim: the paper's statement, measured number, interval and verdict at every
    level (coarsest first), and whether the verdict holds between the two finest."""
    by_level = [{str(c["claim"]): c for c in numbers["claims"]} for numbers in levels]
    rows = []
    for claim in by_level[-1]:
        row = {"claim": claim, "paper": by_level[-1][claim]["paper"]}
        verdicts = []
        for k, claims in enumerate(by_level):
            c = claims.get(claim, {})
            row[f"level {k}: measured"] = c.get("measured", "-")
            row[f"level {k}: interval_95"] = c.get("interval_95", "-")
            row[f"level {k}: verdict"] = c.get("verdict", "-")
            verdicts.append(c.get("verdict", "-"))
        row["holds under refinement"] = holds(verdicts)
        rows.append(row)
    return pd.DataFrame(rows)


def exponents_under_refinement(levels: list[dict]) -> pd.DataFrame:
    """Each fitted exponent (study, x, V, quantity) with its 95 % interval at every level, the
    change between the two finest levels and whether their intervals overlap."""
    keys = ["study", "x", "V (m/s)", "quantity"]
    merged = None
    for k, numbers in enumerate(levels):
        frame = pd.DataFrame(numbers.get("exponents") or [])
        if frame.empty:
            continue
        frame = frame[frame["method"] != "exact"]             # c_R: exact by construction
        frame = frame.rename(columns={"V": "V (m/s)"})
        part = frame[keys].copy()
        part[f"level {k}: b"] = frame["exponent"].astype(float)
        part[f"level {k}: 95 %"] = [f"[{lo:.3g}, {hi:.3g}]" if np.isfinite([lo, hi]).all() else "-"
                                    for lo, hi in zip(frame["ci_low"].astype(float), frame["ci_high"].astype(float))]
        part[f"_lo{k}"], part[f"_hi{k}"] = frame["ci_low"].astype(float), frame["ci_high"].astype(float)
        merged = part if merged is None else merged.merge(part, on=keys, how="outer")
    if merged is None:
        return pd.DataFrame(columns=keys)
    n = len(levels)
    if n >= 2 and f"level {n - 1}: b" in merged and f"level {n - 2}: b" in merged:
        a, b = merged[f"level {n - 2}: b"], merged[f"level {n - 1}: b"]
        merged["change (two finest)"] = b - a
        overlap = (merged[f"_lo{n - 1}"] <= merged[f"_hi{n - 2}"]) & (merged[f"_lo{n - 2}"] <= merged[f"_hi{n - 1}"])
        merged["intervals overlap"] = np.where(a.isna() | b.isna(), "-", np.where(overlap, "yes", "no"))
    return merged.drop(columns=[c for c in merged if c.startswith("_")])


def _axes_of(folder: Path) -> list[str]:
    from detachwave.sweep import store
    meta = store.read_json(Path(folder) / "sweep.json") or {}
    return list(meta.get("axes", {}))


def _run_table(folder: Path) -> pd.DataFrame:
    table = pd.read_csv(Path(folder) / "sweep.csv")
    table = table[table["status"] == "done"].copy()
    if {"tangential_force_mean", "normal_force_mean"} <= set(table):
        table["friction_ratio"] = (table["tangential_force_mean"].astype(float)
                                   / table["normal_force_mean"].astype(float))
    return table


def runs_under_refinement(coarse: Path, fine: Path, study: str) -> pd.DataFrame:
    """The runs of one study at two levels, matched by their axis values: each quantity of
    :data:`RUN_QUANTITIES` at both and its relative change (fine - coarse) / coarse."""
    axes = _axes_of(fine / study)
    a, b = _run_table(coarse / study), _run_table(fine / study)
    if not axes or a.empty or b.empty:
        return pd.DataFrame()
    cols = [q for q, _, _ in RUN_QUANTITIES if q in a and q in b]
    pairs = a[axes + cols].merge(b[axes + cols], on=axes, suffixes=(" coarse", " fine"))
    out = pairs[axes].copy()
    out.insert(0, "study", study)
    for q in cols:
        x, y = pairs[f"{q} coarse"].astype(float), pairs[f"{q} fine"].astype(float)
        out[f"{q} coarse"], out[f"{q} fine"] = x, y
        out[f"{q} change"] = (y - x) / x.where(x != 0)
    return out.reset_index(drop=True)


def refinement_figure(pairs: pd.DataFrame, h_coarse: float, h_fine: float):
    """Each run's quantity at the finer level against the coarser one, with the line y = x and
    +-5 % (the convergence study's tolerance for the frequency) around it."""
    from detachwave.plot.save import new_figure

    cols = [(q, label, unit) for q, label, unit in RUN_QUANTITIES if f"{q} coarse" in pairs]
    fig = new_figure((3.3 * max(len(cols), 1), 3.4))
    axes = fig.subplots(1, max(len(cols), 1), squeeze=False)[0]
    studies = sorted(pairs["study"].unique()) if len(pairs) else []
    for ax, (q, label, unit) in zip(axes, cols):
        symbol, scale = SYMBOLS[q]
        x_all, y_all = pairs[f"{q} coarse"].to_numpy(float), pairs[f"{q} fine"].to_numpy(float)
        ok = np.isfinite(x_all) & np.isfinite(y_all) & (x_all > 0) & (y_all > 0)
        for marker, study in zip("osD^v", studies):
            sel = ok & (pairs["study"] == study).to_numpy()
            ax.plot(x_all[sel], y_all[sel], marker, ms=4, mfc="none", label=f"study {study}")
        if ok.any():
            lo, hi = min(x_all[ok].min(), y_all[ok].min()), max(x_all[ok].max(), y_all[ok].max())
            lo, hi = (lo / 1.3, hi * 1.3) if scale == "log" else (lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo))
            line = np.array([lo, hi])
            ax.plot(line, line, "k-", lw=0.8, label="y = x")
            ax.fill_between(line, 0.95 * line, 1.05 * line, color="0.85", lw=0, label="+-5 %")
            ax.set_xscale(scale)
            ax.set_yscale(scale)
            ax.set_xlim(lo, hi)
            ax.set_ylim(lo, hi)
            if scale == "log":                   # 1-2-5 ticks in plain numbers, no minor labels
                from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter
                for axis in (ax.xaxis, ax.yaxis):
                    axis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
                    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
                    axis.set_minor_formatter(NullFormatter())
        unit_text = "" if unit == "1" else f" ({unit})"
        ax.set_xlabel(f"{symbol} at h = {h_coarse * 1e3:g} mm{unit_text}")
        ax.set_ylabel(f"{symbol} at h = {h_fine * 1e3:g} mm{unit_text}")
        ax.set_title(label, fontsize=9)
    if len(cols):
        axes[0].legend(fontsize=7, loc="upper left")
    return fig


# ---- the page ------------------------------------------------------------------------------------

def write_levels_page(presets: list, out_dir: Path, level_pages: list[Path], *, figure_format: str = "png",
                      command: str = "detachwave reproduce --levels") -> Path:
    """DIR/reproduction.md (+ reproduction.json, DIR/reproduction/) comparing the level folders."""
    from detachwave._version import __version__
    from detachwave.plot.report import _save
    from detachwave.sweep import store
    from detachwave.sweep.converge import _jsonable
    from detachwave.sweep.document import Block, to_markdown
    from detachwave.sweep.reproduce_figures import commit_text

    out_dir = Path(out_dir)
    folders = [p.parent for p in level_pages]
    numbers = [read_numbers(f) for f in folders]
    claims = claims_under_refinement(numbers)
    exponents = exponents_under_refinement(numbers)
    sizes = sizes_table(presets)
    figures = out_dir / FIGURES
    figures.mkdir(exist_ok=True)
    blocks = []
    commit = commit_text()
    base = presets[0]
    blocks += [Block("heading", "The reproduction study at " + f"{len(presets)} mesh levels"
                     + (" (QUICK VARIANT)" if base.quick else ""), 1),
               Block("text", f"Generated by `{command}` (detachwave {__version__}"
                     + (f", commit {commit}" if commit != "unknown" else "") + f", {store.now()}): not "
                     f"written by hand. Preset `{base.name}` ({base.source.name}): {base.description}. "
                     "Every level is a whole reproduction study in its own folder with its own page ("
                     + ", ".join(f"`{f.name}/reproduction.md`" for f in folders) + "); this page sets "
                     "them side by side. A claim's verdict *holds under refinement* when it is the same "
                     "at the two finest levels; the verdicts themselves are those of the level pages.")]
    if base.quick:
        blocks.append(Block("text", "**This is the quick variant (`--quick`): its numbers are unconverged "
                            "and are not evidence for or against any claim.**"))
    blocks += [Block("heading", "Mesh levels"), Block("table", sizes),
               Block("heading", "Claims under refinement"), Block("table", claims),
               Block("heading", "Exponents under refinement (95 % bootstrap intervals)"),
               Block("table", exponents) if len(exponents) else Block("text", "no fitted exponent")]
    runs = []
    if len(folders) >= 2:
        coarse, fine = folders[-2], folders[-1]
        for study in presets[-1].studies:
            pairs = runs_under_refinement(coarse, fine, study.name)
            if len(pairs):
                runs.append(pairs)
        if runs:
            table = pd.concat(runs, ignore_index=True)
            h_c = study_sizes(presets[-2].studies[0])[0]
            h_f = study_sizes(presets[-1].studies[0])[0]
            fig = refinement_figure(table, h_c, h_f)
            path, suffix = _save(fig, figures / "runs_under_refinement", figure_format)
            caption = (f"Every run at the two finest levels (the first study's h = {h_c * 1e3:g} and "
                       f"{h_f * 1e3:g} mm), matched by its axis values: " + ", ".join(
                           label for _, label, _ in RUN_QUANTITIES) + "; grey: within 5 %" + suffix)
            share = {q: float(np.mean(np.abs(table[f"{q} change"].dropna()) <= 0.05))
                     for q, _, _ in RUN_QUANTITIES if f"{q} change" in table and table[f"{q} change"].notna().any()}
            summary = "; ".join(f"{q}: {100 * v:.0f} % of {int(table[f'{q} change'].notna().sum())} runs "
                                "within 5 %" for q, v in share.items())
            blocks += [Block("heading", "Runs under refinement"),
                       Block("text", "Each run of the finest level against the same point one level "
                             "coarser; `change` is (fine - coarse) / coarse. " + summary + "."),
                       Block("table", table),
                       Block("image", f"{FIGURES}/{path}", alt=caption), Block("text", caption)]
    from detachwave.sweep.reproduce_parameters import ANSWERS, parameters_under_refinement

    parameters = parameters_under_refinement(numbers)
    if len(parameters):
        held = "; ".join(f"{a}: the same at the two finest levels in "
                         f"{int((parameters[f'{a}: holds'] == 'yes').sum())} of "
                         f"{int((parameters[f'{a}: holds'] != '-').sum())} runs"
                         for a in ANSWERS if f"{a}: holds" in parameters)
        blocks += [Block("heading", "Parameter studies under refinement"),
                   Block("text", "Each run of the parameter studies (the level pages' section \"What the "
                         "paper left unstated\") at every level, matched by its position in the study: "
                         "its forward speed / c_R, rebound / forward speed, slip in contact and the three "
                         "answers (the claims' rules on that run), and whether each answer is the same at "
                         "the two finest levels. " + (held + "." if held else "")),
                   Block("table", parameters)]
    master = pd.DataFrame([{"level": k, "2D runs": n["master_curve"].get("n_runs"),
                            "s_curve": n["master_curve"].get("s_curve"),
                            "s_fixed_V": n["master_curve"].get("s_fixed_V"),
                            "ratio": n["master_curve"].get("ratio"),
                            "collapse": n["master_curve"].get("collapse")} for k, n in enumerate(numbers)])
    blocks += [Block("heading", "The master curve at every level"), Block("table", master),
               Block("text", "Statements: " + " / ".join(f"level {k}: {n['master_curve'].get('statement')}"
                                                       for k, n in enumerate(numbers)) + ".")]
    finest = folders[-1]
    shown = read_numbers(finest).get("figures", {})
    if shown:
        blocks.append(Block("heading", "The paper's figures at the finest level"))
        for name, rel in shown.items():
            src = finest / rel
            if src.is_file():
                dst = figures / f"finest_{src.name}"
                shutil.copyfile(src, dst)
                blocks += [Block("image", f"{FIGURES}/{dst.name}", alt=f"{name} (finest level)")]
    blocks += [Block("heading", "Commands"),
               Block("text", f"`{command}` made this page; rerun it to resume. The levels' own pages: "
                     + ", ".join(f"`{f.name}/reproduction.md`" for f in folders) + ". A copy for the docs: "
                     f"`cp DIR/reproduction.md docs/reproduction-refinement.md && cp -r DIR/{FIGURES} docs/`.")]
    page = out_dir / "reproduction.md"
    page.write_text(to_markdown(blocks))
    out = {"preset": base.name, "levels": len(presets), "command": command,
           "sizes": sizes.to_dict("records"), "claims": claims.to_dict("records"),
           "exponents": exponents.to_dict("records"),
           "runs": pd.concat(runs, ignore_index=True).to_dict("records") if runs else [],
           "parameters": parameters.to_dict("records")}
    (out_dir / "reproduction.json").write_text(json.dumps(_jsonable(out), indent=2, default=str) + "\n")
    return page
