r"""Compressible Neo-Hookean solid in the Abaqus form, and the wave speeds it carries.

Strain energy per unit reference volume (J/m^3)::

    psi = C10 (Ibar1 - 3) + (1/D1) (J - 1)^2,   mu = 2 C10,   K = 2 / D1,
    Ibar1 = J^(-2/3) I1,   I1 = tr(F^T F)          (plane strain: F33 = 1, I1 = tr(C_2x2) + 1)

Kirchhoff stress (Pa)::

    tau = mu dev(bbar) + K J (J - 1) I,    bbar = J^(-2/3) F F^T

First Piola-Kirchhoff stress ``P = tau F^-T``. The pointwise functions here are the NumPy
reference (the "slow twin") of the compiled kernels in :mod:`detachwave.kernels`; they take a
single deformation gradient of shape (3, 3).

Wave speeds (m/s): ``c_s = sqrt(mu/rho)``, ``c_p = sqrt((K + 4 mu/3)/rho)`` and the Rayleigh speed
from the exact root of ``(2 - x^2)^2 = 4 sqrt(1 - x^2) sqrt(1 - k x^2)``, ``x = c_R/c_s``,
``k = (c_s/c_p)^2`` (a bracketed root, not an approximation).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq


@dataclass(frozen=True)
class WaveSpeeds:
    """Characteristic speeds of the linearised solid (m/s)."""

    shear: float
    longitudinal: float
    rayleigh: float


@dataclass(frozen=True)
class NeoHookean:
    """Material constants. Build it with :meth:`from_inputs`.

    Attributes
    ----------
    shear_modulus, bulk_modulus : float
        mu and K (Pa) of the small-strain limit.
    density : float
        Reference mass density rho (kg/m^3).
    speeds : WaveSpeeds
        c_s, c_p, c_R (m/s), computed once with the material (c_R is a root solve); everything
        downstream (the model's stable step, the kernels' c_p, the provenance) reads these.
    """

    shear_modulus: float
    bulk_modulus: float
    density: float
    speeds: WaveSpeeds = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "speeds", wave_speeds(self.shear_modulus, self.bulk_modulus, self.density))

    @classmethod
    def from_config(cls, material) -> "NeoHookean":
        """The material of a :class:`~detachwave.config.schema.Material` section (its E, rho and
        the one compressibility input given)."""
        m = material
        return cls.from_inputs(m.youngs_modulus, m.density, poisson_ratio=m.poisson_ratio,
                               bulk_to_shear_ratio=m.bulk_to_shear_ratio, d1=m.d1)

    @classmethod
    def from_inputs(cls, youngs_modulus: float, density: float, *, poisson_ratio: float | None = None,
                    bulk_to_shear_ratio: float | None = None, d1: float | None = None) -> "NeoHookean":
        """Material from E (Pa) and exactly one of nu, K/mu or D1 (1/Pa); rho in kg/m^3."""
        given = [v is not None for v in (poisson_ratio, bulk_to_shear_ratio, d1)]
        if sum(given) != 1:
            raise ValueError("give exactly one of poisson_ratio, bulk_to_shear_ratio, d1")
        E = float(youngs_modulus)
        if poisson_ratio is not None:
            nu = float(poisson_ratio)
            mu = E / (2.0 * (1.0 + nu))
            K = E / (3.0 * (1.0 - 2.0 * nu))
        elif bulk_to_shear_ratio is not None:
            r = float(bulk_to_shear_ratio)
            # E = 9 K mu / (3 K + mu) with K = r mu  ->  mu = E (3 r + 1) / (9 r)
            mu = E * (3.0 * r + 1.0) / (9.0 * r)
            K = r * mu
        else:
            K = 2.0 / float(d1)
            # E = 9 K mu / (3K + mu)  ->  mu = 3 K E / (9 K - E)
            mu = 3.0 * K * E / (9.0 * K - E)
        return cls(shear_modulus=mu, bulk_modulus=K, density=float(density))

    @property
    def youngs_modulus(self) -> float:
        """E = 9 K mu / (3 K + mu) (Pa)."""
        K, mu = self.bulk_modulus, self.shear_modulus
        return 9.0 * K * mu / (3.0 * K + mu)

    @property
    def poisson_ratio(self) -> float:
        """nu = (3K - 2mu) / (2 (3K + mu))."""
        K, mu = self.bulk_modulus, self.shear_modulus
        return (3.0 * K - 2.0 * mu) / (2.0 * (3.0 * K + mu))

    @property
    def bulk_to_shear_ratio(self) -> float:
        return self.bulk_modulus / self.shear_modulus

    @property
    def d1(self) -> float:
        """Abaqus D1 = 2 / K (1/Pa)."""
        return 2.0 / self.bulk_modulus

    @property
    def plane_strain_modulus(self) -> float:
        """E* = E / (1 - nu^2) (Pa), the contact modulus against a rigid body."""
        nu = self.poisson_ratio
        return self.youngs_modulus / (1.0 - nu * nu)

    def wave_speeds(self) -> WaveSpeeds:
        """c_s, c_p, c_R (m/s): :attr:`speeds`, computed once."""
        return self.speeds

    # --- pointwise formulas (reference implementation, F of shape (3, 3)) ---
    def strain_energy(self, F: np.ndarray) -> float:
        """psi(F) in J/m^3."""
        J = np.linalg.det(F)
        I1 = np.sum(F * F)
        return 0.5 * self.shear_modulus * (J ** (-2.0 / 3.0) * I1 - 3.0) + \
            0.5 * self.bulk_modulus * (J - 1.0) ** 2

    def kirchhoff_stress(self, F: np.ndarray) -> np.ndarray:
        """tau = mu dev(bbar) + K J (J - 1) I (Pa), shape (3, 3)."""
        J = np.linalg.det(F)
        bbar = J ** (-2.0 / 3.0) * F @ F.T
        dev = bbar - np.trace(bbar) / 3.0 * np.eye(3)
        return self.shear_modulus * dev + self.bulk_modulus * J * (J - 1.0) * np.eye(3)

    def first_piola(self, F: np.ndarray) -> np.ndarray:
        """P = tau F^-T (Pa), shape (3, 3)."""
        return self.kirchhoff_stress(F) @ np.linalg.inv(F).T


def rayleigh_ratio(bulk_to_shear_ratio: float) -> float:
    """x = c_R / c_s, the root in (0, 1) of (2 - x^2)^2 = 4 sqrt(1 - x^2) sqrt(1 - k x^2).

    ``k = (c_s/c_p)^2 = 1 / (K/mu + 4/3)``. Use ``np.inf`` for the incompressible limit.
    The trivial root x = 0 is excluded by dividing the secular function by x^2.
    """
    r = float(bulk_to_shear_ratio)
    k = 0.0 if np.isinf(r) else 1.0 / (r + 4.0 / 3.0)

    def secular(x: float) -> float:
        x2 = x * x
        return ((2.0 - x2) ** 2 - 4.0 * np.sqrt(1.0 - x2) * np.sqrt(1.0 - k * x2)) / x2

    return float(brentq(secular, 0.5, 1.0 - 1e-15, xtol=1e-15, rtol=1e-15, maxiter=500))


def wave_speeds(shear_modulus: float, bulk_modulus: float, density: float) -> WaveSpeeds:
    """c_s, c_p and c_R (m/s) for mu, K (Pa) and rho (kg/m^3)."""
    cs = float(np.sqrt(shear_modulus / density))
    cp = float(np.sqrt((bulk_modulus + 4.0 * shear_modulus / 3.0) / density))
    return WaveSpeeds(shear=cs, longitudinal=cp, rayleigh=cs * rayleigh_ratio(bulk_modulus / shear_modulus))
