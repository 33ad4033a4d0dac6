"""A raw kymograph figure (png, pdf or svg) for runs analysed without the analysis package."""
from __future__ import annotations

from pathlib import Path


def kymograph_png(ds, path: Path, figure_format: str = "png") -> Path:
    """contact(time, x) as an image into ``path`` (its suffix replaced by ``figure_format``)."""
    from detachwave.plot.save import new_figure, save_figure

    fig = new_figure((6, 7))
    ax = fig.subplots()
    ax.pcolormesh(ds.x * 1e3, ds.time * 1e3, ds.contact, shading="auto", cmap="gray", vmin=0, vmax=1)
    ax.set_xlabel("position $x$ (mm)")
    ax.set_ylabel("time $t$ (ms)")
    ax.set_title("contact (white) along the lower surface")
    return save_figure(fig, path, figure_format, dpi=100)
