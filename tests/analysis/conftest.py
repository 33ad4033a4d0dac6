"""Fixtures of the analysis tests: scenes at the camera's resolution (the helpers are in
analysis_helpers.py)."""
from __future__ import annotations

import pytest
from analysis_helpers import CAMERA_DT, CAMERA_DX, SPEEDS

from detachwave.analysis import synthetic as syn


@pytest.fixture(scope="module")
def paper_cycles():
    """Three stick-slip cycles like Fig. 3a at camera resolution with 5 % noise."""
    scene = syn.wave_cycles(n_cycles=3, period=1.5e-3, sliding_velocity=1.0, forward_speed=15.0,
                            forward_acceleration=1.0e4, rebound_speed=40.0, delay=0.3e-3)
    ds, truth = syn.kymograph(scene, syn.frame_times(4.5e-3, CAMERA_DT), dx=CAMERA_DX,
                              speeds=SPEEDS, noise=0.05, seed=1)
    return ds, truth
