"""CLI commands of the solver: run, demo, config show, bench."""
from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer

from detachwave.errors import SimulationUnstable, UserInputError
from detachwave.plot.save import check_format, format_option


def _summary(ds, out_dir: Path) -> None:
    from rich.console import Console
    from rich.table import Table

    t0 = ds.attrs["sliding_start_time"]
    slide = ds.sel(time=slice(t0, None))
    fu = ds.normal_force.attrs.get("units", "N/m")
    table = Table(title=f"detachwave run: {out_dir}")
    table.add_column("quantity")
    table.add_column("value", justify="right")
    rows = [
        ("elements / steps", f"{ds.attrs['n_elements']} / {ds.attrs.get('n_steps', 0)}"),
        ("time step", f"{ds.attrs['time_step'] * 1e9:.1f} ns"),
        ("wall time", f"{ds.attrs['wall_time']:.1f} s"),
        ("c_R / c_s / c_p", f"{ds.attrs['rayleigh_wave_speed']:.2f} / {ds.attrs['shear_wave_speed']:.2f} / "
                            f"{ds.attrs['longitudinal_wave_speed']:.2f} m/s"),
        ("contact length (centre line) at end of indentation" if "contact_area" in ds else
         "contact length at end of indentation", f"{float(ds.contact_length.sel(time=t0, method='nearest')) * 1e3:.2f} mm"),
        ("normal force at end of indentation", f"{float(ds.normal_force.sel(time=t0, method='nearest')):.1f} {fu}"),
    ]
    if "contact_area" in ds:
        rows.append(("contact area at end of indentation",
                     f"{float(ds.contact_area.sel(time=t0, method='nearest')) * 1e6:.2f} mm^2"))
    if slide.sizes["time"] > 1:
        rows += [("mean normal / tangential force (sliding)",
                  f"{float(slide.normal_force.mean()):.1f} / {float(slide.tangential_force.mean()):.1f} {fu}"),
                 ("energy balance |ETOTAL| / ALLWK", f"{abs(float(ds.ETOTAL[-1])) / max(float(ds.ALLWK[-1]), 1e-30):.2%}"),
                 ("hourglass / internal energy (max)", f"{float(ds.ALLAE.max() / max(float(ds.ALLIE.max()), 1e-30)):.2%}")]
    for r in rows:
        table.add_row(*r)
    Console().print(table)


def _run(config, out: Path, overwrite: bool, resume: bool, analyze: bool = True,
         figure_format: str = "png", command: str = "run"):
    from detachwave.outdir import output_folder   # the folder rule first: refusals are instant

    figure_format = check_format(figure_format)   # before the run, not after it

    with output_folder(out, overwrite=overwrite, resume=resume, command=command,
                       hint=", or --resume to continue its run" if command == "run" else ""):
        from detachwave.run.procedure import simulate
        try:
            ds = simulate(config, out, progress=True, overwrite=overwrite, resume=resume, analyze=analyze,
                          figure_format=figure_format)
        except SimulationUnstable as err:
            typer.echo(f"error: {err}", err=True)
            raise typer.Exit(3)
    _summary(ds, out)
    _print_fronts(out)
    return ds


def _print_fronts(out: Path) -> None:
    """The fronts by kind (count, median speeds and their ratios to c_R, c_s, c_p, regimes) and
    the scratch-point frequency, from the run's summary.json."""
    import json

    from rich.console import Console
    from rich.table import Table

    path = out / "summary.json"
    if not path.exists():
        return
    summary = json.loads(path.read_text())
    table = Table(title=f"{summary.get('n_fronts', 0)} fronts (lab frame, medians)")
    for col in ("kind", "count", "speed m/s", "max m/s", "/c_R", "/c_s", "/c_p", "regimes"):
        table.add_column(col, justify="right")
    for kind, k in summary.get("fronts_by_kind", {}).items():
        med = lambda key: k[key]["median"] if isinstance(k.get(key), dict) else float("nan")  # noqa: E731
        short = {"sub_rayleigh": "<c_R", "rayleigh_to_shear": "c_R-c_s", "intersonic": "c_s-c_p",
                 "supersonic": ">c_p"}
        regimes = " ".join(f"{short.get(r, r)}:{n}" for r, n in k.get("regimes", {}).items())
        table.add_row(kind, str(k["count"]), f"{med('speed_mean'):.2f}", f"{med('speed_max'):.2f}",
                      f"{med('ratio_to_rayleigh'):.2f}", f"{med('ratio_to_shear'):.2f}",
                      f"{med('ratio_to_longitudinal'):.2f}", regimes)
    console = Console()
    console.print(table)
    freq = summary.get("frequency") or {}
    if freq.get("forward_front_frequency") is not None:
        console.print(f"forward fronts crossing x = 0: {freq['forward_front_frequency']:.4g} +- "
                      f"{freq.get('forward_front_uncertainty') or float('nan'):.2g} Hz "
                      f"({freq.get('forward_front_crossings', '?')} crossings)")
    if freq.get("mean") is not None:
        console.print(f"contact-loss events at x = 0: {freq['mean']:.4g} +- {freq.get('uncertainty') or float('nan'):.2g} Hz "
                      f"({freq.get('n_events', '?')} events; they include element-scale micro-separations)")


def _print_estimate(config) -> None:
    """``--dry-run``: the cost estimate of the config (detachwave.run.estimate) and whether it fits."""
    from detachwave.run.estimate import available_memory, estimate, format_bytes

    est = estimate(config)
    for line in est.lines():
        typer.echo(line)
    avail = available_memory()
    verdict = "fits" if est.memory_bytes <= avail else "does NOT fit (the run would be refused)"
    typer.echo(f"available memory: {format_bytes(avail)}: {verdict}")


