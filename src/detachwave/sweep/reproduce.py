"""The reproduction study as one command: ``detachwave reproduce -o DIR [--quick] [--preset NAME]``.

Every figure of the paper (Figs. 2b, 3a-c, 4a-c, A1) rebuilt from runs, the E and density sweeps
at the paper's speeds with their exponents and 95 % intervals per sliding speed, the master curve
(front speed / c_R against V / c_R) with a computed collapse number, and the claims table of
:mod:`detachwave.sweep.claims` with each claim's measured number, interval, verdict and mesh level.

The run settings are a *preset*, a TOML file shipped with the package
(``detachwave/configs/reproduce_<name>.toml``: ``converged``, the package defaults, and ``paper``,
the paper's own model) or any file of the same layout (``--preset PATH``); its layout is described
at the top of those files. Each study of the preset is a sweep (:mod:`detachwave.sweep.plan`) run
by the sweep machinery into its own sweep folder, so the study is resumable like a sweep: rerun the
same command to continue (finished runs are skipped, half-written ones resumed or rerun). A study
with an axis other than E, the density and the sliding speed is a *parameter study*
(:mod:`detachwave.sweep.reproduce_parameters`: the presets' ``unstated``, K/mu, the friction pair
and law, the indentation): it is left out of the claims and fits and gets its own table of
fronts and per-run answers on the page.

Layout of DIR::

    reproduce.json          the preset's name, source text and --quick (a rerun must match)
    specs/<study>.toml      the sweep file of each study (written from the preset)
    <study>/                a sweep folder each (plan.csv, points/, sweep.csv, report/ of
                            `detachwave report`)
    reproduction.md         the page: claims, exponents, master curve, figures, commands
    reproduction.json       the numbers of the page (claims, exponents, master curve)
    reproduction/           its figures

With ``--levels N`` (:mod:`detachwave.sweep.reproduce_levels`) DIR holds ``level0/`` ...
``level<N-1>/``, each laid out as above at its element size, and DIR/reproduction.md(.json),
DIR/refinement/ (its figures) compare them (claims, exponents and runs under refinement); ``--studies``
runs a subset of the preset's studies, ``--only section.key=values`` a slice of their points.
"""
from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

from detachwave.errors import UserInputError

PRESETS = ("converged", "paper")
DEFAULT_PRESET = "converged"
PRESET_KEYS = ("name", "description", "set", "reference", "studies", "quick")
STUDY_KEYS = ("description", "set", "axes", "mode", "skip")
STATE = "reproduce.json"
PAGE = "reproduction.md"
NUMBERS = "reproduction.json"
SPECS = "specs"
BASE = "demo"                 # the sweeps' base: the package defaults (the 2D paper case)


@dataclass(frozen=True)
class StudyPlan:
    """One study of a preset: a sweep over ``axes`` with ``fixed`` overrides (flat
    ``section.key`` names; the preset's [set] first, then the study's own); ``mode`` as in a
    sweep file: ``"product"`` (every combination) or ``"zip"`` (the axes' values taken element by
    element: one run per position)."""

    name: str
    description: str
    fixed: dict[str, Any]
    axes: dict[str, list]
    mode: str = "product"


@dataclass(frozen=True)
class Preset:
    """A parsed preset (see the module docstring); ``quick`` tells whether [quick] was applied."""

    name: str
    source: Path
    text: str
    description: str
    quick: bool
    quick_description: str
    reference: dict[str, Any]
    studies: list[StudyPlan] = field(default_factory=list)

    @property
    def digest(self) -> str:
        return hashlib.sha256(self.text.encode()).hexdigest()[:16]


# ---- the preset -----------------------------------------------------------------------------------

def preset_path(preset: str | Path) -> Path:
    """The packaged ``reproduce_<name>.toml`` for a bare name, else an existing file."""
    text = str(preset)
    if text in PRESETS:
        from importlib import resources
        return Path(str(resources.files("detachwave.configs").joinpath(f"reproduce_{text}.toml")))
    path = Path(text)
    if path.is_file():
        return path.resolve()
    raise UserInputError(f"--preset {text!r}: neither a packaged preset ({', '.join(PRESETS)}) nor "
                         "an existing preset file (TOML laid out as src/detachwave/configs/"
                         "reproduce_paper.toml)")


