"""Synthetic TIR videos with known truth through every reader and the whole pipeline."""
import numpy as np
import pytest
import xarray as xr

from video_helpers import PIXEL, RATE, camera, frames_for, history
from detachwave.video import synthetic as sy
from detachwave.video.pipeline import process_video
from detachwave.video.writers import WRITERS

import detachwave.analysis as analysis  # noqa: E402
FRONT_SPEED = 17.1                  # m/s, c_R of E = 1.1 MPa: 0.86 px per frame
NEEDS_FLAGS = {"avi", "mp4", "png-folder", "tiff-folder"}


def _run(tmp_path, kind, front_speed, sample_velocity=3.0, seed=0):
    path = tmp_path / (f"video.{kind.split('-')[0]}" if "folder" not in kind else "frames")
    path = sy.render_video(path, history(front_speed, sample_velocity), camera(seed),
                           frames_for(front_speed), kind)
    flags = {"fps": RATE} if kind in NEEDS_FLAGS else {}
    result = process_video(path, pixel_size="0.2mm", **flags)
    return result, analysis.analyze(result.kymograph).fronts


def _forward(fronts):
    return fronts[fronts["kind"] == "forward"]


@pytest.mark.parametrize("kind", sorted(WRITERS))
def test_every_reader_recovers_front_and_sample_speeds(tmp_path, kind):
    result, fronts = _run(tmp_path, kind, FRONT_SPEED)
    assert result.summary["sample_velocity_m_s"] == pytest.approx(3.0, rel=0.01)
    forward = _forward(fronts)
    assert len(forward) == 1, fronts
    assert forward["speed_mean"].iloc[0] == pytest.approx(FRONT_SPEED, rel=0.02)


@pytest.mark.parametrize("front_speed", [8.95, 17.1, 35.8, 86.5])   # 0.45 to 4.3 px per frame
@pytest.mark.parametrize("sample_velocity", [1.0, 8.0])             # 10 to 80 um per frame
def test_front_speeds_at_camera_resolution(tmp_path, front_speed, sample_velocity):
    result, fronts = _run(tmp_path, "cine-p12", front_speed, sample_velocity, seed=3)
    assert result.summary["sample_velocity_m_s"] == pytest.approx(sample_velocity, rel=0.01)
    forward = _forward(fronts)
    assert len(forward) == 1, fronts
    assert forward["speed_mean"].iloc[0] == pytest.approx(front_speed, rel=0.02)


def test_steady_contact_has_no_fronts(tmp_path):
    result, fronts = _run(tmp_path, "cine-u16", None, 4.0)
    assert len(fronts) == 0
    assert result.summary["sample_velocity_m_s"] == pytest.approx(4.0, rel=0.01)


def test_kymograph_schema(tmp_path):
    result, _ = _run(tmp_path, "tiff-ome", FRONT_SPEED)
    for ds, frame in ((result.kymograph, "sample"), (result.kymograph_lab, "lab")):
        assert ds["contact"].dims == ("time", "x") and ds.attrs["frame"] == frame
        assert float(ds["contact"].min()) >= 0 and float(ds["contact"].max()) <= 1
        for name in ("time", "x", "contact", "contact_area"):
            assert ds[name].attrs["units"] and ds[name].attrs["long_name"]
        assert ds["time"].attrs["units"] == "s" and ds["x"].attrs["units"] == "m"
        np.testing.assert_allclose(np.diff(ds["x"].values), PIXEL, rtol=1e-9)
    v = result.summary["sample_velocity_m_s"]
    assert result.kymograph.attrs["sliding_velocity"] == pytest.approx(-v)
    assert result.kymograph_lab.attrs["sliding_velocity"] == 0.0
    # the patch (radius 6 mm) is centred in the sample frame
    mean = result.kymograph["contact"].isel(time=slice(0, 10)).mean("time")
    inside = result.kymograph["x"].values[mean.values > 0.5]
    assert inside.min() == pytest.approx(-6e-3, abs=1.5 * PIXEL) and inside.max() == pytest.approx(6e-3, abs=1.5 * PIXEL)


def test_material_gives_wave_speeds_and_regimes(tmp_path):
    path = sy.render_video(tmp_path / "m.cine", history(FRONT_SPEED), camera(), frames_for(FRONT_SPEED), "cine-u16")
    result = process_video(path, pixel_size="200um", material=dict(youngs_modulus=1.1e6, density=1150.0))
    ds = result.kymograph
    assert ds.attrs["rayleigh_wave_speed"] == pytest.approx(17.1, rel=0.01)
    assert ds.attrs["shear_wave_speed"] == pytest.approx(18.0, rel=0.01)
    assert ds.attrs["longitudinal_wave_speed"] == pytest.approx(83.2, rel=0.01)
    fronts = analysis.analyze(ds).fronts
    assert set(fronts["regime"]) <= {"sub_rayleigh", "rayleigh_to_shear"}


def test_user_line_and_netcdf_round_trip(tmp_path):
    path = sy.render_video(tmp_path / "l.cine", history(None), camera(), 60, "cine-p10")
    result = process_video(path, pixel_size="0.2mm", line="0,24,199,24", band_width=1)
    assert result.summary["centre_line"]["source"] == "user"
    result.kymograph.to_netcdf(tmp_path / "k.nc", engine="h5netcdf")
    xr.testing.assert_allclose(xr.open_dataset(tmp_path / "k.nc", engine="h5netcdf").load(), result.kymograph)
