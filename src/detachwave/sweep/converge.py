"""A mesh-convergence study: ``detachwave converge CONFIG -o DIR [--levels N] [--ratio r]``.

The case of CONFIG runs at N element sizes at the contact, ``h_k = h_0 / r^k`` (``h_0`` the
config's ``geometry.element_size_contact``); the time step follows the mesh (a fixed
``solver.time_step`` is refused). Two families of meshes (``--refine``):

* ``remesh`` (the default): the mesher builds each level at ``h_k``; ``geometry.element_size_far``
  is kept unless it would fall below ``h_k`` (it is then ``h_k``). The graded zones keep their
  number of elements, not their depth, so the element shapes near the contact change from level
  to level, and the body away from it is not refined.
* ``split``: level k is level 0's mesh with every element split into ``r^k`` parts per edge
  (``geometry.subdivide``, :mod:`detachwave.mesh.subdivide`; ``r`` a whole number): a nested
  family, every element keeps its shape, the whole body is refined by ``r`` per level.

Every level is analysed over the *common window*, from the
start of sliding to the last time every level with a result reached (a level that blew up is a
result: its frames up to the blow-up are analysed, and it shortens the window of the others), and
:mod:`detachwave.analysis.convergence` gives the observed order, the Richardson extrapolation and
Roache's GCI of each quantity from the finest levels.

Built on the sweep machinery: the study *is* a sweep (one level = one point of a zip sweep over
the element sizes), so it is resumable and checked like one (DONE.json / FAILED.json markers,
solver checkpoints, a refusal when a completed level's config changed) and may run on a dask
cluster. The levels run one at a time by default (``workers = 1``): in 2D the finest level costs
about r^3 = 8 times the next one (r^2 elements, r times the steps), so running the levels side by
side would save at most an eighth of the wall time and would compete with the finest level for
the cores; ``--workers`` or ``--scheduler`` run them side by side where cores are free.

Layout of DIR (a sweep folder, :mod:`detachwave.sweep.store`, plus the study's own files)::

    sweep.toml, sweep.json, plan.csv, points/<level id>/, sweep.csv   as a sweep
    base.toml            the config the study started from (CONFIG; absent for demo bases)
    converge.csv         one row per level (element sizes, cost, status, the quantities)
    converge_order.csv   one row per quantity (values by level, status, p, change, GCI, f_ext)
    converge.md          the tables in markdown, with the acceptance criteria (TOLERANCES)
    converge.json        the study: levels, window, quantities, convergence, notes
    kymographs.<fmt>     the kymographs of all levels side by side (same axes and colour scale)
    interim/             ``--interim``: the same tables and figure for the levels completed so far
                         and those under way, read from their last checkpoint (:func:`interim_reading`)
"""
from __future__ import annotations

import json
import math
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, List, Optional

import numpy as np
import pandas as pd

from detachwave.analysis.convergence import FORMAL_ORDER, Convergence, assess
from detachwave.config.load import parse_override, read_toml
from detachwave.errors import SimulationUnstable, UserInputError
from detachwave.sweep import store
from detachwave.sweep.metrics import ABSOLUTE, QUANTITIES, level_metrics
from detachwave.sweep.metrics import number as _num
from detachwave.sweep.plan import BUILTIN_BASES, Point, SweepSpec, build_plan, plan_table

CONTACT_KEY = "geometry.element_size_contact"
FAR_KEY = "geometry.element_size_far"
SPLIT_KEY = "geometry.subdivide"
# --refine: how the levels' meshes are made (module docstring)
REFINE = {"remesh": "each level meshed anew at its element size",
          "split": "nested: each level is the coarsest mesh with every element split"}
BASE_FILE = "base.toml"
# the loading times of `demo --quick` (detachwave.run.demo.QUICK); --quick applies them
QUICK_TIMES = {"loading.indentation_time": 1.0e-3, "loading.hold_time": 0.8e-3,
               "loading.sliding_time": 2.5e-3}

# the acceptance tolerances between the two finest levels (relative changes, absolute for ABSOLUTE):
# the criteria a converged demo must meet (the crossing frequency also passes within the two
# levels' combined standard error); --tolerance NAME=VALUE changes them
TOLERANCES = {"onset_time": 0.02, "forward_speed_median": 0.03, "rebound_speed_median": 0.05,
              "front_frequency": 0.05, "ft_fn_mean": 0.03, "slip_fraction_in_contact": 0.02}
# a criterion's plain verdicts (any other "how" of a row is shown beside its "met")
WITHIN, OUTSIDE = "within the tolerance", "outside the tolerance"


@dataclass(frozen=True)
class Study:
    """The levels of a convergence study and the sweep that runs them."""

    spec: SweepSpec
    points: list[Point]
    sizes: list[float]           # m, element size at the contact per level (coarsest first)
    ratio: float
    source: str                  # CONFIG as given
    notes: list[str] = field(default_factory=list)
    refine: str = "remesh"       # a key of REFINE


# ---- the plan ---------------------------------------------------------------------------------

def _rounded(h: float) -> float:
    return float(f"{h:.12g}")           # 1e-4 / 2 -> 5e-05 exactly as written, not 4.9999e-05


def level_sizes(h0: float, far0: float, levels: int, ratio: float,
                refine: str = "remesh") -> list[tuple[float, float]]:
    """``(element_size_contact, element_size_far)`` of each level (m), coarsest first:
    ``h0 / ratio^k`` and ``max(far0, h_k)`` (``remesh``) or ``far0 / ratio^k`` (``split``)."""
    out = []
    for k in range(levels):
        h = _rounded(float(h0) / float(ratio) ** k)
        far = _rounded(float(far0) / float(ratio) ** k) if refine == "split" else max(float(far0), h)
        out.append((h, far))
    return out


def _check_arguments(levels: int, ratio: float, refine: str = "remesh") -> None:
    if isinstance(levels, bool) or not isinstance(levels, int) or levels < 2:
        raise UserInputError(f"--levels {levels!r}: a convergence study needs at least 2 levels "
                             "(3 or more give the observed order of convergence)")
    check_ratio(ratio)
    if refine not in REFINE:
        raise UserInputError(f"--refine {refine!r}: allowed: "
                             + "; ".join(f"{k} ({v})" for k, v in REFINE.items()))
    if refine == "split" and float(ratio) != int(ratio):
        raise UserInputError(f"--ratio {ratio!r} with --refine split: splitting makes whole numbers of "
                             "parts per element edge, so the ratio must be a whole number (2, 3...)")


def check_ratio(ratio: float) -> None:
    """``--ratio`` a finite number > 1 (convergence studies and ``reproduce --levels``)."""
    if not (isinstance(ratio, (int, float)) and math.isfinite(ratio) and ratio > 1.0):
        raise UserInputError(f"--ratio {ratio!r}: the refinement ratio must be a number > 1 "
                             "(2 halves the element size at every level; Celik et al. 2008 "
                             "recommend at least 1.3)")


