"""Analysis of kymographs: fronts (kinds, speeds, regimes), forces and events A-D, stick-slip,
scratch-point frequency and the normal-force bias.

    import detachwave as dw
    analysis = dw.analyze(ds)            # ds: any dataset in the kymograph schema
    analysis.fronts                      # the fronts.csv table
    dw.analysis.write_outputs(analysis, ds, "runs/case")   # fronts.csv, summary.json, figures

Synthetic kymographs with known truth (for tests and the video path): :mod:`.synthetic` and
:mod:`.synthetic_signals`.
"""
from __future__ import annotations

from detachwave.analysis.api import Analysis, analyze
from detachwave.analysis.fronts import FRONT_COLUMNS, FrontOptions
from detachwave.analysis.outputs import write_outputs

__all__ = ["Analysis", "analyze", "write_outputs", "FrontOptions", "FRONT_COLUMNS"]
