"""A raw kymograph PNG for runs analysed without the analysis package."""
from __future__ import annotations

from pathlib import Path


def kymograph_png(ds, path: Path) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 7))
    ax.pcolormesh(ds.x * 1e3, ds.time * 1e3, ds.contact, shading="auto", cmap="gray", vmin=0, vmax=1)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("time (ms)")
    ax.set_title("contact (white) along the lower surface")
    fig.savefig(path, dpi=100, bbox_inches="tight")
    plt.close(fig)
    return path