def _flat_overrides(items: Iterable[str]) -> dict[str, Any]:
    out = {}
    for item in items:
        section, key, value = parse_override(item)
        out[f"{section}.{key}"] = value
    return out


def _base(config: str) -> tuple[str, dict]:
    """``(base name for the sweep file, base dict)``: a built-in demo base or a config file."""
    path = Path(config)
    if not path.exists() and config in BUILTIN_BASES:
        from detachwave.run.demo import demo_base
        return config, dict(demo_base(quick=config == "demo-quick"))
    if not path.is_file():
        raise UserInputError(f"config '{config}' is not a file; give a TOML config (keys: "
                             f"`detachwave config show`) or one of {', '.join(BUILTIN_BASES)}")
    return BASE_FILE, read_toml(path)


def plan_study(config: str, levels: int = 3, ratio: float = 2.0, overrides: Iterable[str] = (),
               quick: bool = False, out_dir: str | Path | None = None, refine: str = "remesh") -> Study:
    """Resolve and validate every level of the study (nothing runs, nothing is written).

    Parameters
    ----------
    config : str
        A TOML config file, or ``demo`` / ``demo-quick`` (the embedded demo case).
    levels, ratio :
        Number of levels and the refinement ratio of the element size at the contact.
    overrides : iterable of str
        ``section.key=value`` applied to every level (before the element sizes).
    quick : bool
        Apply the loading times of ``demo --quick`` (shorter indentation, hold and sliding).
    out_dir : path, optional
        Where the sweep file would live (the base config is read from ``out_dir/base.toml``).
    refine : str
        How the levels' meshes are made, a key of :data:`REFINE` (the module docstring).
    """
    from detachwave.config.load import build, default_dict, merge
    from detachwave.sweep.plan import _nested, check_key

    _check_arguments(levels, ratio, refine)
    base_name, base_dict = _base(config)
    fixed = {**(QUICK_TIMES if quick else {}), **_flat_overrides(overrides)}
    for name in fixed:
        check_key(name, "--set")
    start = build(merge(merge(default_dict(), base_dict, f"config '{config}'"), _nested(fixed),
                        "--set"), f"config '{config}'")
    if start.solver.time_step > 0:
        raise UserInputError(f"config '{config}': solver.time_step = {start.solver.time_step} s fixes "
                             "the time step, but a convergence study needs the time step to follow "
                             "the mesh; set solver.time_step = 0 (automatic)")
    g = start.geometry
    if refine == "split" and g.kind == "mesh":
        raise UserInputError(f"config '{config}': --refine split refines the built-in bodies; for "
                             "geometry.kind = 'mesh' use --refine remesh with files refined in gmsh, or "
                             "give each level's file to its own run")
    fixed.pop(CONTACT_KEY, None)        # --set of the contact size: the coarsest level's
    sizes = level_sizes(g.element_size_contact, g.element_size_far, levels, ratio, refine)
    axes: dict[str, tuple] = {CONTACT_KEY: tuple(h for h, _ in sizes)}
    if any(far != g.element_size_far for _, far in sizes):
        axes[FAR_KEY] = tuple(far for _, far in sizes)
        fixed.pop(FAR_KEY, None)
    if refine == "split":
        axes[SPLIT_KEY] = tuple(g.subdivide * int(ratio) ** k for k in range(levels))
        fixed.pop(SPLIT_KEY, None)
    source = Path(out_dir or ".") / "sweep.toml"
    spec = SweepSpec(source, base_name, base_dict, "zip", 1, axes, fixed)
    points = build_plan(spec)
    return Study(spec, points, [h for h, _ in sizes], float(ratio), config, _notes(start), refine)


def _notes(config) -> list[str]:
    """What in the config makes the levels differ by more than their mesh."""
    notes = []
    ratio = config.solver.mesh_damping_ratio
    if ratio > 0:
        notes.append(f"solver.mesh_damping_ratio = {ratio:g} sets the damping from the mesh "
                     "(beta = ratio x L_min / c_p): the material's viscosity halves with the "
                     "element size, so the levels are not the same material; set it to 0 for a "
                     "study of the mesh alone (material.kelvin_voigt_time, in s, is a viscosity "
                     "of the material that stays put)")
    tol = getattr(config.output, "contact_tolerance", 0.0) or 0.0
    if tol > 0:
        notes.append(f"output.contact_tolerance = {tol:g} counts gaps below {tol:g} x "
                     "element_size_contact as contact in the kymograph and the contact length: "
                     "the contact measure changes with the level")
    return notes


def sweep_text(study: Study) -> str:
    """The study as a sweep file (DIR/sweep.toml; `detachwave sweep` can resume it)."""
    spec = study.spec

    def value(v):
        return json.dumps(v) if not isinstance(v, float) else repr(v)

    lines = [f"# convergence study: detachwave converge {study.source} --levels "
             f"{len(study.points)} --ratio {study.ratio:g} --refine {study.refine}",
             f'base = "{spec.base}"', 'mode = "zip"', "replicates = 1"]
    if spec.fixed:
        lines.append("[set]")
        lines += [f'"{k}" = {value(v)}' for k, v in spec.fixed.items()]
    lines.append("[axes]")
    lines += [f'"{k}" = [{", ".join(value(x) for x in v)}]' for k, v in spec.axes.items()]
    return "\n".join(lines) + "\n"


def write_plan(study: Study, out_dir: Path, config: str) -> None:
    """DIR/base.toml, sweep.toml, sweep.json and plan.csv (refused when a completed level ran
    with another config)."""
    from detachwave.sweep.dask_runner import _check_stale
    from detachwave.sweep.plan import spec_summary

    out_dir.mkdir(parents=True, exist_ok=True)
    _check_stale(study.points, out_dir)
    stale = [p.id for p in study.points       # a kept blow-up must be of this config too
             if _blew_up(record := store.read_json(store.point_dir(out_dir, p.id) / store.FAILED))
             and record.get("config_hash") not in p.config_hashes]
    if stale:
        raise UserInputError(f"'{out_dir}': the level(s) {', '.join(stale)} blew up with another "
                             "config; write this study to a new -o DIR, or delete those level "
                             "folders to rerun them")
    if study.spec.base == BASE_FILE:
        src, dst = Path(config).resolve(), (out_dir / BASE_FILE).resolve()
        if src != dst:
            shutil.copyfile(src, dst)
    (out_dir / "sweep.toml").write_text(sweep_text(study))
    summary = spec_summary(study.spec)
    summary["source"] = str(out_dir / "sweep.toml")
    summary["study"] = {"command": "converge", "config": study.source, "ratio": study.ratio,
                        "refine": study.refine, "element_sizes_contact": study.sizes}
    store.write_json_atomic(out_dir / "sweep.json", summary)
    plan_table(study.spec, study.points).to_csv(out_dir / store.PLAN, index=False,
                                               float_format="%.10g")