def _table(data: Any, where: str) -> dict:
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise UserInputError(f"{where} must be a table, got {data!r}")
    return data


def _check_keys(data: dict, allowed: tuple, where: str) -> None:
    unknown = [k for k in data if k not in allowed]
    if unknown:
        raise UserInputError(f"{where}: unknown key(s) {', '.join(unknown)}; allowed are "
                             f"{', '.join(allowed)} (see src/detachwave/configs/reproduce_paper.toml)")


def _check_flat(values: dict, where: str) -> dict:
    from detachwave.sweep.plan import check_key
    for name in values:
        check_key(name, where)
    return dict(values)


def load_preset(preset: str | Path = DEFAULT_PRESET, quick: bool = False) -> Preset:
    """Parse and check a preset (keys, studies, axes); with ``quick`` its [quick] part applied.
    Raises UserInputError naming the file and the key."""
    from detachwave.config.load import tomllib
    from detachwave.sweep.plan import MODES, check_axes

    path = preset_path(preset)
    text = path.read_text()
    where = f"preset '{path}'"
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise UserInputError(f"{where} is not valid TOML: {err}") from None
    _check_keys(data, PRESET_KEYS, where)
    fixed = _check_flat(_table(data.get("set"), f"{where}: [set]"), f"{where}: [set]")
    studies = _table(data.get("studies"), f"{where}: [studies]")
    if not studies:
        raise UserInputError(f"{where}: no [studies.<name>] table; a preset runs at least one study")
    quick_data = _table(data.get("quick"), f"{where}: [quick]") if quick else {}
    if quick:
        _check_keys(quick_data, ("description", "set", "studies"), f"{where}: [quick]")
    quick_fixed = _check_flat(_table(quick_data.get("set"), f"{where}: [quick.set]"), f"{where}: [quick.set]")
    quick_studies = _table(quick_data.get("studies"), f"{where}: [quick.studies]")
    unknown = [n for n in quick_studies if n not in studies]
    if unknown:
        raise UserInputError(f"{where}: [quick.studies] names {', '.join(unknown)}, which are not "
                             f"studies of the preset ({', '.join(studies)})")
    plans = []
    for name, body in studies.items():
        here = f"{where}: [studies.{name}]"
        if not name.replace("_", "").isalnum():
            raise UserInputError(f"{here}: a study's name is a folder name: letters, digits and _ only")
        body = _table(body, here)
        _check_keys(body, STUDY_KEYS, here)
        q = _table(quick_studies.get(name), f"{where}: [quick.studies.{name}]")
        _check_keys(q, STUDY_KEYS, f"{where}: [quick.studies.{name}]")
        if q.get("skip", body.get("skip", False)):
            continue
        merged = {**fixed, **_check_flat(_table(body.get("set"), here), here), **quick_fixed,
                  **_check_flat(_table(q.get("set"), here), here)}
        axes = _table(q.get("axes"), here) or _table(body.get("axes"), here)
        if not axes:
            raise UserInputError(f"{here}: no [axes]; a study sweeps at least one key")
        mode = q.get("mode", body.get("mode", "product"))
        if mode not in MODES:
            raise UserInputError(f"{here}: mode = {mode!r} is not allowed; use \"product\" (every "
                                 "combination of the axes) or \"zip\" (the axes element by element)")
        check_axes(axes, mode, f"{here}: [axes]")       # the sweep file's own check of its axes
        for key in axes:
            merged.pop(key, None)             # an axis wins over a fixed value of the preset
        plans.append(StudyPlan(name, str(body.get("description", name)), merged, dict(axes), mode))
    reference = _table(data.get("reference"), f"{where}: [reference]")
    return Preset(str(data.get("name", path.stem)), path, text, str(data.get("description", "")),
                  quick, str(quick_data.get("description", "")), dict(reference), plans)


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value) if not isinstance(value, float) or math.isfinite(value) else "nan"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_toml_value(v)}" for k, v in value.items()) + "}"
    raise UserInputError(f"preset value {value!r} cannot be written to a sweep file")


