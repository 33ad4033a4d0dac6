"""The synthetic-video generator: a known history, and a simulation's gap field seen by TIR."""
import numpy as np
import pytest
import xarray as xr

from video_helpers import PIXEL, camera, history
from detachwave.video import synthetic as sy
from detachwave.video.pipeline import process_video
from detachwave.video.readers import open_video


def test_contact_field_is_area_weighted():
    cam = camera(shape=(80, 200))
    h = sy.ContactHistory(patch_radius=6e-3, sample_velocity=0.0, start=(0.010, 40 * PIXEL))
    field = sy.contact_field(h, cam, 0.0)
    assert field.sum() * PIXEL ** 2 == pytest.approx(np.pi * h.patch_radius ** 2, rel=0.01)
    front = sy.DetachmentFront(t_start=0.0, x_start=-6e-3, x_end=6e-3, velocity=10.0, open_time=1.0)
    band = sy.contact_field(sy.ContactHistory(6e-3, 0.0, h.start, (front,)), cam, 3.1e-4)   # lead at -2.9 mm
    row = band[40]
    lead_px = (h.start[0] - 2.9e-3) / PIXEL
    assert row[int(np.floor(lead_px)) + 2] == pytest.approx(1.0) and row[int(np.floor(lead_px)) - 2] == pytest.approx(0.0, abs=1e-12)
    assert row[int(np.round(lead_px))] == pytest.approx(0.5 + (int(np.round(lead_px)) - lead_px), abs=1e-9)


def test_camera_bit_depth_and_noise():
    cam = camera(seed=1)
    frames = sy.render_frames(history(None), cam, 3)
    assert frames.dtype == np.uint16 and frames.max() <= 4095
    dark = frames[:, :5, :5].astype(float)
    assert dark.mean() == pytest.approx(cam.background * 4095, rel=0.05)
    assert dark.std() == pytest.approx(np.sqrt(cam.background * cam.full_well) / cam.full_well * 4095, rel=0.3)


def gap_result(velocity=2.0, duration=1e-3):
    """A 2D result: a Hertz-like gap, 0 on |x| < 4 mm, quadratic outside; substrate at +velocity."""
    t = np.arange(0, duration + 1e-12, 1e-6)
    x = np.arange(-10e-3, 10e-3 + 1e-9, 1e-4)
    gap = np.where(np.abs(x) < 4e-3, 0.0, 2e-2 * (np.abs(x) - 4e-3) ** 2)
    return xr.Dataset({"gap": (("time", "x"), np.tile(gap, (t.size, 1)), {"units": "m"})},
                      coords={"time": t, "x": x}, attrs={"sliding_velocity": velocity})


def test_gap_video_follows_the_evanescent_law(tmp_path):
    rendering = sy.GapRendering(camera=sy.Camera(frame_shape=(40, 160), blur_sigma_px=0.0, full_well=0.0))
    frames = sy.gap_frames(gap_result(), rendering)
    assert frames.shape == (101, 40, 160)
    row = frames[0, 20].astype(float)
    cam = rendering.camera
    b = (row / cam.white - cam.background) / (cam.contact_level - cam.background)
    x_cam = (np.arange(160) - 80) * cam.pixel_size
    gap = np.where(np.abs(x_cam) < 4e-3, 0.0, 2e-2 * (np.abs(x_cam) - 4e-3) ** 2)
    np.testing.assert_allclose(b, np.exp(-gap / 100e-9), atol=2e-3)


def test_gap_video_through_the_pipeline(tmp_path):
    path = sy.render_gap_video(gap_result(velocity=2.0), tmp_path / "sim.cine")
    assert open_video(path).metadata.frame_rate == 100_000
    result = process_video(path, pixel_size="0.2mm")
    # in the glass (camera) frame the sample moves at minus the substrate velocity: towards -column
    assert result.summary["sample_velocity_m_s"] == pytest.approx(2.0, rel=0.01)
    x0, _, x1, _ = result.summary["centre_line"]["x0_y0_x1_y1_px"]
    assert x1 < x0


def test_gap_video_of_a_pendulum_pass_follows_the_glass_travel():
    """A pass: the sample (a 2 mm patch at x = 0 of its own frame) over glass whose travel
    s(t) = V t - a t^2 / 2 slows down. Seen from the glass, the patch centre sits where
    x_cam + s(t) - s(t_bottom) = 0: the camera centre at the arc's lowest point."""
    ds = gap_result(duration=4e-3)
    t = ds["time"].values
    gap = np.where(np.abs(ds["x"].values) < 1e-3, 0.0, 1.0)
    ds["gap"] = (("time", "x"), np.tile(gap, (t.size, 1)), {"units": "m"})
    V, a, bottom = 3.0, 400.0, 2e-3                        # m/s, m/s^2 (a 27 % slow-down), s
    ds["substrate_displacement"] = ("time", V * t - 0.5 * a * t ** 2, {"units": "m"})
    ds.attrs.update(loading_mode="pendulum", pendulum_bottom_time=bottom)
    rendering = sy.GapRendering(camera=sy.Camera(frame_shape=(16, 200), blur_sigma_px=0.0, full_well=0.0))
    frames = sy.gap_frames(ds, rendering).astype(float)
    cam = rendering.camera
    x_cam = (np.arange(200) - 100) * cam.pixel_size
    travel = lambda s: V * s - 0.5 * a * s ** 2              # noqa: E731
    for k in range(0, frames.shape[0], 50):
        row = frames[k, 8] - frames[k, 8].min()
        centre = (row * x_cam).sum() / row.sum()
        tk = k / cam.frame_rate
        # within a pixel (the camera samples the profile at pixel centres); a constant speed would
        # be off by a t^2 / 2, up to 0.8 mm = 4 pixels at the ends
        assert centre == pytest.approx(-(travel(tk) - travel(bottom)), abs=cam.pixel_size), k
    ds.attrs["loading_mode"] = "two_step"                   # a two-step run keeps V (t - t_0)
    row = sy.gap_frames(ds, rendering)[300, 8].astype(float)
    row -= row.min()
    assert (row * x_cam).sum() / row.sum() == pytest.approx(-2.0 * 300 / cam.frame_rate, abs=cam.pixel_size)