# ---- running ----------------------------------------------------------------------------------

def levels_to_run(study: Study, out_dir: Path, retry_failed: bool = False) -> list[Point]:
    """The levels that need a run: new or half-written ones, and with ``retry_failed`` those
    that failed for another reason than a blow-up (a blow-up is a result and is kept)."""
    todo = []
    for p in study.points:
        folder = store.point_dir(out_dir, p.id)
        state = store.point_state(folder)
        if state in ("new", "partial"):
            todo.append(p)
        elif state == "failed" and retry_failed and not _blew_up(store.marker(folder)):
            todo.append(p)
    return todo


def failed_levels(study: Study, out_dir: Path) -> list[str]:
    """Ids of the levels that failed for another reason than a blow-up."""
    return [p.id for p in study.points
            if store.point_state(store.point_dir(out_dir, p.id)) == "failed"
            and not _blew_up(store.marker(store.point_dir(out_dir, p.id)))]


def run_levels(study: Study, out_dir: Path, *, workers: int | None = 1, scheduler: str | None = None,
               retry_failed: bool = False, progress: bool = True, figure_format: str = "png"):
    """Run the levels of :func:`levels_to_run` on dask (one worker by default: the module
    docstring says why), coarsest first. Returns the sweep's outcome, whose ``failed`` counts
    the levels that failed for another reason than a blow-up."""
    from detachwave.sweep.dask_runner import SweepOutcome, _slots, dask_client, execute
    from detachwave.sweep.progress import SweepProgress

    todo = levels_to_run(study, out_dir, retry_failed)
    skipped = len(study.points) - len(todo)
    outcome = SweepOutcome(out_dir, len(study.points), skipped=skipped)
    if todo:
        kept = {"done": skipped - len(failed_levels(study, out_dir)),
                "failed": len(failed_levels(study, out_dir))}
        with dask_client(scheduler, None if scheduler else workers) as client, \
                SweepProgress(len(todo), kept, enabled=progress) as bar:
            bar.start(_slots(client))
            execute(client, todo, out_dir, outcome, bar, figure_format)
    outcome.failed_ids = failed_levels(study, out_dir)
    outcome.failed = len(outcome.failed_ids)
    return outcome


def _blew_up(record: dict | None) -> bool:
    return bool(record) and record.get("status") == "failed" and \
        record.get("error_type") == "SimulationUnstable"


# ---- measuring --------------------------------------------------------------------------------

def _end_time(path: Path) -> float:
    import xarray as xr
    try:
        with xr.open_dataset(path, engine="h5netcdf") as ds:
            return float(ds["time"].values[-1]) if ds.sizes.get("time", 0) else math.nan
    except (OSError, ValueError, KeyError):
        return math.nan


def level_state(point: Point, out_dir: Path, interim: bool = False) -> dict:
    """Status of one level: ``completed``, ``blew up``, ``failed`` or ``not run``, with the
    error, the last recorded time (s) and the result file to measure (``result_path``).

    With ``interim``, a level without a marker whose run has written a solver checkpoint is
    ``under way``: it is measured from the copy of its result file taken at that checkpoint
    (:data:`~detachwave.run.checkpoint.RESULT_COPY`, replaced atomically by the running solver, so
    it can be read while the level runs), up to the checkpoint's last frame."""
    from detachwave.run.checkpoint import NAME as CHECKPOINT
    from detachwave.run.checkpoint import RESULT_COPY

    folder = store.point_dir(out_dir, point.id)
    record = store.marker(folder) or {}
    state = store.point_state(folder)
    status = {"done": "completed", "failed": "failed", "partial": "not run", "new": "not run"}[state]
    if _blew_up(record):
        status = "blew up"
    result = folder / "result.nc"
    if interim and status == "not run" and (folder / RESULT_COPY).exists() and (folder / CHECKPOINT).exists():
        status, result = "under way", folder / RESULT_COPY
    end = (_end_time(result) if status in ("completed", "blew up", "under way") and result.exists()
           else math.nan)
    return {"status": status, "error": record.get("error") if status in ("failed", "blew up") else None,
            "run_time": record.get("run_time", math.nan), "end_time": end, "result_path": str(result)}


def common_window(states: list[dict], slide_start: list[float]) -> float:
    """The last time (s) that every level with frames past the start of sliding reached."""
    ends = [s["end_time"] for s, t0 in zip(states, slide_start)
            if np.isfinite(s["end_time"]) and np.isfinite(t0) and s["end_time"] > t0]
    return float(min(ends)) if ends else math.nan


@dataclass
class LevelResult:
    """One level measured over the common window (``ds`` and ``analysis`` kept for the figure)."""

    point: Point
    state: dict
    metrics: dict
    ds: Any = None
    analysis: Any = None


def measure(study: Study, out_dir: Path, interim: bool = False) -> tuple[list[LevelResult], float]:
    """Every level's quantities over the common window; returns them and the window's end (s).
    ``interim``: levels under way count with their last checkpoint (:func:`level_state`)."""
    from detachwave.analysis import analyze
    from detachwave.run.recorder import open_result

    states = [level_state(p, out_dir, interim) for p in study.points]
    datasets = [open_result(Path(s["result_path"])) if np.isfinite(s["end_time"]) else None
                for s in states]
    slide = [float(ds.attrs.get("sliding_start_time", math.nan)) if ds is not None else math.nan
             for ds in datasets]
    t_end = common_window(states, slide)
    results = []
    for p, s, ds, t0 in zip(study.points, states, datasets, slide):
        metrics = {name: math.nan for name in QUANTITIES}
        analysis = None
        if ds is not None and np.isfinite(t_end) and np.isfinite(t0) and s["end_time"] > t0:
            try:
                analysis = analyze(ds, t_max=t_end)
                metrics = level_metrics(ds, analysis, p.config.loading.ramp_time, t_end)
            except Exception as err:  # noqa: BLE001  (a level the analysis cannot read is recorded)
                s = {**s, "analysis_error": f"{type(err).__name__}: {err}"}
        if ds is not None:
            for name in ("n_elements", "time_step", "n_steps", "wall_time"):
                metrics.setdefault(name, _num(ds.attrs.get(name)))
            if s["status"] == "under way":       # written when the run ends: not known yet
                metrics["n_steps"] = metrics["wall_time"] = math.nan
        results.append(LevelResult(p, s, metrics, ds, analysis))
    return results, t_end


# ---- tables -----------------------------------------------------------------------------------

