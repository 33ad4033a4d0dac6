"""Pieces of one front separated by a short loss of its edge are reported as one front."""
import numpy as np
import pytest
import xarray as xr

from detachwave.analysis import analyze


def _kymograph(blackout):
    dt, dx, v = 1e-6, 1e-4, -20.0                       # 1 us frames, 0.1 mm samples, front at -20 m/s
    t = np.arange(600) * dt
    x = np.arange(-6e-3, 6e-3 + dx / 2, dx)
    front = 5e-3 + v * t                                  # detachment runs from +5 mm to -7 mm
    contact = (x[None, :] < front[:, None]).astype(float)  # detached behind the front (x > front)
    contact[:, x > 5.5e-3] = 0.0                         # outside the contact
    contact[blackout] = np.where(x > 5.5e-3, 0.0, 1.0)   # the edge vanishes for a few frames
    ds = xr.Dataset({"contact": (("time", "x"), contact, {"units": "1", "long_name": "contact"})},
                    coords={"time": ("time", t, {"units": "s"}), "x": ("x", x, {"units": "m"})},
                    attrs=dict(sliding_velocity=3.0, rayleigh_wave_speed=17.14, shear_wave_speed=18.0,
                               longitudinal_wave_speed=83.16))
    return ds, abs(v)


@pytest.mark.parametrize("blackout", [slice(0, 0), slice(250, 255), slice(250, 258)])
def test_interrupted_front_is_one_front(blackout):
    ds, speed = _kymograph(blackout)
    fronts = analyze(ds).fronts
    forward = fronts[fronts.kind == "forward"]
    assert len(forward) == 1
    f = forward.iloc[0]
    assert f.speed_mean == pytest.approx(speed, rel=0.02)
    assert f.x_start - f.x_end > 9e-3                      # it spans the whole crossing


def test_two_fronts_at_different_speeds_are_not_joined():
    ds, _ = _kymograph(slice(0, 0))
    t, x = ds.time.values, ds.x.values
    second = 5e-3 - 30.0 * (t - 300e-6)                   # a faster front starting after the first left
    later = t >= 300e-6
    c = ds.contact.values.copy()
    c[later] = ((x[None, :] < second[later, None]) & (x[None, :] <= 5.5e-3)).astype(float)
    ds["contact"] = (("time", "x"), c, ds.contact.attrs)
    forward = analyze(ds).fronts.query("kind == 'forward'")
    assert len(forward) == 2
    assert sorted(forward.speed_mean.round(0)) == [20.0, 30.0]
