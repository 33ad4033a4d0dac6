"""The figure of ``detachwave compare``: kymographs side by side on common axes.

Each panel is one source of :func:`detachwave.analysis.compare.compare`, in the common frame (the
substrate along +x, time from the source's origin): the contact fraction (0 open, black, to 1 in
contact, white: a simulation's contact status, a recording's normalised TIR brightness), the
fitted fronts by kind, and the reference slopes of c_R, c_s, c_p and the substrate's V from each
source's first forward front (where the source knows its material). x (mm) and t (ms) are the same
in every panel; one colour bar serves all.
"""
from __future__ import annotations

import textwrap

from detachwave.plot.figures import TIME_LABEL, _draw_image, _front_lines, draw_reference_slopes
from detachwave.plot.save import new_figure

PANEL_WIDTH = 3.6      # inches per panel
HEIGHT = 4.8


def compare_figure(sources, x_window, t_window, reference_speeds: bool = True):
    """A figure of the sources' kymographs over ``x_window`` (m) x ``t_window`` (s)."""
    n = len(sources)
    fig = new_figure((PANEL_WIDTH * n + 0.9, HEIGHT))
    axes = fig.subplots(1, n, sharex=True, sharey=True, squeeze=False)[0]
    image = None
    for ax, src in zip(axes, sources):
        ds = src.ds.sel(time=slice(t_window[0], t_window[1]))
        image = _draw_image(ax, ds, "contact")
        ax.set_xlim(1e3 * x_window[0], 1e3 * x_window[1])
        ax.set_ylim(1e3 * t_window[0], 1e3 * t_window[1])
        fronts = src.fronts
        inside = fronts[(fronts["t_end"] >= t_window[0]) & (fronts["t_start"] <= t_window[1])] if len(fronts) else fronts
        if len(inside):
            _front_lines(ax, inside)
        if reference_speeds:
            draw_reference_slopes(ax, ds, inside)
        row = src.row()
        speed = row["forward_median_speed_m_s"]
        ratio = row["forward_median_over_c_R"]
        summary = (f"{row['forward_fronts']} forward" + (f", median {speed:.3g} m/s" if speed == speed else "")
                   + (f" ({ratio:.2f} $c_R$)" if ratio == ratio else ""))
        title = textwrap.shorten(f"{src.label} ({src.kind})", 40, placeholder="...")
        ax.set_title(f"{title}\n$V$ = {row['sliding_velocity_m_s']:.3g} m/s; {summary}", fontsize="small")
        ax.set_xlabel("position $x$, sample frame (mm)")
    axes[0].set_ylabel(TIME_LABEL.replace("(ms)", "from the origin (ms)"))
    fig.colorbar(image, ax=list(axes), label="contact fraction $\\phi$", shrink=0.9)
    handles = {}
    for ax in axes:                                  # one legend for all panels, below them
        for handle, label in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(label, handle)
    if handles:
        fig.legend(list(handles.values()), list(handles.keys()), loc="outside lower center",
                   ncols=min(4, len(handles)), fontsize="x-small", handlelength=3.5, framealpha=0.9)
    return fig