def level_table(study: Study, results: list[LevelResult]) -> pd.DataFrame:
    """converge.csv: one row per level, coarsest first (SI units, named in the column)."""
    rows = []
    for k, r in enumerate(results):
        g = r.point.config.geometry
        m = r.metrics
        rows.append({
            "level": k, "point": r.point.id, "element_size_contact_m": g.element_size_contact,
            "element_size_far_m": g.element_size_far, "subdivide": g.subdivide,
            "n_elements": m.get("n_elements", math.nan),
            "time_step_s": m.get("time_step", math.nan), "n_steps": m.get("n_steps", math.nan),
            "wall_time_s": m.get("wall_time", math.nan), "status": r.state["status"],
            "end_time_s": r.state["end_time"], "error": r.state.get("error") or "",
            "analysis_error": r.state.get("analysis_error") or "",
            "n_forward": m.get("n_forward", math.nan), "n_rebound": m.get("n_rebound", math.nan),
            "onset_time_s": m["onset_time"],
            "forward_speed_median_m_s": m["forward_speed_median"],
            "forward_speed_max_m_s": m["forward_speed_max"],
            "rebound_speed_median_m_s": m["rebound_speed_median"],
            "front_frequency_hz": m["front_frequency"],
            "front_frequency_uncertainty_hz": m.get("front_frequency_uncertainty", math.nan),
            "ft_fn_mean": m["ft_fn_mean"],
            "slip_fraction_in_contact": m["slip_fraction_in_contact"],
            "contact_length_mean_m": m["contact_length_mean"],
        })
    return pd.DataFrame(rows)


def convergence_of(results: list[LevelResult], formal_order: float = FORMAL_ORDER) -> dict[str, Convergence]:
    """:func:`~detachwave.analysis.convergence.assess` of every quantity over the levels."""
    h = [r.point.config.geometry.element_size_contact for r in results]
    return {name: assess(h, [r.metrics[name] for r in results], formal_order)
            for name in QUANTITIES}


def order_table(results: list[LevelResult], conv: dict[str, Convergence]) -> pd.DataFrame:
    """converge_order.csv: one row per quantity (values coarsest first)."""
    rows = []
    for name, c in conv.items():
        unit, description = QUANTITIES[name]
        row = {"quantity": name, "unit": unit, "description": description}
        for k, r in enumerate(results):
            row[f"level_{k}"] = r.metrics[name]
        row.update({"status": c.status, "observed_order": c.order, "relative_change": c.change,
                    "absolute_change": c.abs_change, "gci_fine": c.gci_fine,
                    "gci_fine_absolute": c.gci_fine_absolute,
                    "extrapolated": c.extrapolated, "asymptotic_ratio": c.asymptotic_ratio,
                    "note": c.note})
        rows.append(row)
    return pd.DataFrame(rows)


DISPLAY = {   # quantity -> (header, scale, format)
    "onset_time": ("onset (ms)", 1e3, ".3f"),
    "forward_speed_median": ("fwd median (m/s)", 1.0, ".2f"),
    "forward_speed_max": ("fwd max (m/s)", 1.0, ".2f"),
    "rebound_speed_median": ("rebound median (m/s)", 1.0, ".2f"),
    "front_frequency": ("crossing freq. (Hz)", 1.0, ".4g"),
    "ft_fn_mean": ("Ft/Fn", 1.0, ".3f"),
    "slip_fraction_in_contact": ("slip in contact", 1.0, ".3f"),
    "contact_length_mean": ("contact length (mm)", 1e3, ".3f"),
}


def _fmt(value, spec: str, scale: float = 1.0) -> str:
    value = _num(value)
    return "-" if not math.isfinite(value) else format(value * scale, spec)


def _status_text(r: LevelResult) -> str:
    s = r.state
    if s["status"] == "blew up":
        return f"blew up at {s['end_time'] * 1e3:.3f} ms" if math.isfinite(s["end_time"]) else "blew up"
    if s["status"] == "under way":
        return (f"under way (checkpoint at {s['end_time'] * 1e3:.3f} ms)" if math.isfinite(s["end_time"])
                else "under way")
    return s["status"]


def level_rows(results: list[LevelResult]) -> tuple[list[str], list[list[str]]]:
    """Header and rows of the levels table (display units), for markdown and the console."""
    head = ["h contact (mm)", "elements", "time step (ns)", "wall (s)", "end",
            "fwd / rebound fronts", *(DISPLAY[q][0] for q in QUANTITIES)]
    rows = []
    for r in results:
        m = r.metrics
        counts = (f"{m['n_forward']} / {m['n_rebound']}" if "n_forward" in m else "-")
        freq = _fmt(m["front_frequency"], DISPLAY["front_frequency"][2])
        if math.isfinite(_num(m.get("front_frequency_uncertainty"))):
            freq += f" +- {m['front_frequency_uncertainty']:.3g}"
        cells = [_fmt(r.point.config.geometry.element_size_contact, "g", 1e3),
                 _fmt(m.get("n_elements"), ",.0f"), _fmt(m.get("time_step"), ".1f", 1e9),
                 _fmt(m.get("wall_time"), ".1f"), _status_text(r), counts]
        for q in QUANTITIES:
            header, scale, spec = DISPLAY[q]
            cells.append(freq if q == "front_frequency" else _fmt(m[q], spec, scale))
        rows.append(cells)
    return head, rows


def order_rows(conv: dict[str, Convergence]) -> tuple[list[str], list[list[str]]]:
    head = ["quantity", "status", "p", "change", "GCI", "extrapolated"]
    rows = []
    for name, c in conv.items():
        header, scale, spec = DISPLAY[name]
        if name in ABSOLUTE:
            change, band = _fmt(c.abs_change, "+.3f"), _fmt(c.gci_fine_absolute, ".3f")
        else:
            change, band = _fmt(c.change, "+.1%"), _fmt(c.gci_fine, ".1%")
        rows.append([header, c.status, _fmt(c.order, ".2f") + (" (formal)" if c.status == "two_levels" else ""),
                     change, band, _fmt(c.extrapolated, spec, scale)])
    return head, rows


def _markdown(head: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(c.replace("|", "/") for c in row) + " |" for row in rows]
    return "\n".join(lines)


def frequency_check(results: list[LevelResult]) -> dict | None:
    """The crossing frequencies of the two finest levels against their combined standard error."""
    if len(results) < 2:
        return None
    a, b = results[-1].metrics, results[-2].metrics
    f1, f2 = _num(a.get("front_frequency")), _num(b.get("front_frequency"))
    s1, s2 = _num(a.get("front_frequency_uncertainty")), _num(b.get("front_frequency_uncertainty"))
    if not (math.isfinite(f1) and math.isfinite(f2)):
        return None
    combined = math.hypot(s1, s2) if math.isfinite(s1) and math.isfinite(s2) else math.nan
    return {"difference_hz": f1 - f2, "combined_standard_error_hz": combined,
            "in_standard_errors": abs(f1 - f2) / combined if combined > 0 else math.nan}


