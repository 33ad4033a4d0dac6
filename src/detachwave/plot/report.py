"""The sweep report: ``detachwave report DIR`` -> DIR/report/report.md (+ report.html) with the
paper's Fig. 4 panels, per-run kymograph thumbnails, the scaling fits and the claims table.
Figures are PNG, PDF or SVG (``--format``, :func:`detachwave.plot.save.save_figure`); with PDF a
PNG copy is written as well for the report to show, and the caption names the PDF.

Figure functions take ``ax`` (a new figure when None) and return it; the data come from the
collected sweep (:func:`detachwave.sweep.collect.collect`), never from hard-coded numbers.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from detachwave.plot.save import check_format, new_figure, save_figure
from detachwave.sweep.study import SliceFits

AXIS_LABELS = {"material.youngs_modulus": ("Young's modulus $E$ (MPa)", 1e-6),
               "material.density": (r"density $\rho$ (kg/m$^3$)", 1.0)}
SPEED_LINES = (("rayleigh_wave_speed", "$c_R$", "tab:orange"),
               ("shear_wave_speed", "$c_s$", "tab:purple"),
               ("longitudinal_wave_speed", "$c_p$", "tab:brown"))
MAX_THUMBNAILS = 24


def _axes(ax, size=(6.0, 4.5)):
    if ax is None:
        ax = new_figure(size).subplots()
    return ax


def _rows(table: pd.DataFrame, result: SliceFits) -> pd.DataFrame:
    return table[table["point"].isin(result.points)].sort_values(result.x)


def _fit_line(ax, x: np.ndarray, fit, scale: float, label: str, colour: str = "k") -> None:
    if fit is None or not np.isfinite(fit.exponent):
        return
    grid = np.geomspace(x.min(), x.max(), 50)
    ax.plot(grid * scale, fit.predict(grid), "--", color=colour, lw=1.2,
            label=f"{label}: b = {fit.exponent:.3f} [{fit.ci_low:.3f}, {fit.ci_high:.3f}]")


def _finish(ax, xlabel: str, ylabel: str) -> None:
    """Log-log axes with labels and a legend; a note instead when nothing positive was drawn."""
    ys = [np.asarray(line.get_ydata(), float) for line in ax.lines]
    has_data = any(np.any(np.isfinite(y) & (y > 0)) for y in ys)
    ax.set(xlabel=xlabel, ylabel=ylabel)
    if not has_data:
        ax.text(0.5, 0.5, "no data", ha="center", va="center", transform=ax.transAxes)
        return
    ax.set(xscale="log", yscale="log")
    ax.legend(fontsize="small")


def plot_speed_scaling(table: pd.DataFrame, fronts: pd.DataFrame, result: SliceFits, ax=None):
    """Forward front speeds against E or rho (Fig. 4a/b): every front (dots), the mean per run
    (with its standard deviation), the c_R, c_s, c_p lines and the fitted power law."""
    ax = _axes(ax)
    label, scale = AXIS_LABELS[result.x]
    rows = _rows(table, result)
    x = rows[result.x].to_numpy(float)
    forward = fronts[(fronts["kind"] == "forward") & fronts["point"].isin(rows["point"])]
    each = forward.merge(rows[["point", result.x]], on="point")
    ax.plot(each[result.x] * scale, each["speed_mean"], ".", color="tab:red", alpha=0.3, ms=4,
            label=f"forward fronts ({len(each)})")
    ax.errorbar(x * scale, rows["forward_speed_mean"], yerr=rows["forward_speed_std"], fmt="o",
                color="tab:red", capsize=3, label="mean per run")
    for column, name, colour in SPEED_LINES:
        ax.plot(x * scale, rows[column], "-", color=colour, lw=1.5, label=name)
    _fit_line(ax, x, result.fits.get("forward_speed"), scale, "fit")
    _finish(ax, label, "forward front speed $v$ (m/s)")
    return ax


def plot_frequency_scaling(table: pd.DataFrame, result: SliceFits, ax=None, column="frequency"):
    """Detachment frequency at the scratch point against E (Fig. 4c), with the fitted power law."""
    ax = _axes(ax)
    label, scale = AXIS_LABELS[result.x]
    rows = _rows(table, result)
    x = rows[result.x].to_numpy(float)
    ax.errorbar(x * scale, rows[column], yerr=rows[f"{column}_uncertainty"], fmt="s",
                color="tab:blue", capsize=3, label="per run")
    _fit_line(ax, x, result.fits.get("frequency"), scale, "fit", "tab:blue")
    _finish(ax, label, "detachment frequency $f$ (Hz)")
    return ax


def plot_kymograph_thumbnail(folder, title: str, status: str, ax=None):
    """A point's kymograph: its kymograph.png, else contact(time, x) from result.nc, else its
    status (e.g. failed) as text."""
    ax = _axes(ax, (3.0, 2.4))
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title, fontsize=7)
    png, nc = folder / "kymograph.png", folder / "result.nc"
    if status == "done" and png.exists():
        from matplotlib.image import imread
        ax.imshow(imread(png))
        ax.axis("off")
    elif status == "done" and nc.exists():
        import xarray as xr
        with xr.open_dataset(nc, engine="h5netcdf") as ds:
            c = ds["contact"].transpose("time", "x")
            ax.imshow(c.values, origin="lower", aspect="auto", cmap="gray", interpolation="none")
    else:
        ax.text(0.5, 0.5, status, ha="center", va="center", transform=ax.transAxes, color="tab:red")
    return ax


def thumbnails_figure(table: pd.DataFrame, out_dir, max_points: int = MAX_THUMBNAILS):
    """A grid of :func:`plot_kymograph_thumbnail`, one per point (the first ``max_points``)."""
    from detachwave.sweep import store

    rows = table.head(max_points)
    ncol = min(4, max(1, len(rows)))
    nrow = int(np.ceil(len(rows) / ncol))
    fig = new_figure((3.2 * ncol, 2.6 * nrow))
    axes = fig.subplots(nrow, ncol, squeeze=False)
    for ax in axes.flat[len(rows):]:
        ax.axis("off")
    for ax, row in zip(axes.flat, rows.itertuples()):
        text = row.status if row.status != "failed" else f"failed: {row.error_type}"
        plot_kymograph_thumbnail(store.point_dir(out_dir, row.point), row.point, text, ax=ax)
    return fig


ASSUMED = ("contact.static_friction", "contact.kinetic_friction", "contact.friction_decay",
           "contact.enforcement", "material.bulk_to_shear_ratio", "material.poisson_ratio",
           "material.d1", "material.youngs_modulus", "material.density", "geometry.kind",
           "geometry.radius", "geometry.element_size_contact", "geometry.element_size_far",
           "loading.indentation_depth", "loading.sliding_velocity", "loading.sliding_time",
           "solver.safety_factor", "solver.bulk_viscosity_linear",
           "solver.bulk_viscosity_quadratic", "output.frame_interval")
POINT_COLUMNS = ("point", "status", "n_forward", "forward_speed_median", "rayleigh_wave_speed",
                 "longitudinal_wave_speed", "frequency", "contact_length_mean",
                 "tangential_force_mean", "run_time", "error_type")


def _values(column: pd.Series) -> str:
    from detachwave.sweep.document import cell

    unique = column.dropna().unique()
    if len(unique) == 0:
        return "-"
    if len(unique) == 1:
        return cell(unique[0])
    if pd.api.types.is_numeric_dtype(column):
        return f"{cell(float(np.min(unique)))} to {cell(float(np.max(unique)))} ({len(unique)} values)"
    return ", ".join(map(str, unique))


def assumed_parameters(table: pd.DataFrame) -> pd.DataFrame:
    """The parameters the paper leaves open (friction, compressibility, mesh, loading), as run."""
    rows = [{"parameter": k, "value": _values(table[k])} for k in ASSUMED
            if k in table and table[k].notna().any()]
    return pd.DataFrame(rows)


def _save(fig, stem, fmt: str = "png") -> tuple[str, str]:
    """Write ``fig`` as ``fmt`` (and as PNG too for PDF); (name to show, caption suffix)."""
    path = save_figure(fig, stem, fmt, dpi=110, close=False)
    suffix = ""
    if fmt == "pdf":
        shown = save_figure(fig, stem, "png", dpi=110, close=False)
        suffix = f" (vector copy: {path.name})"
        path = shown
    return path.name, suffix


def _figures(table, fronts, fits, folder, fmt: str = "png") -> list[tuple[str, str]]:
    """(file name, caption) of every figure the sweep allows, drawn into ``folder``."""
    from detachwave.sweep.study import best_slice

    out = []
    panels = (("fig4a_speed_vs_E", "material.youngs_modulus", "speed",
               "Fig. 4a: forward front speed against E, with c_R, c_s, c_p"),
              ("fig4b_speed_vs_rho", "material.density", "speed",
               "Fig. 4b: forward front speed against density, with the fitted slope"),
              ("fig4c_frequency_vs_E", "material.youngs_modulus", "frequency",
               "Fig. 4c: detachment frequency at the scratch point against E"))
    for name, x, what, caption in panels:
        result = best_slice(fits, x)
        if result is None:
            continue
        fig = new_figure((6.0, 4.5))
        ax = fig.subplots()
        if what == "speed":
            plot_speed_scaling(table, fronts, result, ax=ax)
        else:
            plot_frequency_scaling(table, result, ax=ax)
        shown, suffix = _save(fig, folder / name, fmt)
        out.append((shown, caption + suffix))
    shown, suffix = _save(thumbnails_figure(table, folder.parent), folder / "kymographs", fmt)
    out.append((shown, "kymographs of the points (contact: white)" + suffix))
    return out


def _status_line(table: pd.DataFrame, meta: dict) -> str:
    counts = table["status"].value_counts().to_dict()
    run_time = table["run_time"].astype(float).sum()
    axes = ", ".join(f"{k} = {v}" for k, v in meta.get("axes", {}).items()) or "none"
    return (f"Sweep file `{meta.get('source', '?')}` (base `{meta.get('base', '?')}`, mode "
            f"`{meta.get('mode', '?')}`, {meta.get('replicates', 1)} replicate(s)); axes: {axes}. "
            f"{len(table)} points: " + ", ".join(f"{n} {k}" for k, n in counts.items())
            + f". Worker time {run_time:.0f} s in all.")


def report_blocks(out_dir, table, fronts, fits, claims, meta, fmt: str = "png") -> list:
    """The report as document blocks (:mod:`detachwave.sweep.document`), figures drawn."""
    from detachwave.sweep.claims import claims_table
    from detachwave.sweep.document import Block
    from detachwave.sweep.study import fits_table

    folder = out_dir / "report"
    blocks = [Block("heading", f"detachwave sweep report: {out_dir.name}", 1),
              Block("text", _status_line(table, meta)),
              Block("heading", "The paper's claims (docs/paper.md)"),
              Block("text", "Verdicts are computed from this sweep's data with the thresholds "
                    "of detachwave.sweep.claims; 'not tested' means the sweep has no data for it."),
              Block("table", claims_table(claims)),
              Block("heading", "Assumed parameters (not stated in the paper)"),
              Block("table", assumed_parameters(table)),
              Block("heading", "Scaling fits y = A x^b")]
    ft = fits_table(fits)
    blocks.append(Block("table", ft[["x", "slice", "quantity", "exponent", "ci_low", "ci_high",
                                     "prefactor", "n_groups", "n_samples", "method"]])
                  if len(ft) else Block("text", "No axis of this sweep is E or rho with two or "
                                        "more completed values: no fits."))
    blocks.append(Block("heading", "Figures"))
    for name, caption in _figures(table, fronts, fits, folder, fmt):
        blocks += [Block("text", caption), Block("image", name, alt=caption)]
    columns = [c for c in POINT_COLUMNS if c in table] + [k for k in meta.get("axes", {}) if k in table]
    blocks += [Block("heading", "Points"), Block("table", table[columns])]
    return blocks


def write_report(directory, html: bool = False, figure_format: str = "png"):
    """Collect the sweep in ``directory`` and write ``directory/report/report.md`` (and
    report.html with ``html``) with its figures as ``figure_format`` (png, pdf or svg); returns
    the Markdown path."""
    import json
    from pathlib import Path

    from detachwave.sweep import store
    from detachwave.sweep.claims import check_claims
    from detachwave.sweep.collect import collect
    from detachwave.sweep.document import to_html, to_markdown
    from detachwave.sweep.study import sweep_fits

    fmt = check_format(figure_format)
    out_dir = Path(directory)
    table = collect(out_dir)
    fronts = pd.read_csv(out_dir / "fronts.csv")
    meta = store.read_json(out_dir / "sweep.json") or {}
    fits = sweep_fits(table, fronts, list(meta.get("axes", {})), meta.get("mode", "product"))
    claims = check_claims(table, fronts, fits)
    folder = out_dir / "report"
    folder.mkdir(exist_ok=True)
    blocks = report_blocks(out_dir, table, fronts, fits, claims, meta, fmt)
    (folder / "report.md").write_text(to_markdown(blocks))
    if html:
        (folder / "report.html").write_text(to_html(blocks, f"detachwave sweep {out_dir.name}"))
    (folder / "claims.json").write_text(json.dumps([c.__dict__ for c in claims], indent=2) + "\n")
    return folder / "report.md"
