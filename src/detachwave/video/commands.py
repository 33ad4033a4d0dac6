"""``detachwave video`` and ``detachwave hertz``: registered on the main app by :func:`register`."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer

from detachwave.plot.save import check_format, format_option

PROGRESS_MIN_FRAMES = 300


def _progress_bar(n_frames: int):
    """A rich progress bar and its callback for :func:`process_video` (None for short files)."""
    if n_frames < PROGRESS_MIN_FRAMES:
        return None, None
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn
    bar = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                   transient=True)
    tasks = {}

    def update(stage: str, done: int, total: int) -> None:
        if stage not in tasks:
            tasks[stage] = bar.add_task(stage, total=total)
        if done % 25 == 0 or done == total:
            bar.update(tasks[stage], completed=done)
    return bar, update


def video(
    file: Path = typer.Argument(..., help="Video: .cine, TIFF stack, AVI/MP4, or a folder of PNG/TIFF images."),
    out: Path = typer.Option(..., "-o", "--out", help="Run folder to write."),
    fps: Optional[str] = typer.Option(None, help="Recording frame rate, e.g. 100000, 100kHz (when the file lacks it)."),
    pixel_size: Optional[str] = typer.Option(None, help="Object-plane pixel size with a unit, e.g. 0.2mm, 200um."),
    line: Optional[str] = typer.Option(None, help="Centre line x0,y0,x1,y1 in pixels (x column, y row); default auto."),
    youngs_modulus: Optional[float] = typer.Option(None, help="E (Pa), for the wave speeds."),
    poisson_ratio: Optional[float] = typer.Option(None, help="nu (or give --bulk-to-shear-ratio; default K/mu = 20)."),
    bulk_to_shear_ratio: Optional[float] = typer.Option(None, help="K/mu."),
    density: Optional[float] = typer.Option(None, help="rho (kg/m^3)."),
    frames: Optional[str] = typer.Option(None, help="Frame range START:STOP (0-based)."),
    background: Optional[str] = typer.Option(None, help="Background frame N, or START:STOP (median), before contact."),
    threshold: Optional[float] = typer.Option(None, help="Contact threshold on the normalised brightness 0..1 (default Otsu)."),
    band_width: int = typer.Option(3, help="Pixels averaged across the centre line."),
    overwrite: bool = typer.Option(False, help="Replace the run folder of an earlier run (never one detachwave did not write)."),
    figure_format: str = format_option(),
) -> None:
    """Measure the detachment fronts of a TIR video: kymographs, fronts.csv, patch track, summary."""
    from detachwave.outdir import output_folder
    from detachwave.video import output
    from detachwave.video.pipeline import process_video
    from detachwave.video.readers import open_video
    figure_format = check_format(figure_format)
    with output_folder(out, overwrite=overwrite, command="video") as out_dir:
        with open_video(file) as reader:
            n = len(reader)
        material = dict(youngs_modulus=youngs_modulus, density=density, poisson_ratio=poisson_ratio,
                        bulk_to_shear_ratio=bulk_to_shear_ratio)
        bar, update = _progress_bar(n)
        kwargs = dict(fps=fps, pixel_size=pixel_size, line=line, frames=frames, background=background,
                      threshold=threshold, material=material, band_width=band_width, progress=update)
        if bar is None:
            result = process_video(file, **kwargs)
        else:
            with bar:
                result = process_video(file, **kwargs)
        analysis, fronts = output.find_fronts(result.kymograph)
        summary = output.write_run(result, out_dir, analysis, fronts, figure_format=figure_format)
    typer.echo(f"{summary['n_frames']} frames, sample velocity {summary['sample_velocity_m_s']:.4g} m/s, "
               f"{summary['n_fronts']} fronts -> {out_dir}")


def hertz(
    table: Path = typer.Argument(..., help="CSV: normal_force_N and contact_radius_m (or _mm, _um, diameter, area)."),
    radius: float = typer.Option(..., help="Sphere radius R (m), e.g. 0.02."),
    poisson_ratio: Optional[float] = typer.Option(None, help="nu, to give E = E* (1 - nu^2)."),
    json_out: Optional[Path] = typer.Option(None, "--json", help="Also write the result as JSON here."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace the --json file if it exists."),
) -> None:
    """Fit the contact modulus E* (and E) of a sphere from Hertz load / contact-size data."""
    from detachwave.video.hertz import fit_hertz, read_hertz_table
    from detachwave.errors import UserInputError
    if not table.is_file():
        raise UserInputError(f"Hertz table {str(table)!r} does not exist; check the path")
    if json_out is not None:
        _check_json_out(json_out, overwrite)
    force, a = read_hertz_table(table)
    fit = fit_hertz(force, a, radius, poisson_ratio)
    typer.echo(f"E* = {fit.contact_modulus:.6g} +/- {fit.contact_modulus_stderr:.3g} Pa "
               f"({fit.n_points} points, rms residual {fit.rms_residual:.3g} m)")
    if fit.youngs_modulus is not None:
        typer.echo(f"E  = {fit.youngs_modulus:.6g} +/- {fit.youngs_modulus_stderr:.3g} Pa (nu = {poisson_ratio})")
    if json_out is not None:
        json_out.write_text(json.dumps(fit.as_dict(), indent=2))


def _check_json_out(path: Path, overwrite: bool) -> None:
    """Refuse (UserInputError) a --json path that is a folder, whose folder is missing, or that
    exists without ``overwrite`` (an existing file is never replaced silently)."""
    from detachwave.errors import UserInputError
    if path.is_dir():
        raise UserInputError(f"--json {str(path)!r} is a folder; give the path of the JSON file to write")
    if not path.parent.is_dir():
        raise UserInputError(f"--json {str(path)!r}: its folder {str(path.parent)!r} does not exist; create it "
                             "or give another path")
    if path.exists() and not overwrite:
        raise UserInputError(f"--json {str(path)!r} already exists; pass --overwrite to replace it, or give "
                             "another path")


def register(app: typer.Typer) -> None:
    """Add ``video`` and ``hertz`` to the ``detachwave`` command line."""
    app.command("video")(video)
    app.command("hertz")(hertz)