def parse_tolerances(items: Iterable[str]) -> dict[str, float]:
    """:data:`TOLERANCES` with the ``NAME=VALUE`` items of ``--tolerance`` applied (VALUE > 0,
    a fraction; absolute for the slip fraction)."""
    tolerances = dict(TOLERANCES)
    for item in items:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or name not in QUANTITIES:
            raise UserInputError(f"--tolerance {item!r}: expected NAME=VALUE with NAME one of "
                                 f"{', '.join(QUANTITIES)}")
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not (value > 0 and math.isfinite(value)):
            raise UserInputError(f"--tolerance {item!r}: VALUE must be a number > 0 (a fraction, "
                                 f"e.g. 0.03 for 3 %; absolute for {', '.join(ABSOLUTE)})")
        tolerances[name] = value
    return tolerances


def criteria(results: list[LevelResult], tolerances: dict[str, float] | None = None) -> list[dict]:
    """Each tolerance checked between the two finest levels, then "no level blows up" over all of
    them. A row: quantity, tolerance, coarse and fine values, change ((fine - coarse) / fine, or
    fine - coarse for :data:`ABSOLUTE`), met (bool) and how (text). A quantity missing at either
    level is not met."""
    if len(results) < 2:
        return []
    tolerances = TOLERANCES if tolerances is None else tolerances
    coarse, fine = results[-2].metrics, results[-1].metrics
    freq = frequency_check(results)
    rows = []
    for name, tol in tolerances.items():
        c, f = _num(coarse.get(name)), _num(fine.get(name))
        change = f - c if name in ABSOLUTE else ((f - c) / f if f != 0 else math.nan)
        met = math.isfinite(change) and abs(change) <= tol
        how = WITHIN if met else ("not measured at both levels" if not math.isfinite(change) else OUTSIDE)
        if name == "front_frequency" and not met and freq and _num(freq["in_standard_errors"]) <= 1.0:
            met, how = True, (f"within the combined standard error: "
                              f"{freq['in_standard_errors']:.2f} standard errors")
        rows.append({"quantity": name, "tolerance": tol, "absolute": name in ABSOLUTE, "coarse": c,
                     "fine": f, "change": change, "met": met, "how": how})
    bad = [r for r in results if r.state["status"] != "completed"]
    rows.append({"quantity": "no_blow_up", "tolerance": math.nan, "absolute": False, "coarse": math.nan,
                 "fine": math.nan, "change": math.nan, "met": not bad,
                 "how": ("every level completed" if not bad else
                         "; ".join(f"{r.point.id}: {_status_text(r)}" for r in bad))})
    return rows


def criteria_rows(rows: list[dict]) -> tuple[list[str], list[list[str]]]:
    """Header and rows of the criteria table (display units)."""
    head = ["criterion (two finest levels)", "coarse -> fine", "change", "tolerance", "met"]
    out = []
    for r in rows:
        name = r["quantity"]
        if name == "no_blow_up":
            out.append(["no level blows up", "-", "-", "-", "yes" if r["met"] else f"no ({r['how']})"])
            continue
        header, scale, spec = DISPLAY[name]
        if r["absolute"]:
            change, tol = _fmt(r["change"], "+.3f"), f"{r['tolerance']:g}"
        else:
            change, tol = _fmt(r["change"], "+.1%"), f"{100 * r['tolerance']:g} %"
        met = "yes" if r["met"] else "no"
        if r["how"] not in (WITHIN, OUTSIDE):
            met += f" ({r['how']})"
        out.append([header, f"{_fmt(r['coarse'], spec, scale)} -> {_fmt(r['fine'], spec, scale)}",
                    change, tol, met])
    return head, out


def git_commit() -> str:
    import subprocess
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                             cwd=Path(__file__).parent, timeout=5).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, cwd=Path(__file__).parent,
                               timeout=5).stdout.strip()
        return (out + ("+dirty" if dirty else "")) if out else "unknown"
    except (OSError, Exception):  # noqa: BLE001
        return "unknown"


def _jsonable(value):
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def write_tables(study: Study, results: list[LevelResult], t_end: float, out_dir: Path,
                 command: str = "", tolerances: dict[str, float] | None = None,
                 noise: list[dict] | None = None) -> dict[str, Convergence]:
    """converge.csv, converge_order.csv, converge.md and converge.json (with the round-off bands
    of :func:`noise_bands` when given)."""
    from detachwave._version import __version__

    conv = convergence_of(results)
    level_table(study, results).to_csv(out_dir / "converge.csv", index=False, float_format="%.10g")
    order_table(results, conv).to_csv(out_dir / "converge_order.csv", index=False,
                                      float_format="%.10g")
    t0 = next((float(r.ds.attrs["sliding_start_time"]) for r in results if r.ds is not None),
              math.nan)
    freq = frequency_check(results)
    checks = criteria(results, tolerances)
    commit = git_commit()
    text = [f"# Convergence study: {study.source}", "",
            f"{len(results)} levels, refinement ratio {study.ratio:g} ({study.refine}: "
            f"{REFINE[study.refine]}); quantities over the common "
            f"window from the start of sliding ({_fmt(t0, '.3f', 1e3)} ms) to "
            f"{_fmt(t_end, '.3f', 1e3)} ms; detachwave {__version__}, commit {commit}.",
            ""]
    if command:
        text += [f"Command: `{command}`", ""]
    text += [_markdown(*level_rows(results)), "",
             "Convergence from the finest levels (observed order from the three finest, GCI "
             "after Roache with Fs = 1.25 for three levels and 3 for two; the slip fraction's "
             "change and GCI are absolute, the others relative to the finest level):", "", _markdown(*order_rows(conv)), ""]
    if freq:
        text += [f"Crossing frequency of the two finest levels: difference "
                 f"{freq['difference_hz']:.4g} Hz against a combined standard error of "
                 f"{_fmt(freq['combined_standard_error_hz'], '.3g')} Hz "
                 f"({_fmt(freq['in_standard_errors'], '.2f')} standard errors).", ""]
    if checks:
        n_met = sum(r["met"] for r in checks)
        text += [f"Acceptance between the two finest levels: {n_met} of {len(checks)} criteria met.", "",
                 _markdown(*criteria_rows(checks)), ""]
    if noise:
        text += [f"Round-off bands of the {'two finest levels' if len(noise) > 1 else 'finest level'}: "
                 "each rerun on its own mesh with every node on none of its named sets moved by at "
                 "most 1e-9 of the body's extent (one run per seed, in noise/); a band holds the "
                 "level's value and its seeds'. A change between the levels that lies inside the "
                 "bands is not told apart from round-off by this many runs. The criteria above do "
                 "not use the bands.", "", _markdown(*noise_rows(noise)), ""]
    notes = list(study.notes) + [f"level {r.point.id}: {r.state['status']}: {r.state.get('error')}"
                                 for r in results if r.state["status"] in ("failed", "blew up")]
    notes += [f"interim reading: level {r.point.id} is under way; it is measured from its last "
              f"solver checkpoint ({_status_text(r)}), and the common window ends there"
              for r in results if r.state["status"] == "under way"]
    if notes:
        text += ["Notes:", ""] + [f"- {n}" for n in notes] + [""]
    (out_dir / "converge.md").write_text("\n".join(text))
    summary = {
        "detachwave_version": __version__, "git_commit": commit, "command": command,
        "config": study.source, "ratio": study.ratio, "refine": study.refine, "levels": len(results),
        "window": {"start_s": t0, "end_s": t_end},
        "units": {name: unit for name, (unit, _) in QUANTITIES.items()},
        "level_results": [{"level": k, "point": r.point.id,
                           "element_size_contact": r.point.config.geometry.element_size_contact,
                           "element_size_far": r.point.config.geometry.element_size_far,
                           "subdivide": r.point.config.geometry.subdivide,
                           **r.state, **r.metrics} for k, r in enumerate(results)],
        "convergence": {name: c.as_dict() for name, c in conv.items()},
        "front_frequency_two_finest": freq, "criteria": checks, "notes": notes,
    }
    if noise:
        summary["noise"] = noise
    store.write_json_atomic(out_dir / "converge.json", _jsonable(summary))
    return conv