def sweep_text(preset: Preset, study: StudyPlan) -> str:
    """The sweep file of ``study`` (base "demo", the study's mode)."""
    lines = [f"# study '{study.name}' of the reproduction preset '{preset.name}'"
             + (" (--quick)" if preset.quick else "") + f": {study.description}",
             f"# written by `detachwave reproduce` from {preset.source.name}",
             f'base = "{BASE}"', f'mode = "{study.mode}"', "replicates = 1", "", "[set]"]
    lines += [f"{json.dumps(k)} = {_toml_value(v)}" for k, v in study.fixed.items()]
    lines += ["", "[axes]"] + [f"{json.dumps(k)} = {_toml_value(v)}" for k, v in study.axes.items()]
    return "\n".join(lines) + "\n"


def write_specs(preset: Preset, out_dir: Path) -> dict:
    """Write DIR/specs/<study>.toml and return ``{study name: SweepSpec}`` (all points checked)."""
    from detachwave.sweep.plan import build_plan, load_spec

    folder = Path(out_dir) / SPECS
    folder.mkdir(parents=True, exist_ok=True)
    specs = {}
    for study in preset.studies:
        path = folder / f"{study.name}.toml"
        path.write_text(sweep_text(preset, study))
        specs[study.name] = load_spec(path)
        build_plan(specs[study.name])         # every point resolved before anything runs
    return specs


def plans(preset: Preset) -> dict:
    """``{study name: list of Points}`` without writing anything (for ``--dry-run``)."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        from detachwave.sweep.plan import build_plan
        return {name: build_plan(spec) for name, spec in write_specs(preset, Path(tmp)).items()}


# ---- the cost -----------------------------------------------------------------------------------

def cost_lines(preset: Preset, workers: int | None = None) -> list[str]:
    """The estimated cost (:mod:`detachwave.run.estimate`) per study and in all."""
    from detachwave.run.estimate import estimate, format_bytes, format_seconds, total
    from detachwave.sweep.dask_runner import default_workers

    n = workers or default_workers()
    lines, every = [], []
    for name, points in plans(preset).items():
        est = [estimate(p.config) for p in points]
        every += est
        t = total(est)
        lines.append(f"study {name}: {len(points)} runs, {format_seconds(t['wall_time'])} on one core, "
                     f"largest mesh {t['largest_mesh']:,} elements, largest run "
                     f"{format_bytes(t['max_memory_bytes'])}")
    t = total(every)
    lines.append(f"in all: {t['points']} runs, {t['element_cycles']:.3g} element-cycles, "
                 f"{format_seconds(t['wall_time'])} on one core, about "
                 f"{format_seconds(t['wall_time'] / n)} on {n} workers (the estimator's throughput; "
                 "contact, load control and the analysis come on top)")
    return lines


# ---- running ------------------------------------------------------------------------------------

def check_state(preset: Preset, out_dir: Path) -> None:
    """Refuse to continue a study of another preset or variant in ``out_dir``; record this one."""
    from detachwave.sweep import store

    path = Path(out_dir) / STATE
    record = store.read_json(path)
    mine = {"preset": preset.name, "source": str(preset.source), "digest": preset.digest,
            "quick": preset.quick}
    if record is not None and ((record.get("digest"), record.get("quick"), record.get("levels", 1))
                               != (preset.digest, preset.quick, 1)):
        was = (f"preset '{record.get('preset')}'" + (" --quick" if record.get("quick") else "")
               + (f" at --levels {record['levels']}" if record.get("levels", 1) != 1 else ""))
        now = f"preset '{preset.name}'" + (" --quick" if preset.quick else "")
        raise UserInputError(f"'{out_dir}' holds the reproduction study of {was} (preset digest "
                             f"{record.get('digest')}); this command asks for {now} (digest "
                             f"{preset.digest}). Continue it with the same --preset and --quick, write "
                             "this one to a new -o DIR, or pass --overwrite to replace the folder")
    if record is None:
        store.write_json_atomic(path, {**mine, "preset_text": preset.text, "started": store.now()})


@dataclass
class StudyOutcome:
    name: str
    folder: Path
    total: int
    done: int
    skipped: int
    failed: int


def run_studies(preset: Preset, out_dir: Path, *, workers: int | None = None,
                scheduler: str | None = None, retry_failed: bool = False, progress: bool = True,
                figure_format: str = "png", security=None) -> list[StudyOutcome]:
    """Run every study's sweep into DIR/<study> (resumable), then its `detachwave report`."""
    from detachwave.outdir import output_folder
    from detachwave.plot.report import write_report
    from detachwave.sweep.dask_runner import run_sweep

    out_dir = Path(out_dir)
    check_state(preset, out_dir)
    specs = write_specs(preset, out_dir)
    outcomes = []
    for name, spec in specs.items():
        folder = out_dir / name
        if progress:
            print(f"reproduce: study {name} ({len(spec.axes)} axes) -> {folder}", flush=True)
        with output_folder(folder, resume=True, command="reproduce"):
            result = run_sweep(spec, folder, scheduler=scheduler, workers=workers,
                               retry_failed=retry_failed, progress=progress,
                               figure_format=figure_format, security=security)
        with output_folder(folder / "report", resume=True, parents=False, command="report"):
            write_report(folder, figure_format=figure_format)
        outcomes.append(StudyOutcome(name, folder, result.total, result.done, result.skipped,
                                     result.failed))
    return outcomes