def register(app: typer.Typer) -> None:
    config_app = typer.Typer(help="Show the configuration defaults.", no_args_is_help=True)
    app.add_typer(config_app, name="config")

    @config_app.command("show")
    def config_show() -> None:
        """Print the defaults file: every parameter with its comment and unit."""
        from detachwave.config.load import defaults_text
        typer.echo(defaults_text())

    @app.command()
    def run(config: Path = typer.Argument(..., help="TOML config file (keys: `detachwave config show`)."),
            out: Path = typer.Option(Path("run"), "-o", "--out", help="Run folder to write."),
            set_: Optional[List[str]] = typer.Option(None, "--set", help="Override: section.key=value (repeatable)."),
            overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing run folder."),
            resume: bool = typer.Option(False, "--resume", help="Continue from the run folder's last checkpoint."),
            no_analysis: bool = typer.Option(False, "--no-analysis", help="Skip the analysis at the end."),
            figure_format: str = format_option(),
            dry_run: bool = typer.Option(False, "--dry-run", help="Print the estimated mesh, steps, memory "
                                         "and wall time, and stop.")) -> None:
        """Run a simulation into a run folder (result.nc, config.toml, fronts.csv, figures)."""
        from detachwave.config.load import load_config
        figure_format = check_format(figure_format)   # before the config is read
        if dry_run:
            _print_estimate(load_config(config, set_ or ()))
            return
        _run(load_config(config, set_ or ()), out, overwrite, resume, not no_analysis, figure_format)

    @app.command()
    def demo(out: Path = typer.Option(Path("detachwave-demo"), "-o", "--out", help="Run folder to write."),
             quick: bool = typer.Option(False, "--quick", help="Coarser and shorter (CI, under 30 s)."),
             three_d: bool = typer.Option(False, "--3d", help="The 3D hemisphere instead of the 2D half-disk."),
             sound: bool = typer.Option(False, "--sound", help="Slide 50 ms on the coarse mesh and write the "
                                        "squeak: squeak.wav, its JSON and figures (detachwave sound)."),
             pendulum: bool = typer.Option(False, "--pendulum", help="A pendulum pass of the paper's setup "
                                           "(0.63 m arm, 3 m/s; configs/pendulum.toml, docs/pendulum.md)."),
             overwrite: bool = typer.Option(True, "--overwrite/--no-overwrite",
                                            help="Replace the folder of an earlier run (never one detachwave did not write)."),
             figure_format: str = format_option(),
             dry_run: bool = typer.Option(False, "--dry-run", help="Print the cost estimate and stop.")) -> None:
        """Run the paper's 2D case (no files needed), write its run folder and a kymograph figure."""
        from detachwave.config.load import load_config
        from detachwave.run.demo import demo_base
        if sound and pendulum:
            from detachwave.errors import UserInputError
            raise UserInputError("demo: give --sound or --pendulum, not both (run 'detachwave sound RESULT.nc' on "
                                 "the pendulum demo's result.nc for its sound)")
        if sound:       # the squeak: a longer slide on the coarse mesh (detachwave.sound.commands)
            from detachwave.sound.commands import sound_demo_base
            config = load_config(base=sound_demo_base(quick, three_d))
        elif pendulum:  # the pendulum pass (run/pendulum.py, configs/pendulum.toml)
            from detachwave.run.demo import pendulum_demo_base
            config = load_config(base=pendulum_demo_base(quick, three_d))
        else:
            config = load_config(base=demo_base(quick, three_d))
        if dry_run:
            _print_estimate(config)
            return
        ds = _run(config, out, overwrite, False, figure_format=figure_format, command="demo")
        from detachwave.plot.save import figure_path
        png = figure_path(out / "kymograph", figure_format)
        if not png.exists():
            from detachwave.run.quicklook import kymograph_png
            kymograph_png(ds, png, figure_format)
        typer.echo(f"kymograph: {png}")
        if pendulum:
            from detachwave.run.pendulum import describe_bottom, pass_figure
            typer.echo(f"pass: {pass_figure(ds, out / 'pendulum_pass', figure_format)}")
            typer.echo(describe_bottom(ds))
        if sound:
            from detachwave.sound.commands import demo_sound
            demo_sound(ds, out, figure_format)

    @app.command()
    def verify() -> None:
        """Run fast rungs of the verification ladder and print measured against expected."""
        from rich.console import Console
        from rich.table import Table

        from detachwave.verification import run_checks
        rows = run_checks()
        table = Table(title="detachwave verify")
        for col in ("check", "measured", "expected", "error", "tolerance", ""):
            table.add_column(col, justify="right")
        for r in rows:
            table.add_row(r["check"], f"{r['measured']:.6g}", f"{r['expected']:.6g}", f"{r['error']:.2e}",
                          f"{r['tolerance']:.0e}", "ok" if r["passed"] else "FAILED")
        Console().print(table)
        if not all(r["passed"] for r in rows):
            raise typer.Exit(1)

    @app.command()
    def bench(sizes: str = typer.Option("10000,40000,160000", help="Element counts (comma separated)."),
              steps: int = typer.Option(2000, help="Steps per timing."),
              threads: str = typer.Option("1,2", help="Thread counts (comma separated)."),
              repeats: int = typer.Option(3, help="Timings per case (median reported)."),
              as_json: bool = typer.Option(False, "--json", help="Print a JSON list instead of a table.")) -> None:
        """Time the Q4 internal force + step on block meshes: element-cycles per second."""
        from detachwave.run.bench import print_results, run_benchmark
        results = run_benchmark([int(s) for s in sizes.split(",")], steps,
                                [int(t) for t in threads.split(",")], repeats)
        print_results(results, as_json)