# ---- the figure -------------------------------------------------------------------------------

def kymograph_figure(results: list[LevelResult], t_end: float, out_dir: Path,
                     figure_format: str = "png") -> Path | None:
    """The kymographs of all levels side by side: same x and t axes, the same colour scale
    (contact fraction 0-1), fitted fronts and reference slopes from the project's
    :func:`~detachwave.plot.figures.plot_kymograph`; a dashed line marks the common window's end
    when a level blew up."""
    from detachwave.plot.figures import plot_kymograph
    from detachwave.plot.save import new_figure, save_figure

    shown = [r for r in results if r.ds is not None and "contact" in r.ds]
    if not shown:
        return None
    t0 = min(float(r.ds.attrs.get("sliding_start_time", r.ds["time"].values[0])) for r in shown)
    t1 = max(float(r.ds["time"].values[-1]) for r in shown)
    x0, x1 = _contact_extent(shown, t0)
    cut = math.isfinite(t_end) and any(r.state["status"] == "blew up" for r in shown)
    fig = new_figure((3.2 * len(shown) + 1.2, 5.4))
    axes = fig.subplots(1, len(shown), sharex=True, sharey=True, squeeze=False)
    axes = axes[0]
    for n, (ax, r) in enumerate(zip(axes, shown)):
        plot_kymograph(r.ds, r.analysis, ax=ax, colorbar=False)
        ax.set_xlim(1e3 * x0, 1e3 * x1)
        ax.set_ylim(1e3 * t0, 1e3 * t1)
        if cut:
            ax.axhline(1e3 * t_end, color="tab:orange", lw=1.0, ls="--",
                       label="end of the common window" if n == 0 else None)
        h = r.point.config.geometry.element_size_contact
        ax.set_title(f"h = {h * 1e3:g} mm\n{_status_text(r)}", fontsize="small")
        if n > 0:
            ax.set_ylabel("")
        if ax.get_legend() is not None:
            ax.get_legend().remove()
    handles, labels = {}, []
    for ax in axes:                        # one legend for all: fronts by kind, reference slopes
        for handle, label in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(label, handle)
    if handles:
        fig.legend(list(handles.values()), list(handles), loc="outside lower center",
                   ncols=min(4, len(handles)), fontsize="x-small")
    image = axes[0].images[0] if axes[0].images else axes[0].collections[0]
    fig.colorbar(image, ax=list(axes), label="contact fraction $\\phi$ (1)", shrink=0.8)
    return save_figure(fig, out_dir / "kymographs", figure_format)


def _contact_extent(shown: list[LevelResult], t0: float, pad: float = 0.25) -> tuple[float, float]:
    """x range (m) where any level is in contact while sliding, widened by ``pad`` of its width
    on each side and clipped to the kymographs' grid."""
    lo, hi = math.inf, -math.inf
    grid_lo = min(float(r.ds["x"].values[0]) for r in shown)
    grid_hi = max(float(r.ds["x"].values[-1]) for r in shown)
    for r in shown:
        contact = r.ds["contact"].sel(time=slice(t0, None)).transpose("time", "x")
        touched = np.asarray((contact > 0.5).any("time").values)
        if touched.any():
            x = np.asarray(r.ds["x"].values, float)[touched]
            lo, hi = min(lo, float(x.min())), max(hi, float(x.max()))
    if not math.isfinite(lo):
        return grid_lo, grid_hi
    width = max(hi - lo, 1e-9)
    return max(grid_lo, lo - pad * width), min(grid_hi, hi + pad * width)


# ---- console ----------------------------------------------------------------------------------

def print_tables(results: list[LevelResult], conv: dict[str, Convergence], out_dir: Path,
                 tolerances: dict[str, float] | None = None) -> None:
    """The levels (one column each: the table of converge.md transposed, to fit a terminal), the
    convergence of each quantity and the acceptance criteria."""
    from rich.console import Console
    from rich.table import Table

    console = Console()
    head, rows = level_rows(results)
    table = Table(title=f"convergence study: {out_dir}")
    table.add_column("")
    for r in results:
        table.add_column(f"level {results.index(r)}", justify="right")
    for n, name in enumerate(head):
        table.add_row(name, *(row[n] for row in rows))
    console.print(table)
    head, rows = order_rows(conv)
    table = Table(title="convergence (three finest levels; two: formal order)")
    for col in head:
        table.add_column(col, justify="right")
    for row in rows:
        table.add_row(*row)
    console.print(table)
    checks = criteria(results, tolerances)
    if checks:
        head, rows = criteria_rows(checks)
        table = Table(title=f"acceptance: {sum(r['met'] for r in checks)} of {len(checks)} criteria met")
        for col in head:
            table.add_column(col, justify="right")
        for row in rows:
            table.add_row(*row)
        console.print(table)


def print_dry_run(study: Study) -> None:
    """The levels with their element sizes and the estimated cost of each."""
    from rich.console import Console
    from rich.table import Table

    from detachwave.run.estimate import available_memory, estimate, format_bytes, format_seconds

    table = Table(title=f"convergence study of '{study.source}': {len(study.points)} levels, "
                        f"ratio {study.ratio:g}, {study.refine}")
    head = ["level", "h (mm)", "far (mm)", "elements", "dt (ns)", "steps", "memory", "wall"]
    for col in head:
        table.add_column(col, justify="right")
    total, fits = 0.0, True
    for k, p in enumerate(study.points):
        g = p.config.geometry
        e = estimate(p.config)
        total += e.wall_time
        fits &= e.memory_bytes <= available_memory()
        row = [str(k), f"{g.element_size_contact * 1e3:g}", f"{g.element_size_far * 1e3:g}",
               f"{e.n_elements:,}", f"{e.time_step * 1e9:.3g}", f"{e.n_steps:,}",
               format_bytes(e.memory_bytes), format_seconds(e.wall_time)]
        table.add_row(*row)
    console = Console()
    console.print(table)
    console.print(f"h: element size at the contact, far: element_size_far; estimated wall "
                  f"time of the study: {format_seconds(total)} on one core"
                  + ("" if fits else "; [red]some levels would not fit in this machine's memory[/]"))
    for note in study.notes:
        console.print(f"note: {note}")


