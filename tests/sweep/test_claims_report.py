"""Claims are verdicts computed from the data; the report is written from a collected sweep."""
from __future__ import annotations

import numpy as np
import pandas as pd

from detachwave.sweep import claims as cl
from detachwave.sweep.collect import result_columns
from detachwave.sweep.study import slices, sweep_fits

MODULI = np.array([0.3e6, 1.1e6, 4.8e6, 28e6])


def synthetic_sweep(speed_exponent=0.5, seed=0):
    """A collected E sweep (table + fronts) with forward speeds 1.05 c_R (E/E0)^(b - 0.5)."""
    rng = np.random.default_rng(seed)
    rows, fronts = [], []
    for n, e in enumerate(MODULI):
        mu = e * 61 / 180                      # K/mu = 20
        c_s = np.sqrt(mu / 1150.0)
        c_r, c_p = 0.9522 * c_s, c_s * np.sqrt(20 + 4 / 3)
        v = 1.05 * c_r * (e / 1.1e6) ** (speed_exponent - 0.5) * np.exp(rng.normal(0, 0.02, 20))
        pid = f"p{n}"
        row = dict.fromkeys(result_columns(), np.nan)
        row.update({"point": pid, "status": "done", "material.youngs_modulus": e,
                    "material.density": 1150.0, "loading.sliding_velocity": 3.0,
                    "loading.sliding_time": 6e-3, "rayleigh_wave_speed": c_r,
                    "shear_wave_speed": c_s, "longitudinal_wave_speed": c_p,
                    "n_fronts": 20, "n_forward": 20, "forward_speed_median": np.median(v),
                    "frequency": 300.0 * np.sqrt(e / 1.1e6), "frequency_uncertainty": 5.0,
                    "front_frequency": 300.0 * np.sqrt(e / 1.1e6), "front_frequency_uncertainty": 5.0,
                    "slip_total": 0.01, "slip_in_contact": 5e-5, "slip_fraction_in_contact": 0.005,
                    "nf_asymmetry_indentation": 1e-12, "nf_asymmetry_before_wave": 0.02,
                    "nf_peak_to_mean_before_wave": 1.2})
        rows.append(row)
        fronts += [{"point": pid, "kind": "forward", "speed_mean": s} for s in v]
    return pd.DataFrame(rows), pd.DataFrame(fronts)


def _by_number(claims):
    return {c.claim: c for c in claims}


def test_verdicts_follow_the_data():
    table, fronts = synthetic_sweep(0.5)
    fits = sweep_fits(table, fronts, ["material.youngs_modulus"])
    claims = _by_number(cl.check_claims(table, fronts, fits))
    assert set(claims) == {"1", "2", "3", "4", "5a", "5b", "6a", "6b", "7"}
    assert claims["1"].verdict == "reproduced" and "0.5%" in claims["1"].evidence
    assert claims["4"].verdict == "reproduced" and "100% of 80" in claims["4"].evidence
    assert claims["5a"].verdict == "reproduced" and "b = 0.50" in claims["5a"].evidence
    assert claims["5b"].verdict == "not tested"            # density is not an axis
    assert claims["6a"].verdict == "reproduced"
    assert claims["6b"].verdict == "reproduced"            # ~900 Hz at 10 MPa
    assert claims["3"].verdict == "not tested"              # no force events in the table
    assert claims["7"].verdict == "not reproduced" and "0.020" in claims["7"].evidence

    steep_table, steep_fronts = synthetic_sweep(0.7)
    fits = sweep_fits(steep_table, steep_fronts, ["material.youngs_modulus"])
    steep = _by_number(cl.check_claims(steep_table, steep_fronts, fits))
    assert steep["5a"].verdict == "not reproduced" and "b = 0.70" in steep["5a"].evidence
    assert steep["4"].verdict == "not reproduced"          # the stiff fronts run past c_p


def test_claim_1_needs_a_moving_point():
    table, _ = synthetic_sweep()
    table["slip_total"] = 1e-19                          # stuck throughout: nothing to test
    table["slip_fraction_in_contact"] = 1.0
    assert cl.claim_1(table).verdict == "not tested"


def test_slices_of_a_product_sweep():
    table, _ = synthetic_sweep()
    both = pd.concat([table, table.assign(point=table["point"] + "v",
                                          **{"loading.sliding_velocity": 5.0})])
    parts = slices(both, "material.youngs_modulus",
                   ["material.youngs_modulus", "loading.sliding_velocity"])
    assert [len(p) for p in parts] == [4, 4]
    assert len(slices(both, "material.youngs_modulus", ["material.youngs_modulus",
                                                        "loading.sliding_velocity"], "zip")) == 1
    assert slices(both, "material.density", ["material.youngs_modulus"]) == []


def test_figures_take_an_axes():
    import matplotlib.pyplot as plt

    from detachwave.plot.report import plot_frequency_scaling, plot_speed_scaling
    table, fronts = synthetic_sweep()
    (result,) = sweep_fits(table, fronts, ["material.youngs_modulus"])
    fig, (a, b) = plt.subplots(1, 2)
    assert plot_speed_scaling(table, fronts, result, ax=a) is a
    assert plot_frequency_scaling(table, result, ax=b) is b
    assert a.get_xscale() == "log" and len(a.get_lines()) >= 5    # fronts, c_R, c_s, c_p, fit
    plt.close(fig)
