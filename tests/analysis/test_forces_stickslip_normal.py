"""Events A-D from the force and the fronts, the stick-slip fraction, the normal-force bias."""
import numpy as np
import pytest

from analysis_helpers import CAMERA_DT
from detachwave.analysis import analyze
from detachwave.analysis.normal_force import force_bias
from detachwave.analysis.stickslip import slip_fraction
from detachwave.analysis.synthetic_signals import (add_force_history, add_normal_force_snapshots,
                                                   add_tracked_point)


def test_events_a_to_d(paper_cycles):
    ds, truth = paper_cycles
    a = truth.of("forward")[0].t_start
    b, c = a + 0.2e-3, a + 0.4e-3                           # plateau 0.2 ms, drop 0.2 ms
    d = min(f.t_start for f in truth.of("stick") if f.t_start > c)
    cycles = [(a + k * 1.5e-3, b + k * 1.5e-3, c + k * 1.5e-3, d + k * 1.5e-3) for k in range(3)]
    events = analyze(add_force_history(ds, cycles, noise=0.01, seed=9)).events
    assert events.A == pytest.approx(a, abs=2 * CAMERA_DT)
    slack = 0.1 * (c - b) + 3 * CAMERA_DT                   # the 10 % criterion + noise
    assert events.B == pytest.approx(b, abs=slack) and events.B >= b - 3 * CAMERA_DT
    assert events.C == pytest.approx(c, abs=slack) and events.C <= c + 3 * CAMERA_DT
    assert events.D == pytest.approx(d, abs=3 * CAMERA_DT)
    assert events.plateau_force == pytest.approx(2.0, abs=0.05)
    assert events.equilibrium_force == pytest.approx(1.0, abs=0.05)


def test_events_absent_without_force(paper_cycles):
    assert analyze(paper_cycles[0]).events is None


def test_slip_fraction_by_hand():
    status = np.array([1, 1, 0, 0, 1, 2, 2])
    substrate = np.arange(7.0)
    ux = np.array([0, 1, 2, 2, 2, 3, 3.5])      # relative slip 0, 0, 1, 1, 0, 0.5
    result = slip_fraction(ux, substrate, status)
    assert result.slip_total == pytest.approx(2.5)
    assert result.slip_in_contact == pytest.approx(0.5)   # only the 2 -> 2 interval
    assert result.time_fraction == pytest.approx({"open": 2 / 7, "stick": 3 / 7, "slip": 2 / 7})


@pytest.mark.parametrize("contact_rate", [0.0, 0.1])
def test_stick_slip_of_the_tracked_point(paper_cycles, contact_rate):
    ds = add_tracked_point(paper_cycles[0], contact_slip_rate=contact_rate)
    result = analyze(ds).stick_slip
    in_contact = ds["scratch_contact"].values >= 0.5
    both = in_contact[:-1] & in_contact[1:]
    dt = np.diff(ds["time"].values)
    expected_in = contact_rate * dt[both].sum()
    expected_total = expected_in + dt[~in_contact[:-1]].sum()   # open slip rate |V| = 1 m/s
    assert result.fraction_in_contact == pytest.approx(expected_in / expected_total, abs=0.02)
    if contact_rate == 0:
        assert result.fraction_in_contact == pytest.approx(0.0, abs=1e-9)


def test_stick_slip_keeps_to_the_window(paper_cycles):
    """analyze(..., t_max=T) counts the tracked point's slip up to T only (the window a
    convergence study compares its levels over), as the hand count of the same frames does."""
    ds = add_tracked_point(paper_cycles[0], contact_slip_rate=0.1)
    time = ds["time"].values
    t0 = float(ds.attrs.get("sliding_start_time", time[0]))
    t_max = float(time[len(time) // 2])
    keep = (time >= t0) & (time <= t_max)
    by_hand = slip_fraction(ds["tracked_ux"].values[keep], ds["substrate_displacement"].values[keep],
                            np.rint(ds["tracked_status"].values[keep]).astype(int))
    windowed = analyze(ds, t_max=t_max).stick_slip
    assert windowed.slip_total == pytest.approx(by_hand.slip_total, rel=1e-12)
    assert windowed.fraction_in_contact == pytest.approx(by_hand.fraction_in_contact, rel=1e-12)
    assert windowed.slip_total < 0.9 * analyze(ds).stick_slip.slip_total


def test_normal_force_bias(paper_cycles):
    bias = analyze(add_normal_force_snapshots(paper_cycles[0], bias=0.4, spike_x=None)
                   ).normal_force_bias
    symmetric, tilted = bias["end_of_indentation"], bias["before_first_wave"]
    assert abs(symmetric["first_moment"]) < 1e-9 and symmetric["asymmetry"] < 1e-9
    assert tilted["first_moment"] == pytest.approx(0.4 / 4, rel=0.03)   # analytic: bias / 4
    spiked = force_bias(*_spiked())
    assert spiked["peak_x"] == pytest.approx(-4.5e-3, abs=1.5e-4) and spiked["peak_to_mean"] > 2


def _spiked():
    ds = add_normal_force_snapshots(paper_cycles_dataset(), spike_x=-4.5e-3, spike=10.0)
    return ds["node_x0"].values, ds["node_normal_force"].sel(snapshot="before_first_wave").values


def paper_cycles_dataset():
    import xarray as xr
    return xr.Dataset(coords={"time": [0.0]})