# ---- the round-off bands ----------------------------------------------------------------------

NOISE_DIR = "noise"


def noise_bands(results: list[LevelResult], t_end: float, out_dir: Path, seeds: int,
                progress: bool = False) -> list[dict]:
    """The round-off bands of the two finest completed levels (:mod:`detachwave.sweep.noise`):
    ``seeds`` reruns of each on its mesh with the free nodes moved by round-off-level amounts, in
    ``out_dir/noise`` (their rows in its rows.jsonl are reused when the level and the window are
    the same), measured over the study's window. One dict per level: level, point, element size,
    seeds, and the :func:`~detachwave.sweep.noise.bands` of the criteria's quantities."""
    from detachwave.sweep import noise

    folder = Path(out_dir) / NOISE_DIR
    folder.mkdir(exist_ok=True)
    completed = [k for k, r in enumerate(results) if r.state["status"] == "completed" and r.ds is not None]
    out = []
    for k in completed[-2:]:
        r = results[k]
        have = set(_seed_rows(folder, k, r.point.id, t_end, seeds)["seed"])
        for seed in range(1, seeds + 1):
            if seed in have:
                continue
            run_dir = folder / f"level{k}-seed{seed}"
            try:
                row = noise.run_config_seed(r.point.config, seed, run_dir, t_end)
                status = "completed"
            except SimulationUnstable as err:          # a result: recorded, left out of the band
                row = {"seed": seed, "window_end_s": t_end, "folder": str(run_dir), "error": str(err)}
                status = "blew up"
            noise.append_row(folder, {"level": k, "point": r.point.id, "status": status, **row})
            if progress:
                print(f"round-off band: level {k} seed {seed} of {seeds}: {status}", flush=True)
        rows = _seed_rows(folder, k, r.point.id, t_end, seeds)
        blew_up = int((rows["status"] == "blew up").sum()) if "status" in rows else 0
        out.append({"level": k, "point": r.point.id,
                    "element_size_contact": r.point.config.geometry.element_size_contact,
                    "seeds": seeds, "blew_up": blew_up,
                    "bands": noise.bands(r.metrics, rows, TOLERANCES)})
    return out


def _seed_rows(folder: Path, level: int, point: str, t_end: float, seeds: int) -> pd.DataFrame:
    """The rows of seeds 1 to ``seeds`` of ``level`` (its ``point``) over the window to ``t_end``."""
    from detachwave.sweep import noise

    rows = noise.read_rows(folder)
    if rows.empty:
        return pd.DataFrame({"seed": []})
    return rows[(rows["level"] == level) & (rows["point"] == point)
                & np.isclose(rows["window_end_s"], t_end, rtol=1e-12, atol=0.0)
                & (rows["seed"] >= 1) & (rows["seed"] <= seeds)]


def noise_rows(levels: list[dict]) -> tuple[list[str], list[list[str]]]:
    """Header and rows of the round-off table (display units): per quantity, each level's value
    and band, and the band's spread."""
    head = ["quantity"]
    for lv in levels:
        h = f"{lv['element_size_contact'] * 1e3:g} mm"
        seeds = f"{lv['seeds']} seeds" + (f", {lv['blew_up']} of them blew up," if lv.get("blew_up") else "")
        head += [f"{h}: value", f"{h}: band ({seeds} and the level)", f"{h}: spread"]
    out = []
    for name in TOLERANCES:
        header, scale, spec = DISPLAY[name]
        row = [header]
        for lv in levels:
            b = lv["bands"][name]
            spread = _fmt(b["spread"], ".3f") if name in ABSOLUTE else _fmt(b["spread"], ".1%")
            row += [_fmt(b["value"], spec, scale),
                    f"{_fmt(b['min'], spec, scale)} .. {_fmt(b['max'], spec, scale)}", spread]
        out.append(row)
    return head, out


# ---- the command ------------------------------------------------------------------------------

def converge(config: str, out_dir: str | Path, *, levels: int = 3, ratio: float = 2.0,
             overrides: Iterable[str] = (), quick: bool = False, resume: bool = False,
             retry_failed: bool = False, workers: int | None = 1, scheduler: str | None = None,
             progress: bool = True, figure_format: str = "png", command: str = "",
             tolerances: dict[str, float] | None = None, refine: str = "remesh",
             noise_seeds: int = 0, interim: bool = False):
    """Run (or resume) a convergence study into ``out_dir`` and write its tables and figure
    (``tolerances``: the acceptance criteria, :data:`TOLERANCES` by default; ``refine``: how the
    levels' meshes are made, :data:`REFINE`; ``noise_seeds``: round-off reruns of each of the two
    finest levels, :func:`noise_bands`, none by default).

    ``interim``: run nothing; measure the levels completed so far and those under way (from their
    last solver checkpoint, :func:`level_state`; a study may be running in ``out_dir`` meanwhile)
    over their common window, and write the tables and figure into ``out_dir/interim`` (replaced
    at each call), leaving the study's own files alone; :func:`interim_reading`.

    Returns ``(results, convergence, outcome)``: the :class:`LevelResult` of each level
    (coarsest first), the :class:`~detachwave.analysis.convergence.Convergence` of each quantity
    and the sweep outcome (counts of levels run, skipped and failed; a blow-up is not a failure).
    """
    from detachwave.outdir import output_folder
    from detachwave.sweep.collect import collect

    out_dir = Path(out_dir)
    if not isinstance(noise_seeds, int) or noise_seeds < 0:
        raise UserInputError(f"--noise-seeds {noise_seeds}: the number of round-off reruns per level "
                             "must be a whole number >= 0")
    if interim and noise_seeds:
        raise UserInputError("--interim runs nothing, so it cannot run --noise-seeds: give one or the other")
    study = plan_study(config, levels, ratio, overrides, quick, out_dir, refine)
    if interim:
        return interim_reading(study, out_dir, command, tolerances, figure_format)
    with output_folder(out_dir, resume=resume, command="converge",
                       hint=", or --resume to continue its study"):
        write_plan(study, out_dir, config)
        outcome = run_levels(study, out_dir, workers=workers, scheduler=scheduler,
                             retry_failed=retry_failed, progress=progress,
                             figure_format=figure_format)
        collect(out_dir)
        results, t_end = measure(study, out_dir)
        try:
            noise = noise_bands(results, t_end, out_dir, noise_seeds, progress) if noise_seeds else None
            conv = write_tables(study, results, t_end, out_dir, command, tolerances, noise)
            kymograph_figure(results, t_end, out_dir, figure_format)
        finally:
            _close(results)
    return results, conv, outcome


