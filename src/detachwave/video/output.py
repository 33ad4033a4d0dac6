"""The run folder of ``detachwave video``: kymograph.nc (+ kymograph_lab.nc), kymograph.png,
fronts.csv, patch_track.csv and summary.json."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd


FRONT_COLUMNS = ("front_id", "kind", "t_start", "t_end", "x_start", "x_end", "speed_mean", "speed_max",
                 "speed_at_exit", "ratio_to_rayleigh", "ratio_to_shear", "ratio_to_longitudinal",
                 "regime", "fit_degree", "fit_coefficients")


def find_fronts(kymograph):
    """``(analysis, fronts table)`` from :func:`detachwave.analysis.analyze` on the sample-frame
    kymograph."""
    from detachwave.analysis import analyze
    analysis = analyze(kymograph)
    return analysis, analysis.fronts


def _json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return str(value)


def write_run(result, out: Path, analysis=None, fronts: pd.DataFrame | None = None,
              figure_format: str = "png") -> dict:
    """Write the run folder of a :class:`~detachwave.video.pipeline.VideoResult` (figures as
    ``figure_format``: png, pdf or svg); returns the summary."""
    from detachwave.video.figures import save_kymograph_figure
    if analysis is not None:
        from detachwave.analysis import write_outputs
        # kymograph.png of a video folder is the lab- and sample-frame figure below; the
        # analysis's own kymograph figure (the sample frame alone) is not written, so neither
        # replaces the other
        write_outputs(analysis, result.kymograph, out, overwrite=True, figure_format=figure_format,
                      skip_figures=("kymograph",))
    from detachwave.contract import write_kymograph       # the results contract's CF attributes
    write_kymograph(result.kymograph, out / "kymograph.nc", title="detachwave kymograph of a TIR video (sample frame)")
    write_kymograph(result.kymograph_lab, out / "kymograph_lab.nc", title="detachwave kymograph of a TIR video (lab frame)")
    fronts = fronts if fronts is not None else pd.DataFrame(columns=list(FRONT_COLUMNS))
    if not (out / "fronts.csv").exists():
        fronts.to_csv(out / "fronts.csv", index=False, float_format="%.10g")
    result.track.to_csv(out / "patch_track.csv", index=False)
    save_kymograph_figure(out / "kymograph", result.kymograph, result.kymograph_lab, fronts,
                          figure_format=figure_format)
    summary = dict(result.summary, n_fronts=int(len(fronts)), analysis_available=analysis is not None)
    if len(fronts):
        summary["front_speeds_m_s"] = [float(v) for v in fronts["speed_mean"]]
    previous = out / "summary.json"
    if previous.exists():                  # the analysis wrote its own summary: keep it inside ours
        try:
            summary["analysis"] = json.loads(previous.read_text())
        except ValueError:
            pass
    previous.write_text(json.dumps(summary, indent=2, default=_json_default))
    return summary
