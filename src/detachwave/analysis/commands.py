"""``detachwave analyze RESULT.nc [-o DIR] [--overwrite]``: fronts.csv, summary.json, figures; and
``detachwave compare SOURCE ... -o DIR``: kymographs side by side (:mod:`detachwave.analysis.compare`)."""
from __future__ import annotations

from pathlib import Path

import typer

from detachwave.analysis.kymograph import open_kymograph
from detachwave.errors import UserInputError
from detachwave.plot.save import check_format, format_option


def print_fronts(fronts, console=None) -> None:
    """A rich table of the fronts (times in ms, positions in mm, speeds in m/s)."""
    from rich import box
    from rich.console import Console
    from rich.table import Table
    table = Table(title=f"{len(fronts)} fronts (t in ms, speeds in m/s)", pad_edge=False, box=box.SIMPLE_HEAD)
    for name in ("#", "kind", "t0", "t1", "mean", "max", "exit", "/cR", "/cs", "/cp", "regime"):
        table.add_column(name, justify="left" if name in ("kind", "regime") else "right",
                         no_wrap=True)
    for r in fronts.itertuples():
        table.add_row(str(r.front_id), r.kind, f"{r.t_start * 1e3:.3f}", f"{r.t_end * 1e3:.3f}",
                      f"{r.speed_mean:.3g}", f"{r.speed_max:.3g}", f"{r.speed_at_exit:.3g}",
                      f"{r.ratio_to_rayleigh:.2f}", f"{r.ratio_to_shear:.2f}",
                      f"{r.ratio_to_longitudinal:.2f}", r.regime)
    (console or Console()).print(table)


def analyze_command(
    result: Path = typer.Argument(..., help="Result file (netCDF4) in the kymograph schema."),
    out: Path = typer.Option(None, "-o", "--out", help="Output folder (default: the file's)."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace existing analysis files."),
    figure_format: str = format_option(),
) -> None:
    """Track and classify the fronts; write fronts.csv, summary.json and figures."""
    from rich.console import Console

    from detachwave.analysis import analyze, write_outputs
    from detachwave.outdir import output_folder
    figure_format = check_format(figure_format)
    ds = open_kymograph(result)
    analysis = analyze(ds)
    # beside the result file: new files only; write_outputs refuses to replace its own without --overwrite
    with output_folder(out or result.parent, add=True, command="analyze") as folder:
        paths = write_outputs(analysis, ds, folder, overwrite=overwrite, figure_format=figure_format)
    console = Console()
    if not console.is_terminal:
        console = Console(width=120)
    print_fronts(analysis.fronts, console)
    frequency = analysis.frequency
    if frequency is not None and frequency.event_times.size >= 3:
        console.print(f"scratch-point frequency: {frequency.mean:.4g} +- "
                      f"{frequency.uncertainty:.2g} Hz (events), {frequency.spectral_peak:.4g} Hz "
                      "(spectral peak)")
    for note in analysis.notes:
        console.print(f"note: {note}")
    console.print(f"wrote {', '.join(p.name for p in paths)} to {paths[0].parent}")


def _parse_range(text: str | None):
    """``X0:X1`` (m) -> (X0, X1); None stays None. UserInputError if it is not two numbers."""
    if text is None:
        return None
    try:
        lo, hi = (float(v) for v in str(text).split(":"))
    except ValueError:
        raise UserInputError(f"--x-range {text!r}: give two positions in metres as X0:X1, e.g. "
                             "--x-range -0.006:0.006") from None
    return lo, hi


def compare_command(
    sources: list[Path] = typer.Argument(..., help="Run folders (result.nc), video run folders "
                                         "(kymograph.nc) or kymograph-schema .nc files."),
    out: Path = typer.Option(..., "-o", "--out", help="Output folder (created; refused if it holds files, "
                             "unless --overwrite)."),
    labels: str = typer.Option(None, "--labels", help="One label per source, comma-separated "
                               "(default: the folder names)."),
    align: str = typer.Option("contact", "--align", help="Time origin: contact (first frame with contact), "
                              "sliding (the sliding_start_time attribute) or none."),
    x_range: str = typer.Option(None, "--x-range", help="x window X0:X1 (m, sample frame; default: the "
                                "sources' overlap)."),
    duration: float = typer.Option(None, "--duration", help="Time window from the origin (s; default: the "
                                   "sources' overlap)."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace an output folder detachwave wrote."),
    figure_format: str = format_option(),
) -> None:
    """Kymographs of simulations and recordings side by side, the same analysis on each."""
    import json

    from rich.console import Console
    from rich.table import Table

    from detachwave.analysis.compare import check_window, common_window, compare, table
    from detachwave.outdir import output_folder
    from detachwave.plot.compare import compare_figure
    from detachwave.plot.save import save_figure
    figure_format = check_format(figure_format)
    names = [s.strip() for s in labels.split(",")] if labels else None
    window = _parse_range(x_range)
    check_window(window, duration)          # before any source is analysed (compare checks the rest first)
    found = compare(sources, names, align)
    x_window, t_window = common_window(found, window, duration)
    rows = table(found)
    with output_folder(out, overwrite=overwrite, command="compare") as folder:
        figure = save_figure(compare_figure(found, x_window, t_window), folder / "compare", figure_format)
        rows.to_csv(folder / "compare.csv", index=False)
        record = {"align": align, "x_window_m": list(x_window), "time_window_s": list(t_window),
                  "sources": json.loads(rows.to_json(orient="records"))}
        (folder / "compare.json").write_text(json.dumps(record, indent=2) + "\n")
    console = Console()
    if not console.is_terminal:
        console = Console(width=120)
    view = Table(title=f"forward fronts (time from the {align} origin)", pad_edge=False)
    for name in ("source", "kind", "V (m/s)", "forward", "rebound", "median (m/s)", "/c_R", "crossings (Hz)"):
        view.add_column(name, justify="left" if name in ("source", "kind") else "right")
    for r in rows.itertuples():
        freq = "-" if r.crossing_frequency_Hz != r.crossing_frequency_Hz else \
            f"{r.crossing_frequency_Hz:.4g} +- {r.crossing_frequency_se_Hz:.2g}"
        view.add_row(r.label, r.kind, f"{r.sliding_velocity_m_s:.3g}", str(r.forward_fronts), str(r.rebound_fronts),
                     f"{r.forward_median_speed_m_s:.3g}", f"{r.forward_median_over_c_R:.2f}", freq)
    console.print(view)
    console.print(f"wrote {figure.name}, compare.csv, compare.json to {figure.parent}")


def register(app: typer.Typer) -> None:
    """Add ``analyze`` and ``compare`` to the detachwave CLI."""
    app.command("analyze")(analyze_command)
    app.command("compare")(compare_command)
