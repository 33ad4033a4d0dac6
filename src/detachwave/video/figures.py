"""Figures of a video run; each function draws on an ``ax`` and returns it (no ``plt.show()``)."""
from __future__ import annotations

import numpy as np


def plot_kymograph(ds, ax=None, fronts=None):
    """Kymograph ``contact(time, x)`` as an image, time (ms) up, x (mm) across; fronts (a
    fronts.csv table, optional) drawn as straight lines from start to end. Returns the Axes (of a
    new figure, :func:`detachwave.plot.save.new_figure`, when ``ax`` is None)."""
    if ax is None:
        from detachwave.plot.save import new_figure
        ax = new_figure((5.0, 4.5)).subplots()
    t, x = ds["time"].values * 1e3, ds["x"].values * 1e3
    ax.pcolormesh(x, t, ds["contact"].transpose("time", "x").values, shading="nearest",
                  cmap="gray", vmin=0, vmax=1, rasterized=True)
    if fronts is not None and len(fronts):
        for row in fronts.itertuples():
            ax.plot([row.x_start * 1e3, row.x_end * 1e3], [row.t_start * 1e3, row.t_end * 1e3], lw=1.2,
                    color="tab:red" if row.kind == "forward" else "tab:cyan")
    frame = ds.attrs.get("frame", "")
    ax.set_xlabel(f"position $x$, {frame} frame (mm)")
    ax.set_ylabel("time $t$ (ms)")
    ax.set_title(f"{frame} frame, substrate $V$ = {ds.attrs.get('sliding_velocity', np.nan):.3g} m/s")
    return ax


def save_kymograph_figure(path, kymograph, kymograph_lab, fronts=None, figure_format: str = "png"):
    """kymograph.png (or .pdf, .svg: ``figure_format``; the suffix of ``path`` is replaced): the
    lab-frame and the sample-frame kymographs side by side. Returns the path written."""
    from detachwave.plot.save import new_figure
    fig = new_figure((10, 4.5))
    a, b = fig.subplots(1, 2)
    plot_kymograph(kymograph_lab, a)
    plot_kymograph(kymograph, b, fronts)
    from detachwave.plot.figures import draw_reference_slopes   # c_R, c_s, c_p from the first forward front
    anchor = draw_reference_slopes(b, kymograph, fronts)
    if b.get_legend_handles_labels()[0]:
        b.legend(fontsize="x-small", loc="upper right", handlelength=3.5, framealpha=0.8,
                 title=None if anchor.source == "first forward front" else "from the centre (no forward front)",
                 title_fontsize="x-small")
    from detachwave.plot.save import save_figure
    return save_figure(fig, path, figure_format, dpi=120)