def _close(results: list[LevelResult]) -> None:
    for r in results:
        if r.ds is not None:
            r.ds.close()


INTERIM = "interim"        # the folder of DIR that --interim writes


def interim_reading(study: Study, out_dir: Path, command: str = "",
                    tolerances: dict[str, float] | None = None, figure_format: str = "png"):
    """The tables and figure of :func:`converge` for the levels of ``study`` found in ``out_dir``,
    completed or under way, written into ``out_dir/interim``. Returns what :func:`converge` does,
    with no sweep outcome (None). A folder that holds none of the study's levels is refused."""
    from detachwave.run.checkpoint import config_hashes, stored_config_hash
    from detachwave.sweep.dask_runner import _check_stale

    if not (out_dir / "sweep.json").is_file():
        raise UserInputError(f"{out_dir}: no convergence study here (no sweep.json); --interim reads "
                             "a study that `detachwave converge` has started in this folder")
    folders = [store.point_dir(out_dir, p.id) for p in study.points]
    if not any(f.exists() for f in folders):
        raise UserInputError(f"{out_dir}: none of this study's levels is in the folder; give --interim "
                             "the CONFIG, --levels, --ratio, --refine, --quick and --set the study "
                             "was started with (its sweep.toml lists them)")
    _check_stale(study.points, out_dir)         # a completed level of another config
    stale = [p.id for p, s in zip(study.points, (level_state(p, out_dir, True) for p in study.points))
             if s["status"] == "under way"
             and stored_config_hash(store.point_dir(out_dir, p.id)) not in config_hashes(p.config)]
    if stale:
        raise UserInputError(f"'{out_dir}': the level(s) {', '.join(stale)} under way run another config "
                             "than this one (their checkpoint's config hash differs); give --interim "
                             "the config and --set the study was started with (its sweep.toml)")
    target = out_dir / INTERIM
    results, t_end = measure(study, out_dir, interim=True)
    try:
        if not math.isfinite(t_end):
            raise UserInputError(f"{out_dir}: no level has frames past the start of sliding yet, so "
                                 "there is nothing to measure; try again once a level is sliding")
        target.mkdir(exist_ok=True)
        conv = write_tables(study, results, t_end, target, command, tolerances)
        kymograph_figure(results, t_end, target, figure_format)
    finally:
        _close(results)
    return results, conv, None


def register(app) -> None:
    import typer

    from detachwave.plot.save import check_format, format_option

    @app.command("converge")
    def converge_command(
            config: str = typer.Argument(..., help="TOML config file, or demo / demo-quick."),
            out: Path = typer.Option(..., "-o", "--out", help="Study folder (created; reused with --resume)."),
            levels: int = typer.Option(3, "--levels", help="Number of element sizes (>= 2; 3 for the observed order)."),
            ratio: float = typer.Option(2.0, "--ratio", help="Refinement ratio of the element size at the contact (> 1; a whole number with --refine split)."),
            refine: str = typer.Option("remesh", "--refine", help="How the levels' meshes are made: remesh (each meshed anew at its size) or split (nested: the coarsest mesh with every element split, the whole body refined)."),
            quick: bool = typer.Option(False, "--quick", help="The shorter loading times of `demo --quick`."),
            set_: Optional[List[str]] = typer.Option(None, "--set", help="Override for every level: section.key=value (repeatable)."),
            resume: bool = typer.Option(False, "--resume", help="Continue a study in its folder (completed levels are kept)."),
            retry_failed: bool = typer.Option(False, "--retry-failed", help="Rerun levels that failed (a blow-up is a result and is kept)."),
            workers: int = typer.Option(1, "--workers", help="Levels run side by side on a local cluster."),
            scheduler: Optional[str] = typer.Option(None, "--scheduler", help="Address of a running dask scheduler."),
            tolerance: Optional[List[str]] = typer.Option(None, "--tolerance", help="Acceptance tolerance between the two finest levels, NAME=VALUE (repeatable; a fraction, absolute for slip_fraction_in_contact); NAME one of " + ", ".join(QUANTITIES) + "; defaults: " + ", ".join(f"{k}={v:g}" for k, v in TOLERANCES.items()) + "."),
            noise_seeds: int = typer.Option(0, "--noise-seeds", help="Round-off reruns of each of the two finest levels (their mesh's free nodes moved by 1e-9 of the body's extent): the band of each quantity, in converge.md beside the criteria."),
            interim: bool = typer.Option(False, "--interim", help="Run nothing: measure the levels completed so far and those under way (from their last checkpoint; the study may be running) over their common window, into DIR/interim."),
            dry_run: bool = typer.Option(False, "--dry-run", help="List the levels with their element sizes and estimated cost, and stop."),
            no_progress: bool = typer.Option(False, "--no-progress", help="No progress bar."),
            figure_format: str = format_option()) -> None:
        """Run the case at successively refined meshes; observed order and GCI of each quantity."""
        figure_format = check_format(figure_format)
        tolerances = parse_tolerances(tolerance or ())
        if noise_seeds < 0:
            raise UserInputError(f"--noise-seeds {noise_seeds}: the number of round-off reruns per "
                                 "level must be a whole number >= 0")
        if dry_run:
            print_dry_run(plan_study(config, levels, ratio, set_ or (), quick, out, refine))
            return
        results, conv, outcome = converge(
            config, out, levels=levels, ratio=ratio, overrides=set_ or (), quick=quick,
            resume=resume, retry_failed=retry_failed,
            workers=None if scheduler else workers, scheduler=scheduler,
            progress=not no_progress, figure_format=figure_format, tolerances=tolerances, refine=refine,
            noise_seeds=noise_seeds, interim=interim,
            command=" ".join(["detachwave converge", config, "-o", str(out), "--levels", str(levels),
                              "--ratio", f"{ratio:g}", *(["--refine", refine] if refine != "remesh" else []),
                              *(["--quick"] if quick else []),
                              *(f"--set {item}" for item in set_ or ()),
                              *(f"--tolerance {item}" for item in tolerance or ()),
                              *(["--noise-seeds", str(noise_seeds)] if noise_seeds else []),
                              *(["--interim"] if interim else [])]))
        where = out / INTERIM if interim else out
        print_tables(results, conv, where, tolerances)
        typer.echo(f"tables: {where / 'converge.md'} (converge.csv, converge_order.csv, "
                   f"converge.json); kymographs: {where / ('kymographs.' + figure_format)}")
        if outcome is not None and outcome.failed:
            typer.echo("some levels failed (not a blow-up): see converge.md; rerun them with "
                       "--resume --retry-failed", err=True)
            raise typer.Exit(1)