def reproduce(preset: str | Path, out_dir: str | Path, *, quick: bool = False,
              workers: int | None = None, scheduler: str | None = None, retry_failed: bool = False,
              progress: bool = True, figure_format: str = "png", security=None,
              command: str | None = None, levels: int = 1, ratio: float = 2.0,
              studies: list[str] | None = None,
              only: list[str] | None = None) -> tuple[Path, list[StudyOutcome]]:
    """The whole study into ``out_dir`` (prepared by the caller, :mod:`detachwave.outdir`):
    the runs, the studies' reports, then DIR/reproduction.md; returns its path and the outcomes.
    With ``levels`` > 1 every study runs at that many mesh levels, each level a reproduction
    folder DIR/level<k>, and DIR/reproduction.md compares them
    (:mod:`detachwave.sweep.reproduce_levels`); ``studies`` runs a subset of the preset's studies,
    ``only`` (``section.key=values`` items) a slice of their points."""
    from detachwave.sweep import reproduce_levels as L
    from detachwave.sweep.reproduce_figures import write_page

    L.check_levels(levels, ratio)
    parsed = L.narrow(load_preset(preset, quick=quick), studies, only)
    out_dir = Path(out_dir)
    command = command or (f"detachwave reproduce -o {out_dir} --preset {parsed.name}"
                          + (" --quick" if quick else "")
                          + (f" --studies {','.join(studies)}" if studies else "")
                          + "".join(f" --only {item}" for item in only or ())
                          + (f" --levels {levels} --ratio {ratio:g}" if levels > 1 else ""))
    full_preset = L.narrow(load_preset(parsed.source, quick=False), studies, only)

    def full_cost(level: int) -> tuple:           # the full variant's estimated cost at a level
        return tuple(cost_lines(L.refine(full_preset, level, ratio), workers))

    if levels == 1:
        outcomes = run_studies(parsed, out_dir, workers=workers, scheduler=scheduler,
                               retry_failed=retry_failed, progress=progress,
                               figure_format=figure_format, security=security)
        page = write_page(parsed, out_dir, outcomes, figure_format=figure_format, command=command,
                          full_cost=full_cost(0))
        return page, outcomes
    check_levels_state(parsed, out_dir, levels, ratio)
    presets = [L.refine(parsed, k, ratio) for k in range(levels)]
    pages, every = [], []
    for k, level in enumerate(presets):
        folder = L.level_folder(out_dir, k)
        folder.mkdir(exist_ok=True)
        if progress:
            print(f"reproduce: mesh level {k} -> {folder}", flush=True)
        outcomes = run_studies(level, folder, workers=workers, scheduler=scheduler,
                               retry_failed=retry_failed, progress=progress,
                               figure_format=figure_format, security=security)
        pages.append(write_page(level, folder, outcomes, figure_format=figure_format,
                                command=command + f" (level {k})", full_cost=full_cost(k)))
        every += outcomes
    page = L.write_levels_page(presets, out_dir, pages, figure_format=figure_format, command=command)
    return page, every


