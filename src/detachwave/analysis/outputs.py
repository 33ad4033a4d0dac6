"""Writing an analysis to disk: fronts.csv, summary.json and the figures (png, pdf or svg).

Figures whose data are absent are skipped. Existing analysis files are not overwritten unless
``overwrite=True`` (the CLI's ``--overwrite``); the result file itself is never touched.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import xarray as xr

from detachwave.errors import UserInputError


def _figure_jobs(analysis, ds: xr.Dataset) -> dict:
    """``{file name without suffix: function(fig)}`` of the figures the data allow."""
    from detachwave.plot import figures as fg
    jobs = {"kymograph": lambda fig: fg.plot_kymograph(ds, analysis, ax=fig.subplots())}
    if len(analysis.fronts):
        jobs["front_speeds"] = lambda fig: fg.plot_front_speeds(analysis, ax=fig.subplots())
    if "tangential_force" in ds or "normal_force" in ds:
        jobs["forces"] = lambda fig: fg.plot_forces(ds, analysis.events, ax=fig.subplots())
    if "tracked_ux" in ds and "tracked_uy" in ds:
        jobs["stick_slip"] = lambda fig: fg.plot_stick_slip(ds, ax=fig.subplots())
    if "node_normal_force" in ds and "node_x0" in ds and "snapshot" in ds["node_normal_force"].dims:
        names = [str(s) for s in ds["node_normal_force"]["snapshot"].values]

        def normal(fig):
            for ax, name in zip(np.atleast_1d(fig.subplots(1, len(names), sharey=True)), names):
                fg.plot_normal_force(ds, name, ax=ax)
        jobs["normal_force"] = normal
    if analysis.frequency is not None:
        def frequency(fig):
            from detachwave.analysis.kymograph import scratch_signal
            fg.plot_frequency(fig, analysis.frequency, scratch_signal(ds))
        jobs["frequency"] = frequency
    return jobs


FIGURE_SIZES = {"normal_force": (9.0, 4.0), "frequency": (7.0, 8.0)}


def write_outputs(analysis, ds: xr.Dataset, out_dir, *, overwrite: bool = False,
                  figure_format: str = "png", skip_figures: tuple[str, ...] = ()) -> list[Path]:
    """Write fronts.csv, summary.json and the figures (``figure_format`` png, pdf or svg) into
    ``out_dir`` (created if needed), except the figures named in ``skip_figures`` (names without
    suffix, e.g. ``"kymograph"``: a caller that writes a figure of that name itself).

    Returns the paths written. Raises :class:`UserInputError` if any of them exists and
    ``overwrite`` is False, or for an unknown ``figure_format``.
    """
    from detachwave.plot.save import figure_path, new_figure, save_figure

    out = Path(out_dir)
    jobs = {name: draw for name, draw in _figure_jobs(analysis, ds).items() if name not in skip_figures}
    paths = [out / "fronts.csv", out / "summary.json"] + [figure_path(out / name, figure_format)
                                                          for name in jobs]
    existing = [p.name for p in paths if p.exists()]
    if existing and not overwrite:
        raise UserInputError(
            f"{out}: analysis outputs already exist ({', '.join(existing)}); they would be "
            "overwritten. Pass --overwrite (overwrite=True) to replace them, or choose another "
            "folder with -o DIR.")
    out.mkdir(parents=True, exist_ok=True)
    analysis.fronts.to_csv(paths[0], index=False, float_format="%.10g")
    paths[1].write_text(json.dumps(analysis.summary(), indent=2, allow_nan=False) + "\n")
    for name, draw in jobs.items():
        fig = new_figure(FIGURE_SIZES.get(name, (7.0, 5.0)))
        draw(fig)
        save_figure(fig, out / name, figure_format)
    return paths
