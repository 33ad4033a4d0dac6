"""Power-law fits on synthetic data with known exponents (claims 5 and 6 rest on these)."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from detachwave.sweep.scaling import bootstrap_power_law, fit_power_law, groups_from_table

MODULI = np.array([0.3, 1.1, 1.5, 4.8, 21.0, 28.0]) * 1e6     # Pa, Table 1


def synthetic_groups(rng, exponent=0.5, prefactor=0.016, fronts=30, runs=1, sigma=0.08,
                     run_sigma=0.0, x=MODULI):
    """Front speeds A x^b with a log-normal scatter per front (and per run)."""
    groups = []
    for xv in x:
        speeds = [prefactor * xv ** exponent
                  * np.exp(rng.normal(0, run_sigma) + rng.normal(0, sigma, fronts))
                  for _ in range(runs)]
        groups.append((xv, speeds))
    return groups


def test_exact_power_law():
    y = 3.0 * MODULI ** -0.5
    b, a = fit_power_law(MODULI, y)
    assert b == pytest.approx(-0.5, abs=1e-12) and a == pytest.approx(3.0, rel=1e-9)
    fit = bootstrap_power_law([(x, [np.array([v])]) for x, v in zip(MODULI, y)])
    assert fit.method == "exact" and fit.ci_low == fit.ci_high == pytest.approx(-0.5, abs=1e-12)


@pytest.mark.parametrize("exponent, runs", [(0.5, 1), (-0.53, 3)])
def test_exponent_recovered_within_0p01_with_interval(exponent, runs):
    rng = np.random.default_rng(7)
    fit = bootstrap_power_law(synthetic_groups(rng, exponent, runs=runs), n_boot=2000)
    assert abs(fit.exponent - exponent) < 0.01
    assert fit.covers(exponent) and fit.method == "bootstrap"
    # the width matches the scatter: sd of b = (sigma / sqrt(n fronts)) / sd(log x) / sqrt(groups)
    expected_sd = 0.08 / np.sqrt(30 * runs) / np.std(np.log(MODULI)) / np.sqrt(MODULI.size)
    assert 0.5 < (fit.ci_high - fit.ci_low) / (2 * 1.96 * expected_sd) < 2.0
    assert fit.prefactor == pytest.approx(0.016, rel=0.2) and fit.n_samples == 180 * runs


def test_interval_coverage_over_many_draws():
    rng = np.random.default_rng(11)
    trials = 120
    fits = [bootstrap_power_law(synthetic_groups(rng, fronts=15), n_boot=400, seed=i)
            for i in range(trials)]
    coverage = np.mean([f.covers(0.5) for f in fits])
    assert 0.88 <= coverage <= 1.0            # nominal 0.95 (binomial sd 0.02)
    errors = np.array([f.exponent - 0.5 for f in fits])
    assert abs(errors.mean()) < 0.003          # unbiased


def test_single_values_with_uncertainty_are_resampled():
    """A frequency per run f +- u: the interval comes from the uncertainties."""
    rng = np.random.default_rng(3)
    truth = 50.0 * MODULI ** 0.5
    u = 0.03 * truth
    groups = [(x, [np.array([f + s * rng.standard_normal()])], [s]) for x, f, s in zip(MODULI, truth, u)]
    fit = bootstrap_power_law(groups, n_boot=2000)
    assert abs(fit.exponent - 0.5) < 0.01 and fit.covers(0.5) and fit.ci_high > fit.ci_low


def test_degenerate_inputs():
    fit = bootstrap_power_law([(1e6, [np.array([10.0, 11.0])])])
    assert fit.method == "none" and np.isnan(fit.exponent)
    fit = bootstrap_power_law([(1e6, [np.array([np.nan, -1.0])]), (2e6, [np.array([12.0])])])
    assert fit.method == "none" and fit.n_groups == 1        # the non-positive group is dropped


def test_groups_from_long_table():
    table = pd.DataFrame({"E": [1.0, 1.0, 1.0, 4.0, 4.0], "point": ["a", "a", "b", "c", "c"],
                          "speed": [1.0, 1.2, 0.9, 2.0, 2.1]})
    groups = groups_from_table(table, "E", "speed", "point")
    assert [g[0] for g in groups] == [1.0, 4.0]
    assert [len(g[1]) for g in groups] == [2, 1] and list(groups[0][1][0]) == [1.0, 1.2]
    fit = bootstrap_power_law(groups, statistic="median", n_boot=200)
    assert fit.exponent == pytest.approx(np.log(2.05 / 1.0) / np.log(4.0))
