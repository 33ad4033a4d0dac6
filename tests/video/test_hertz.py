"""Hertz fit of E* from load and contact size, the table formats and the CLI."""
import numpy as np
import pandas as pd
import pytest

from detachwave.errors import UserInputError
from detachwave.video.hertz import fit_hertz, read_hertz_table

R, E, NU = 0.02, 1.1e6, 0.5
E_STAR = E / (1 - NU ** 2)


def hertz_radius(force):
    return np.cbrt(3 * force * R / (4 * E_STAR))


def test_recovers_e_star_within_1_percent_with_noise(rng):
    force = np.linspace(0.05, 2.0, 25)
    a = hertz_radius(force) * (1 + rng.normal(0, 0.01, force.size))
    fit = fit_hertz(force, a, R, poisson_ratio=NU)
    assert fit.contact_modulus == pytest.approx(E_STAR, rel=0.01)
    assert fit.youngs_modulus == pytest.approx(E, rel=0.01)
    assert 0 < fit.contact_modulus_stderr < 0.02 * E_STAR
    assert abs(fit.contact_modulus - E_STAR) < 4 * fit.contact_modulus_stderr


def test_exact_data_are_exact():
    force = np.array([0.1, 0.5, 1.0, 3.0])
    assert fit_hertz(force, hertz_radius(force), R).contact_modulus == pytest.approx(E_STAR, rel=1e-8)


def test_table_columns_with_units(tmp_path):
    force = np.array([0.1, 0.5, 1.0, 3.0])
    a = hertz_radius(force)
    pd.DataFrame({"normal_force_mN": force * 1e3, "contact_area_mm2": np.pi * a ** 2 * 1e6}).to_csv(
        tmp_path / "t.csv", index=False)
    F, got = read_hertz_table(tmp_path / "t.csv")
    np.testing.assert_allclose(F, force)
    np.testing.assert_allclose(got, a)
    pd.DataFrame({"load": force}).to_csv(tmp_path / "bad.csv", index=False)
    with pytest.raises(UserInputError, match="normal_force_N"):
        read_hertz_table(tmp_path / "bad.csv")
    with pytest.raises(UserInputError, match="at least 3"):
        fit_hertz(force[:2], a[:2], R)