def check_levels_state(preset: Preset, out_dir: Path, levels: int, ratio: float) -> None:
    """Refuse to continue, in ``out_dir``, a study of other levels, ratio or preset."""
    from detachwave.sweep import store

    path = Path(out_dir) / STATE
    mine = {"preset": preset.name, "digest": preset.digest, "quick": preset.quick,
            "levels": levels, "ratio": float(ratio)}
    record = store.read_json(path)
    if record is not None and any(record.get(k) != v for k, v in mine.items() if k != "preset"):
        raise UserInputError(f"'{out_dir}' holds the reproduction study of preset '{record.get('preset')}'"
                             f" at --levels {record.get('levels', 1)} --ratio {record.get('ratio', '-')}"
                             + (" --quick" if record.get("quick") else "") + f" (digest {record.get('digest')}); "
                             f"this command asks for preset '{preset.name}' at --levels {levels} --ratio "
                             f"{ratio:g}" + (" --quick" if preset.quick else "") + f" (digest {preset.digest}). "
                             "Continue it with the same options, write this one to a new -o DIR, or pass "
                             "--overwrite to replace the folder")
    if record is None:
        store.write_json_atomic(path, {**mine, "source": str(preset.source), "preset_text": preset.text,
                                       "started": store.now()})


# ---- the command ----------------------------------------------------------------------------------

def register(app) -> None:
    import typer

    from detachwave.plot.save import check_format, format_option

    @app.command("reproduce")
    def reproduce_command(
            out: Path = typer.Option(..., "-o", "--out", help="Study folder (created; rerun the same command to resume)."),
            quick: bool = typer.Option(False, "--quick", help="The preset's reduced variant: coarse, short runs (CI); unconverged, not evidence."),
            preset: str = typer.Option(DEFAULT_PRESET, "--preset", help=f"Run settings: {' | '.join(PRESETS)} (packaged, src/detachwave/configs/reproduce_*.toml) or a preset file."),
            overwrite: bool = typer.Option(False, "--overwrite", help="Replace the folder (only one that detachwave wrote)."),
            dry_run: bool = typer.Option(False, "--dry-run", help="Check every run of the study and print its estimated cost; writes nothing."),
            workers: Optional[int] = typer.Option(None, "--workers", help="Local worker processes (default: the CPUs)."),
            scheduler: Optional[str] = typer.Option(None, "--scheduler", help="Address of a running dask scheduler."),
            retry_failed: bool = typer.Option(False, "--retry-failed", help="Rerun runs that failed before."),
            no_progress: bool = typer.Option(False, "--no-progress", help="No progress bars."),
            levels: int = typer.Option(1, "--levels", help="Mesh levels: every study also at h / ratio, h / ratio^2, ... (DIR/level<k>); the page compares them."),
            ratio: float = typer.Option(2.0, "--ratio", help="Refinement ratio of the element size at the contact between levels (> 1)."),
            studies: Optional[str] = typer.Option(None, "--studies", help="Comma-separated subset of the preset's studies (e.g. E,rho)."),
            only: Optional[list[str]] = typer.Option(None, "--only", help="section.key=value(s): only the points with these values (e.g. loading.sliding_velocity=3); repeatable."),
            figure_format: str = format_option()) -> None:
        """The paper's figures, sweeps, master curve and claims from runs: DIR/reproduction.md."""
        from detachwave.outdir import output_folder
        from detachwave.sweep import reproduce_levels as L

        figure_format = check_format(figure_format)
        L.check_levels(levels, ratio)
        names = [n.strip() for n in studies.split(",") if n.strip()] if studies is not None else None
        if studies is not None and not names:
            raise UserInputError("--studies is empty: give a comma-separated subset of the preset's studies")
        parsed = L.narrow(load_preset(preset, quick=quick), names, only)   # checked before any folder is made
        if dry_run:
            for k in range(levels):
                level = L.refine(parsed, k, ratio)
                typer.echo(f"preset '{level.name}'" + (" --quick" if quick else "") + f" ({parsed.source})")
                for line in cost_lines(level, workers):
                    typer.echo(line)
            return
        with output_folder(out, overwrite=overwrite, resume=not overwrite, command="reproduce"):
            page, outcomes = reproduce(preset, out, quick=quick, workers=workers, scheduler=scheduler,
                                       retry_failed=retry_failed, progress=not no_progress,
                                       figure_format=figure_format, levels=levels, ratio=ratio,
                                       studies=names, only=only)
        failed = sum(o.failed for o in outcomes)
        for o in outcomes:
            typer.echo(f"study {o.name}: {o.total} runs, {o.done} run now, {o.skipped} skipped, "
                       f"{o.failed} failed ({o.folder})")
        typer.echo(f"reproduction written to {page}")
        if failed:
            typer.echo("failed runs keep FAILED.json with their error; rerun them with --retry-failed")
            raise typer.Exit(1)
