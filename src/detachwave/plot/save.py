"""The one way detachwave writes a figure: :func:`save_figure` (PNG, PDF or SVG).

Every command that draws figures (``run``, ``demo``, ``analyze``, ``video``, ``sweep``,
``report``) takes ``--format png|pdf|svg`` (:func:`format_option`) and hands it down to the
figure writers, which all call :func:`save_figure` with a path *without* suffix. PDF and SVG are
vector output (images such as kymographs stay embedded rasters at ``dpi``); PNG is a raster at
``dpi``.

Figures are made with :func:`new_figure` (a :class:`matplotlib.figure.Figure` outside pyplot):
no backend is selected, on import or on use, so detachwave never switches the backend of the
session it runs in (a notebook's inline backend, a user's GUI); ``savefig`` renders with the
canvas of the output format (Agg, PDF, SVG), and figures are drawn on an Agg canvas.
"""
from __future__ import annotations

import sys
from pathlib import Path

from detachwave.errors import UserInputError

FIGURE_FORMATS = ("png", "pdf", "svg")
DEFAULT_FORMAT = "png"
DPI = 150


def check_format(fmt: str | None) -> str:
    """The figure format in lower case (None: png); UserInputError unless png, pdf or svg."""
    value = DEFAULT_FORMAT if fmt is None else str(fmt).strip().lower().lstrip(".")
    if value not in FIGURE_FORMATS:
        raise UserInputError(f"--format {fmt!r}: unknown figure format. Allowed are "
                             f"{', '.join(FIGURE_FORMATS)} (default {DEFAULT_FORMAT}); pdf and svg "
                             "are vector output.")
    return value


def figure_path(stem, fmt: str | None = DEFAULT_FORMAT) -> Path:
    """``stem`` with the suffix of ``fmt`` (a suffix already on ``stem`` is replaced)."""
    stem = Path(stem)
    if stem.suffix.lower().lstrip(".") in FIGURE_FORMATS:
        stem = stem.with_suffix("")
    return stem.with_name(f"{stem.name}.{check_format(fmt)}")


def new_figure(figsize=(6.4, 4.8), **kwargs):
    """A :class:`matplotlib.figure.Figure` of ``figsize`` (inches) on an Agg canvas, constrained
    layout unless ``layout`` is given, not registered with pyplot: nothing global changes and it
    needs no closing. Keyword arguments go to ``Figure``."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    kwargs.setdefault("layout", "constrained")
    fig = Figure(figsize=figsize, **kwargs)
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig, stem, fmt: str | None = DEFAULT_FORMAT, *, dpi: int = DPI,
                close: bool = True) -> Path:
    """Write ``fig`` to ``stem`` + ``.png``/``.pdf``/``.svg`` and return that path.

    No ``bbox_inches="tight"``: figures are laid out with ``layout="constrained"``, so what is
    saved is the figure as laid out. A figure of pyplot's (a user's ``plt.figure()``) is closed
    afterwards unless ``close=False``; figures of :func:`new_figure` need no closing, and pyplot
    is not imported for them.
    """
    path = figure_path(stem, fmt)
    fig.savefig(path, format=path.suffix[1:], dpi=dpi)
    pyplot = sys.modules.get("matplotlib.pyplot")
    if close and pyplot is not None:
        pyplot.close(fig)
    return path


def format_option():
    """The ``--format`` option of the figure-writing commands (a fresh typer.Option)."""
    import typer
    return typer.Option(DEFAULT_FORMAT, "--format",
                        help="Figure format: png, pdf or svg (pdf and svg are vector output).")
