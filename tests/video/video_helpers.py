"""Helpers of the video tests (imported by name, ``from video_helpers import ...``: this folder is
on sys.path as it is for its test modules; fixtures live in conftest.py): the real cine files of
../shared and small synthetic videos."""
from __future__ import annotations

from pathlib import Path

import pytest

from detachwave.video import synthetic as sy

CINE_DIR = Path(__file__).resolve().parents[3] / "shared" / "data" / "cine"
PIXEL = 2e-4                       # m, the paper's camera
RATE = 100_000.0                   # frames/s


def real_cine(name: str) -> Path:
    path = CINE_DIR / name
    if not path.is_file():
        pytest.skip(f"{path} is absent (the shared test data are not installed)")
    return path


def camera(seed: int = 0, shape=(48, 200)) -> sy.Camera:
    return sy.Camera(frame_shape=shape, pixel_size=PIXEL, frame_rate=RATE, seed=seed)


def history(front_speed: float | None, sample_velocity: float = 3.0, radius: float = 6e-3,
            t_start: float = 1.5e-4, open_time: float = 1.2e-4) -> sy.ContactHistory:
    """A patch of radius 6 mm (30 px) moving at ``sample_velocity``, crossed by one forward front."""
    fronts = () if front_speed is None else (
        sy.DetachmentFront(t_start=t_start, x_start=-radius, x_end=radius, velocity=front_speed,
                           open_time=open_time),)
    return sy.ContactHistory(patch_radius=radius, sample_velocity=sample_velocity,
                             start=(0.010, 24 * PIXEL), fronts=fronts)


def frames_for(front_speed: float | None, margin: int = 30) -> int:
    """Frames that cover the front's whole crossing of the 12 mm patch, plus a margin."""
    if front_speed is None:
        return 150
    return int((1.5e-4 + 12e-3 / front_speed + 1.2e-4) * RATE) + margin
