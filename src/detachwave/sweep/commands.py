"""CLI commands: ``detachwave sweep SWEEP.toml -o DIR`` and ``detachwave report DIR``."""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from detachwave.errors import UserInputError
from detachwave.plot.save import check_format, format_option


def _print_outcome(outcome) -> None:
    from rich.console import Console

    console = Console()
    console.print(f"sweep '{outcome.out_dir}': {outcome.total} points, {outcome.done} run now, "
                  f"{outcome.skipped} skipped (complete or failed before), {outcome.failed} failed")
    console.print(f"table: {outcome.out_dir / 'sweep.csv'} (and sweep.nc); "
                  f"report: detachwave report {outcome.out_dir}")
    if outcome.failed:
        console.print("[red]failed points keep FAILED.json with their error; rerun them with "
                      "--retry-failed[/]")


def _print_cost(points) -> None:
    """``--dry-run``: the cost estimate (detachwave.run.estimate) summed over the points."""
    from detachwave.run.estimate import available_memory, estimate, format_bytes, format_seconds, total

    estimates = [estimate(p.config) for p in points]
    t, avail = total(estimates), available_memory()
    too_big = sum(e.memory_bytes > avail for e in estimates)
    typer.echo(f"estimated cost: {t['element_cycles']:.3g} element-cycles, {format_seconds(t['wall_time'])} "
               f"on one core in all (divide by the workers), largest mesh {t['largest_mesh']:,} elements, "
               f"largest run {format_bytes(t['max_memory_bytes'])} of memory per worker")
    if too_big:
        typer.echo(f"{too_big} point(s) would not fit in this machine's memory ({format_bytes(avail)} "
                   "available) and would fail")


def register(app: typer.Typer) -> None:
    @app.command()
    def sweep(spec: Path = typer.Argument(..., help="Sweep file (TOML: base, mode, replicates, axes), or a packaged one by name."),
              out: Path = typer.Option(..., "-o", "--out", help="Sweep folder (created; reused to resume)."),
              scheduler: Optional[str] = typer.Option(None, "--scheduler",
                                                      help="Address of a running dask scheduler, e.g. tcp://host:8786."),
              workers: Optional[int] = typer.Option(None, "--workers",
                                                    help="Local worker processes (default: the CPUs)."),
              retry_failed: bool = typer.Option(False, "--retry-failed", help="Rerun points that failed before."),
              dry_run: bool = typer.Option(False, "--dry-run", help="Write plan.csv, print the estimated cost (summed over the points) and stop."),
              no_progress: bool = typer.Option(False, "--no-progress", help="No progress bar."),
              figure_format: str = format_option(),
              tls_ca: Optional[Path] = typer.Option(None, "--tls-ca", help="TLS: PEM of the authority that signed "
                                                    "the scheduler's certificate (tls:// schedulers)."),
              tls_cert: Optional[Path] = typer.Option(None, "--tls-cert", help="TLS: this client's certificate (PEM)."),
              tls_key: Optional[Path] = typer.Option(None, "--tls-key", help="TLS: this client's private key (PEM).")) -> None:
        """Run every point of a sweep (one run folder each) on dask; resumable; then collect."""
        from detachwave.outdir import output_folder
        from detachwave.sweep.dask_runner import prepare, run_sweep, tls_security
        from detachwave.sweep.plan import load_spec

        figure_format = check_format(figure_format)
        parsed = load_spec(spec)
        # a sweep resumes into its folder; a non-empty folder that detachwave did not write is refused
        with output_folder(out, resume=True, command="sweep"):
            if dry_run:
                points = prepare(parsed, out)
                typer.echo(f"{len(points)} points written to {out / 'plan.csv'}")
                _print_cost(points)
                return
            security = tls_security(tls_ca, tls_cert, tls_key)
            if security is not None and not scheduler:
                raise UserInputError("--tls-ca/--tls-cert/--tls-key are for --scheduler tls://HOST:PORT; "
                                     "a local cluster needs none")
            outcome = run_sweep(parsed, out, scheduler=scheduler, workers=workers,
                                retry_failed=retry_failed, progress=not no_progress,
                                figure_format=figure_format, security=security)
        _print_outcome(outcome)
        if outcome.failed:
            raise typer.Exit(1)

    @app.command()
    def report(directory: Path = typer.Argument(..., help="Sweep folder written by `detachwave sweep`."),
               html: bool = typer.Option(False, "--html", help="Also write report.html."),
               figure_format: str = format_option()) -> None:
        """Collect a sweep and write DIR/report/report.md with the Fig. 4 panels and the claims."""
        from detachwave.sweep.store import require_sweep_folder

        figure_format = check_format(figure_format)
        require_sweep_folder(directory)          # before anything is imported or created
        from detachwave.outdir import output_folder
        from detachwave.plot.report import write_report

        # DIR/report is rewritten in place if detachwave wrote it (refused otherwise)
        with output_folder(directory / "report", resume=True, parents=False, command="report"):
            path = write_report(directory, html=html, figure_format=figure_format)
        typer.echo(f"report written to {path}")
