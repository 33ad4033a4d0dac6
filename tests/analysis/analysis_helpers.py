"""Helpers of the analysis tests (imported by name, ``from analysis_helpers import ...``: this
folder is on sys.path as it is for its test modules; fixtures live in conftest.py): the camera's
resolution and matching of detected fronts to the truth."""
from __future__ import annotations

import numpy as np

SPEEDS = (17.1, 18.0, 83.2)          # c_R, c_s, c_p (m/s) of Elite Double 16 (docs/paper.md)
CAMERA_DX, CAMERA_DT = 0.2e-3, 10e-6  # 0.2 mm per pixel, 100 kfps


def fronts_of(table, kind):
    return table[table["kind"] == kind].reset_index(drop=True)


def match(table, truth_front, dx):
    """The detected front that follows a truth front: same direction, positions within 2 dx over
    their common life, longest overlap. None if there is none."""
    best, best_overlap = None, 0.0
    for row in table.itertuples():
        t0, t1 = max(row.t_start, truth_front.t_start), min(row.t_end, truth_front.t_end)
        if t1 <= t0:
            continue
        t = np.linspace(t0, t1, 20)
        x = np.polyval(np.array(row.fit_coefficients.split(), float), t - row.t_start)
        if np.max(np.abs(x - truth_front.position(t))) < 2 * dx and t1 - t0 > best_overlap:
            best, best_overlap = row, t1 - t0
    return best


def truth_speeds(truth_front, row):
    """Truth mean, max and exit speeds over the detected front's life."""
    t = np.linspace(row.t_start, row.t_end, 257)
    v = np.abs(truth_front.velocity(t))
    return truth_front.speed_mean(row.t_start, row.t_end), v.max(), v[-1]
