"""The run-to-run noise of one level of a convergence study.

The solver is deterministic: the same mesh and config run bit for bit. So a level's noise is
measured as what round-off-level changes do to it: the level's own mesh with every node that is
on none of its named sets (contact surface, anchored face, sides) moved by a uniform random
vector of at most ``amplitude`` per coordinate (by default 1e-9 of the body's largest extent:
4e-11 m on the demo's half-disk, 40 mm wide), run with the level's config and measured
over the study's window with the study's own :func:`~detachwave.sweep.metrics.level_metrics`.
Seed 0 moves nothing: it reruns the level's mesh through the importer and must give the level's
numbers exactly (checked by :func:`compare_to_level`), which tests the bookkeeping of the rest.

Stick-slip amplifies such differences (from the start of sliding on: docs/convergence.md), so
the spread of the seeds is the band within which a change between two levels says nothing about
the mesh. ``detachwave converge --noise-seeds`` runs it for the two finest levels,
``benchmarks/converge_noise.py`` for any level.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from detachwave.errors import UserInputError

RELATIVE_AMPLITUDE = 1.0e-9          # of the body's largest extent
ROWS = "rows.jsonl"


def level_point(study_dir: Path, level: int) -> tuple[str, dict]:
    """The point folder name of ``level`` (0 = coarsest) in a study folder and its converge.json
    record (UserInputError if the study or the level is not there, or the level did not complete)."""
    summary = Path(study_dir) / "converge.json"
    if not summary.is_file():
        raise UserInputError(f"{study_dir}: no converge.json (run `detachwave converge` into it first)")
    records = json.loads(summary.read_text())["level_results"]
    if not 0 <= level < len(records):
        raise UserInputError(f"--level {level}: the study has levels 0 to {len(records) - 1}")
    record = records[level]
    if record.get("status") != "completed":
        raise UserInputError(f"level {level} ({record['point']}) is {record.get('status')!r}, not completed")
    return record["point"], record


def perturbed_mesh(mesh, seed: int, amplitude: float | None = None):
    """A meshio.Mesh of ``mesh`` (as :func:`detachwave.mesh.importer.to_meshio` writes it) with the
    nodes on none of its named sets moved by uniform random vectors in [-a, a] per coordinate,
    ``a`` = ``amplitude`` (m; default :data:`RELATIVE_AMPLITUDE` x the largest extent); seed 0
    moves nothing. Returns (meshio mesh, a)."""
    from detachwave.mesh import importer

    nodes = np.asarray(mesh.nodes)
    if amplitude is None:
        amplitude = RELATIVE_AMPLITUDE * float(np.max(nodes.max(axis=0) - nodes.min(axis=0)))
    on_set = np.zeros(mesh.n_nodes, bool)
    for ids in mesh.boundaries.values():
        on_set[np.asarray(ids, np.int64)] = True
    m = importer.to_meshio(mesh)
    if seed != 0:
        free = ~on_set
        rng = np.random.default_rng(seed)
        m.points[free] += amplitude * rng.uniform(-1.0, 1.0, (int(free.sum()), nodes.shape[1]))
    return m, amplitude


def run_config_seed(config, seed: int, run_dir: Path, t_end: float, amplitude: float | None = None,
                    progress: bool = False) -> dict:
    """Run ``config`` on its mesh perturbed with ``seed`` (:func:`perturbed_mesh`) into ``run_dir``
    and return its quantities over the window from the start of sliding to ``t_end`` (s), as
    :func:`~detachwave.sweep.metrics.level_metrics` gives them, with the seed, the amplitude (m),
    the window's end and the folder."""
    from detachwave.analysis import analyze
    from detachwave.config.load import build, to_dict
    from detachwave.mesh.body import build_mesh
    from detachwave.run.procedure import simulate
    from detachwave.sweep.metrics import level_metrics

    m, amplitude = perturbed_mesh(build_mesh(config.geometry), seed, amplitude)
    data = to_dict(config)
    data["geometry"].update(kind="mesh", mesh_file="in-memory", subdivide=1)
    ds = simulate(build(data, "noise run"), run_dir, progress=progress, overwrite=True,
                  analyze=False, mesh=m)
    try:
        metrics = level_metrics(ds, analyze(ds, t_max=t_end), config.loading.ramp_time, t_end)
    finally:
        ds.close()
    return {"seed": seed, "amplitude_m": amplitude, "window_end_s": t_end, "folder": str(run_dir),
            **metrics}


