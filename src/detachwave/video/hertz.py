"""Contact modulus from a Hertz compression test (a rigid flat pressed on the elastomer sphere).

Hertz for a sphere of radius R under normal load F: ``a = (3 F R / (4 E*))^(1/3)``, so
``a^3 = k F`` with ``k = 3 R / (4 E*)``. The fit is nonlinear least squares of the measured radii
(the quantity with the measurement error) on ``a(F) = (k F)^(1/3)``, started from the linear
least-squares slope of ``a^3`` on ``F`` through the origin; the standard error of E* comes from
the fit's covariance (``scipy.optimize.curve_fit``), and ``E = E* (1 - nu^2)`` for a given nu.

Table (CSV, one row per load step); the column names carry their units:

* load: ``normal_force_N`` (or ``normal_force_mN``, ``normal_force_kN``);
* size: ``contact_radius_m`` (``_mm``, ``_um``), or ``contact_diameter_m`` (``_mm``, ``_um``), or
  ``contact_area_m2`` (``_mm2``, ``_um2``; ``a = sqrt(A / pi)``).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import pandas as pd
from scipy.optimize import curve_fit

from detachwave.errors import UserInputError

FORCE_COLUMNS = {"normal_force_N": 1.0, "normal_force_mN": 1e-3, "normal_force_kN": 1e3}
RADIUS_COLUMNS = {"contact_radius_m": 1.0, "contact_radius_mm": 1e-3, "contact_radius_um": 1e-6,
                  "contact_diameter_m": 0.5, "contact_diameter_mm": 0.5e-3, "contact_diameter_um": 0.5e-6}
AREA_COLUMNS = {"contact_area_m2": 1.0, "contact_area_mm2": 1e-6, "contact_area_um2": 1e-12}


@dataclass(frozen=True)
class HertzFit:
    """Result of :func:`fit_hertz` (SI units).

    contact_modulus, contact_modulus_stderr : E* and its standard error (Pa);
    youngs_modulus, youngs_modulus_stderr : E = E* (1 - nu^2) (Pa) when nu is given, else None;
    radius : sphere radius R (m); n_points; rms_residual : of the radii (m); method.
    """

    contact_modulus: float
    contact_modulus_stderr: float
    youngs_modulus: float | None
    youngs_modulus_stderr: float | None
    poisson_ratio: float | None
    radius: float
    n_points: int
    rms_residual: float
    method: str = "nonlinear least squares of a = (3 F R / (4 E*))^(1/3)"

    def as_dict(self) -> dict:
        return asdict(self)


def fit_hertz(force: np.ndarray, contact_radius: np.ndarray, radius: float,
              poisson_ratio: float | None = None) -> HertzFit:
    """Fit E* (Pa) from loads ``force`` (N, shape (n,)) and contact radii (m, shape (n,)) of a sphere
    of radius ``radius`` (m); E too when ``poisson_ratio`` is given."""
    F, a = np.asarray(force, float), np.asarray(contact_radius, float)
    good = np.isfinite(F) & np.isfinite(a) & (F > 0) & (a > 0)
    if good.sum() < 3:
        raise UserInputError(f"the Hertz fit needs at least 3 rows with positive load and contact size; "
                             f"the table has {int(good.sum())}")
    if not radius or radius <= 0:
        raise UserInputError(f"--radius {radius}: give the sphere's radius in m (e.g. --radius 0.02)")
    if poisson_ratio is not None and not -1 < poisson_ratio <= 0.5:
        raise UserInputError(f"--poisson-ratio {poisson_ratio}: must lie in (-1, 0.5]")
    F, a = F[good], a[good]
    k0 = float(np.sum(F * a ** 3) / np.sum(F * F))           # a^3 = k F through the origin
    model = lambda f, k: np.cbrt(k * f)                       # noqa: E731
    (k,), cov = curve_fit(model, F, a, p0=[k0])
    k_err = float(np.sqrt(cov[0, 0])) if np.isfinite(cov[0, 0]) else np.nan
    e_star = 3.0 * radius / (4.0 * k)
    e_err = e_star * k_err / k
    rms = float(np.sqrt(np.mean((a - model(F, k)) ** 2)))
    factor = None if poisson_ratio is None else 1.0 - poisson_ratio ** 2
    return HertzFit(e_star, e_err, None if factor is None else e_star * factor,
                    None if factor is None else e_err * factor, poisson_ratio, float(radius), int(F.size), rms)


def _pick(table: pd.DataFrame, options: dict, what: str) -> tuple[str, float] | None:
    found = [c for c in options if c in table.columns]
    if len(found) > 1:
        raise UserInputError(f"the table has several {what} columns ({', '.join(found)}); keep one")
    return (found[0], options[found[0]]) if found else None


def read_hertz_table(path) -> tuple[np.ndarray, np.ndarray]:
    """(load N, contact radius m), shapes (n,), from a CSV with the columns named in the module docstring."""
    try:
        table = pd.read_csv(path)
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as err:
        raise UserInputError(f"cannot read the Hertz table {str(path)!r} as CSV ({err})") from None
    force = _pick(table, FORCE_COLUMNS, "load")
    size = _pick(table, RADIUS_COLUMNS, "radius") or _pick(table, AREA_COLUMNS, "area")
    if force is None or size is None:
        raise UserInputError(
            f"{str(path)!r} needs a load column ({', '.join(FORCE_COLUMNS)}) and a contact-size column "
            f"({', '.join(list(RADIUS_COLUMNS) + list(AREA_COLUMNS))}); it has {', '.join(table.columns)}")
    F = pd.to_numeric(table[force[0]], errors="coerce").to_numpy(float) * force[1]
    s = pd.to_numeric(table[size[0]], errors="coerce").to_numpy(float) * size[1]
    a = np.sqrt(s / np.pi) if size[0] in AREA_COLUMNS else s
    return F, a