def run_seed(study_dir: Path, level: int, seed: int, out_dir: Path, amplitude: float | None = None,
             progress: bool = False) -> dict:
    """Run ``level`` of a finished study on its mesh perturbed with ``seed`` into
    ``out_dir/level<K>-seed<S>`` (over the study's window) and return its row (:func:`run_config_seed`,
    with the level and its point)."""
    from detachwave.config.load import load_config

    study_dir = Path(study_dir)
    point, _ = level_point(study_dir, level)
    config = load_config(study_dir / "points" / point / "config.toml")
    t_end = json.loads((study_dir / "converge.json").read_text())["window"]["end_s"]
    row = run_config_seed(config, seed, Path(out_dir) / f"level{level}-seed{seed}", t_end, amplitude, progress)
    return {"level": level, "point": point, **row}


def bands(values: dict[str, float], rows: pd.DataFrame, names) -> dict[str, dict]:
    """Per quantity of ``names``: the band (min, max) of a level's own value (``values``) and its
    seeds' (``rows``, NaN left out), the number of runs in it and its spread (relative to the
    level's value; absolute for the slip fraction)."""
    out = {}
    for name in names:
        ref = values.get(name)
        ref = math.nan if ref is None else float(ref)
        seeds = rows[name].tolist() if name in rows else []
        v = np.array([ref] + [math.nan if x is None else float(x) for x in seeds])
        ok = v[np.isfinite(v)]
        lo, hi = (float(ok.min()), float(ok.max())) if ok.size else (math.nan, math.nan)
        spread = ((hi - lo) if name == "slip_fraction_in_contact"
                  else (hi - lo) / abs(ref) if math.isfinite(ref) and ref else math.nan)
        out[name] = {"value": ref, "min": lo, "max": hi, "runs": int(ok.size), "spread": spread}
    return out


def append_row(out_dir: Path, row: dict) -> None:
    """One seed's row appended to ``out_dir/rows.jsonl`` (NaN written as null)."""
    clean = {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in row.items()}
    with open(Path(out_dir) / ROWS, "a") as f:
        f.write(json.dumps(clean) + "\n")


def read_rows(out_dir: Path) -> pd.DataFrame:
    """The rows of ``out_dir/rows.jsonl``, the last row of each (level, seed) kept."""
    path = Path(out_dir) / ROWS
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()] if path.exists() else []
    table = pd.DataFrame(rows)
    if table.empty:
        return table
    return table.drop_duplicates(["level", "seed"], keep="last").sort_values(["level", "seed"])


def compare_to_level(study_dir: Path, row: dict, names=None) -> list[str]:
    """The quantities of an unperturbed (seed 0) row that differ from the level's converge.json
    record (names of :data:`~detachwave.sweep.metrics.QUANTITIES` by default): empty when the rerun
    reproduces the level."""
    from detachwave.sweep.metrics import QUANTITIES

    _, record = level_point(study_dir, int(row["level"]))
    differ = []
    for name in names or QUANTITIES:
        a, b = record.get(name), row.get(name)
        a = math.nan if a is None else float(a)
        b = math.nan if b is None else float(b)
        if not (a == b or (math.isnan(a) and math.isnan(b))):
            differ.append(name)
    return differ


def noise_table(study_dir: Path, out_dir: Path) -> pd.DataFrame:
    """Per level measured and quantity: :func:`bands` of the level and its perturbed seeds (seed 0
    is the level itself) and the change to the next finer level of the study (relative to the
    finer one; absolute for the slip fraction), so that a change can be read against the band."""
    from detachwave.sweep.metrics import QUANTITIES

    records = json.loads((Path(study_dir) / "converge.json").read_text())["level_results"]
    rows = read_rows(out_dir)
    out = []
    for level in sorted(set(rows["level"])) if not rows.empty else []:
        base = records[level]
        finer = records[level + 1] if level + 1 < len(records) else None
        seeds = rows[(rows["level"] == level) & (rows["seed"] != 0)]
        for name, band in bands(base, seeds, QUANTITIES).items():
            change = math.nan
            if finer is not None and finer.get(name) is not None and base.get(name) is not None:
                a, b = float(base[name]), float(finer[name])
                change = (b - a) if name == "slip_fraction_in_contact" else (b - a) / b if b else math.nan
            out.append({"level": level, "quantity": name, "level_value": band["value"],
                        "min": band["min"], "max": band["max"], "runs": band["runs"],
                        "spread": band["spread"], "change_to_finer": change})
    return pd.DataFrame(out)
