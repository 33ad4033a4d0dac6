r"""Mooney-Rivlin and Yeoh rubbers in the Abaqus form, their small-strain moduli and wave speeds.

Strain energy per unit reference volume (J/m^3), with the names and the invariants Abaqus uses
(Abaqus Theory Manual, "Hyperelastic material behavior": the polynomial form and its special
cases)::

    Mooney-Rivlin  psi = C10 (I1b - 3) + C01 (I2b - 3)                                + (1/D1) (J - 1)^2
    Yeoh           psi = C10 (I1b - 3) + C20 (I1b - 3)^2 + C30 (I1b - 3)^3            + (1/D1) (J - 1)^2
    Neo-Hookean    psi = C10 (I1b - 3)  (both with the other coefficients zero;      + (1/D1) (J - 1)^2
                   :class:`detachwave.material.neo_hookean.NeoHookean`, mu = 2 C10, K = 2 / D1)

    J = det F,  b = F F^T,  bbar = J^(-2/3) b,  I1b = tr bbar,  I2b = (I1b^2 - tr bbar^2) / 2

C10, C01, C20, C30 in Pa, D1 in 1/Pa (Abaqus' D2, D3 are zero here). Small-strain moduli::

    mu0 = 2 (C10 + C01)   (Yeoh: 2 C10),    K0 = 2 / D1

Stresses (Pa), with W1 = dpsi/dI1b, W2 = dpsi/dI2b::

    tau   = 2 dev[(W1 + I1b W2) bbar - W2 bbar^2] + (2/D1) J (J - 1) I     (Kirchhoff)
    sigma = tau / J   (Cauchy),     P = tau F^-T   (first Piola-Kirchhoff, = dpsi/dF)

These are the NumPy reference ("slow twin") of the compiled stress functions in
:mod:`detachwave.kernels.hyperelastic`; like :class:`NeoHookean` they take one deformation
gradient of shape (3, 3) (plane strain: F33 = 1, F13 = F23 = F31 = F32 = 0). The wave speeds are
those of the linearised solid, :func:`detachwave.material.neo_hookean.wave_speeds` of mu0, K0.

:func:`check_parameters` validates a set of coefficients (positive D1 and mu0, and Drucker
stability over a stretch range) for the config layer.

The solver runs them (``material.law`` in the config, :func:`material_from_config`; the Q4/H8
element kernels branch on the law at the stress, docs/materials.md). The Prony series
(:mod:`detachwave.kernels.viscoelastic`) runs on the Neo-Hookean law only.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from functools import cached_property
from typing import ClassVar

import numpy as np

from detachwave.errors import UserInputError
from detachwave.material.neo_hookean import NeoHookean, WaveSpeeds, wave_speeds

# law numbers of the compiled stress functions (detachwave.kernels.hyperelastic)
NEO_HOOKEAN, MOONEY_RIVLIN, YEOH = 0, 1, 2
LAW_NUMBERS = {"neo_hookean": NEO_HOOKEAN, "mooney_rivlin": MOONEY_RIVLIN, "yeoh": YEOH}
# the coefficients each law takes (the others must be zero)
LAW_COEFFICIENTS = {"neo_hookean": ("c10",), "mooney_rivlin": ("c10", "c01"), "yeoh": ("c10", "c20", "c30")}
# Abaqus checks Drucker stability for nominal strains -0.9 .. 10, i.e. stretches 0.1 .. 11
DRUCKER_STRETCH_RANGE = (0.1, 11.0)


def abaqus_invariants(F):
    """(I1b, I2b, J) of a deformation gradient F (3, 3): the deviatoric invariants of
    bbar = J^(-2/3) F F^T and J = det F (real or complex F: complex-step friendly)."""
    F = np.asarray(F)
    J = np.linalg.det(F)
    jm23 = J ** (-2.0 / 3.0)
    b = F @ F.T
    I1 = np.trace(b)
    I2 = 0.5 * (I1 * I1 - np.trace(b @ b))
    return jm23 * I1, jm23 * jm23 * I2, J


class _AbaqusRubber:
    """Shared behaviour of the polynomial rubbers: subclasses give ``c10, c01, c20, c30, d1,
    density`` (the coefficients a law does not take as properties that are 0)."""

    law: ClassVar[str]
    units: ClassVar[dict] = {"c10": "Pa", "c01": "Pa", "c20": "Pa", "c30": "Pa", "d1": "1/Pa",
                             "density": "kg/m^3"}

    # --- small-strain moduli and wave speeds ---
    @property
    def shear_modulus(self) -> float:
        """mu0 = 2 (C10 + C01) (Pa), the small-strain shear modulus."""
        return 2.0 * (self.c10 + self.c01)

    @property
    def bulk_modulus(self) -> float:
        """K0 = 2 / D1 (Pa), the small-strain bulk modulus."""
        return 2.0 / self.d1

    def small_strain(self) -> NeoHookean:
        """The Neo-Hookean solid with the same small-strain moduli (mu0, K0) and density: the
        linearisation at F = I is the same isotropic elasticity."""
        return NeoHookean(shear_modulus=self.shear_modulus, bulk_modulus=self.bulk_modulus,
                          density=self.density)

    @property
    def youngs_modulus(self) -> float:
        """E0 = 9 K0 mu0 / (3 K0 + mu0) (Pa)."""
        return self.small_strain().youngs_modulus

    @property
    def poisson_ratio(self) -> float:
        """nu0 = (3 K0 - 2 mu0) / (2 (3 K0 + mu0))."""
        return self.small_strain().poisson_ratio

    @property
    def bulk_to_shear_ratio(self) -> float:
        return self.bulk_modulus / self.shear_modulus

    @property
    def plane_strain_modulus(self) -> float:
        """E0* = E0 / (1 - nu0^2) (Pa), the small-strain contact modulus against a rigid body."""
        return self.small_strain().plane_strain_modulus

    @cached_property
    def speeds(self) -> WaveSpeeds:
        """c_s, c_p, c_R (m/s) of the linearised solid (mu0, K0, rho), computed once (c_R is a root
        solve), as :attr:`NeoHookean.speeds`."""
        return wave_speeds(self.shear_modulus, self.bulk_modulus, self.density)

    def wave_speeds(self) -> WaveSpeeds:
        """c_s, c_p, c_R (m/s) of the linearised solid (mu0, K0, rho): :attr:`speeds`."""
        return self.speeds

    # --- the compiled kernels' view ---
    def kernel_law(self) -> tuple[int, tuple[float, float, float, float, float]]:
        """(law number, (C10, C01, C20, C30, K0)) for :mod:`detachwave.kernels.hyperelastic`."""
        return LAW_NUMBERS[self.law], (float(self.c10), float(self.c01), float(self.c20), float(self.c30),
                                       float(self.bulk_modulus))

    def check(self, **kwargs) -> list[str]:
        """:func:`check_parameters` of these coefficients (keyword arguments passed on)."""
        return check_parameters(self.law, c10=self.c10, c01=self.c01, c20=self.c20, c30=self.c30,
                                d1=self.d1, density=self.density, **kwargs)

    # --- pointwise formulas (reference implementation, F of shape (3, 3)) ---
    def _w(self, I1b, I2b):
        """(psi_dev, W1, W2) at the invariants."""
        x = I1b - 3.0
        psi = self.c10 * x + self.c01 * (I2b - 3.0) + self.c20 * x * x + self.c30 * x * x * x
        W1 = self.c10 + 2.0 * self.c20 * x + 3.0 * self.c30 * x * x
        return psi, W1, self.c01

    def strain_energy(self, F) -> float:
        """psi(F) in J/m^3 (real or complex F: complex-step friendly)."""
        I1b, I2b, J = abaqus_invariants(F)
        return self._w(I1b, I2b)[0] + (J - 1.0) ** 2 / self.d1

    def kirchhoff_stress(self, F: np.ndarray) -> np.ndarray:
        """tau = 2 dev[(W1 + I1b W2) bbar - W2 bbar^2] + (2/D1) J (J - 1) I (Pa), shape (3, 3)."""
        F = np.asarray(F, dtype=float)
        J = np.linalg.det(F)
        bbar = J ** (-2.0 / 3.0) * F @ F.T
        bb = bbar @ bbar
        I1b = np.trace(bbar)
        I2b = 0.5 * (I1b * I1b - np.trace(bb))
        _, W1, W2 = self._w(I1b, I2b)
        s = 2.0 * ((W1 + I1b * W2) * bbar - W2 * bb)
        return s - np.trace(s) / 3.0 * np.eye(3) + self.bulk_modulus * J * (J - 1.0) * np.eye(3)

    def cauchy_stress(self, F: np.ndarray) -> np.ndarray:
        """sigma = tau / J (Pa), shape (3, 3)."""
        return self.kirchhoff_stress(F) / np.linalg.det(F)

    def first_piola(self, F: np.ndarray) -> np.ndarray:
        """P = tau F^-T (Pa), shape (3, 3)."""
        return self.kirchhoff_stress(F) @ np.linalg.inv(np.asarray(F, dtype=float)).T


@dataclass(frozen=True)
class MooneyRivlin(_AbaqusRubber):
    """Compressible Mooney-Rivlin solid, Abaqus form: C10, C01 (Pa), D1 (1/Pa), rho (kg/m^3)."""

    c10: float
    c01: float
    d1: float
    density: float
    law: ClassVar[str] = "mooney_rivlin"

    @property
    def c20(self) -> float:
        return 0.0

    @property
    def c30(self) -> float:
        return 0.0


@dataclass(frozen=True)
class Yeoh(_AbaqusRubber):
    """Compressible Yeoh solid (Abaqus' reduced polynomial, N = 3): C10, C20, C30 (Pa), D1 (1/Pa),
    rho (kg/m^3)."""

    c10: float
    c20: float
    c30: float
    d1: float
    density: float
    law: ClassVar[str] = "yeoh"

    @property
    def c01(self) -> float:
        return 0.0


def coefficient_form(material) -> bool:
    """True when a config [material] section gives the law by its Abaqus coefficients (any C
    non-zero, or a law other than neo_hookean), False for the Neo-Hookean law from
    ``youngs_modulus`` and one compressibility input (the default)."""
    m = material
    return m.law != "neo_hookean" or any(float(getattr(m, k)) != 0.0 for k in ("c10", "c01", "c20", "c30"))


def bulk_modulus_of(material, mu0: float) -> float:
    """K0 (Pa) of a config [material] section in the coefficient form, from its one compressibility
    input: d1 (K0 = 2 / D1), bulk_to_shear_ratio (K0 = ratio mu0) or poisson_ratio
    (K0 = 2 mu0 (1 + nu) / (3 (1 - 2 nu)))."""
    m = material
    if m.d1 is not None:
        return 2.0 / float(m.d1)
    if m.bulk_to_shear_ratio is not None:
        return float(m.bulk_to_shear_ratio) * mu0
    nu = float(m.poisson_ratio)
    return 2.0 * mu0 * (1.0 + nu) / (3.0 * (1.0 - 2.0 * nu))


def check_config(material, key: str = "material") -> None:
    """Validate a config [material] section's law and coefficients (:func:`check_parameters`, which
    names ``material.<key>``), and refuse the Prony series on a law other than Neo-Hookean. The
    Neo-Hookean law from ``youngs_modulus`` (all C's zero) is the schema's own checks'."""
    m = material
    if m.law not in LAW_COEFFICIENTS:
        check_parameters(m.law, c10=1.0, d1=1.0, key=key)          # an unknown law: refused, named
    if m.law != "neo_hookean" and (m.prony_g or m.prony_k):
        raise UserInputError(f"{key}.prony_g = {list(m.prony_g)} (and {key}.prony_k = {list(m.prony_k)}): "
                             f"the Prony series runs on the Neo-Hookean law only, and {key}.law = {m.law!r}; "
                             f"remove the Prony terms or set {key}.law = 'neo_hookean'.")
    if not coefficient_form(m):
        return
    mu0 = 2.0 * (float(m.c10) + float(m.c01))
    K0 = bulk_modulus_of(m, mu0) if mu0 > 0 else 1.0
    check_parameters(m.law, c10=m.c10, c01=m.c01, c20=m.c20, c30=m.c30,
                     d1=(m.d1 if m.d1 is not None else 2.0 / K0), density=m.density, key=key)


def material_from_config(material):
    """The run's material of a config [material] section: the counterpart of
    :meth:`NeoHookean.from_config` for the three laws.

    ``law = "neo_hookean"`` with all C's zero (the default): :meth:`NeoHookean.from_config` (E and one
    compressibility input). Otherwise the Abaqus coefficients: Neo-Hookean (C10; mu = 2 C10),
    :class:`MooneyRivlin` (C10, C01) or :class:`Yeoh` (C10, C20, C30), with K0 from ``d1``,
    ``bulk_to_shear_ratio`` (K0 = ratio mu0) or ``poisson_ratio``; ``youngs_modulus`` is then not
    read. The wave speeds and the stable step of every law are those of its small-strain moduli
    mu0 = 2 (C10 + C01), K0."""
    m = material
    if not coefficient_form(m):
        return NeoHookean.from_config(m)
    check_config(m)
    mu0 = 2.0 * (float(m.c10) + float(m.c01))
    K0 = bulk_modulus_of(m, mu0)
    rho = float(m.density)
    if m.law == "neo_hookean":
        return NeoHookean(shear_modulus=mu0, bulk_modulus=K0, density=rho)
    d1 = float(m.d1) if m.d1 is not None else 2.0 / K0
    if m.law == "mooney_rivlin":
        return MooneyRivlin(c10=float(m.c10), c01=float(m.c01), d1=d1, density=rho)
    return Yeoh(c10=float(m.c10), c20=float(m.c20), c30=float(m.c30), d1=d1, density=rho)


def neo_hookean_coefficients(material: NeoHookean) -> tuple[float, float]:
    """(C10, D1) of the package's Neo-Hookean solid: C10 = mu / 2 (Pa), D1 = 2 / K (1/Pa)."""
    return 0.5 * material.shear_modulus, material.d1


def kernel_law(material) -> tuple[int, tuple[float, float, float, float, float]]:
    """(law number, (C10, C01, C20, C30, K)) of any of the three laws, the package's
    :class:`NeoHookean` included (C10 = mu / 2, K = its bulk modulus)."""
    if isinstance(material, NeoHookean):
        return NEO_HOOKEAN, (0.5 * material.shear_modulus, 0.0, 0.0, 0.0, float(material.bulk_modulus))
    return material.kernel_law()


# ---------------------------------------------------------------------------------------------
# Parameter checks (for the config layer)

def _modes(lam):
    """Principal stretches (3, n) of the incompressible uniaxial, equibiaxial and planar modes."""
    return {"uniaxial": (lam, lam ** -0.5, lam ** -0.5),
            "equibiaxial": (lam, lam, lam ** -2.0),
            "planar": (lam, np.ones_like(lam), 1.0 / lam)}


def drucker_hessian(c10, c01, c20, c30, l1, l2, l3):
    """The Hessian (H11, H12, H22) (Pa) of the isochoric energy in the logarithmic strains
    (e1, e2) with e3 = -e1 - e2, at principal stretches with l1 l2 l3 = 1.

    Drucker stability (d tau : d eps > 0 for every isochoric d eps, tau the Kirchhoff stress)
    holds exactly where this Hessian is positive definite: with the incompressibility constraint
    tau_i - tau_3 = d psi / d e_i (i = 1, 2) and sum d e = 0, d tau : d eps = d e^T H d e.
    """
    l1s, l2s, l3s = l1 * l1, l2 * l2, l3 * l3
    x = l1s + l2s + l3s - 3.0
    W1 = c10 + 2.0 * c20 * x + 3.0 * c30 * x * x
    W11 = 2.0 * c20 + 6.0 * c30 * x
    g1, g2 = 2.0 * (l1s - l3s), 2.0 * (l2s - l3s)                  # grad I1
    i1s, i2s, i3s = 1.0 / l1s, 1.0 / l2s, 1.0 / l3s                 # I2 = sum l_i^-2
    H11 = W11 * g1 * g1 + 4.0 * W1 * (l1s + l3s) + 4.0 * c01 * (i1s + i3s)
    H22 = W11 * g2 * g2 + 4.0 * W1 * (l2s + l3s) + 4.0 * c01 * (i2s + i3s)
    H12 = W11 * g1 * g2 + 4.0 * W1 * l3s + 4.0 * c01 * i3s
    return H11, H12, H22


def drucker_instabilities(c10, c01=0.0, c20=0.0, c30=0.0, stretch_range=DRUCKER_STRETCH_RANGE,
                          n: int = 2001) -> dict[str, float]:
    """The first unstable stretch (nearest to 1, on a log grid of ``n`` points per side) of each of
    the uniaxial, equibiaxial and planar modes in tension and compression over ``stretch_range``;
    ``{}`` when the law is Drucker-stable over the whole range. Keys like "uniaxial tension"."""
    lo, hi = float(stretch_range[0]), float(stretch_range[1])
    found = {}
    sides = []
    if hi > 1.0:
        sides.append(("tension", np.exp(np.linspace(0.0, math.log(hi), n))[1:]))
    if lo < 1.0:
        sides.append(("compression", np.exp(np.linspace(0.0, math.log(lo), n))[1:]))
    for side, lam in sides:
        for mode, (l1, l2, l3) in _modes(lam).items():
            H11, H12, H22 = drucker_hessian(c10, c01, c20, c30, l1, l2, l3)
            bad = ~((H11 > 0.0) & (H11 * H22 - H12 * H12 > 0.0))
            if bad.any():
                found[f"{mode} {side}"] = float(lam[np.argmax(bad)])
    return found


def check_parameters(law: str, *, c10: float, d1: float, c01: float = 0.0, c20: float = 0.0, c30: float = 0.0,
                     density: float | None = None, stretch_range=DRUCKER_STRETCH_RANGE,
                     on_unstable: str = "error", key: str = "material") -> list[str]:
    """Validate Abaqus-form coefficients of ``law`` ("neo_hookean", "mooney_rivlin", "yeoh").

    Refused (:class:`UserInputError`, naming ``<key>.<coefficient>``): an unknown law; a
    coefficient the law does not take that is not zero; a non-finite value; D1 <= 0 (the explicit
    solver needs a finite bulk modulus K0 = 2 / D1); mu0 = 2 (C10 + C01) <= 0; density <= 0.

    Drucker stability is checked over ``stretch_range`` (Abaqus' default: stretches 0.1 to 11) in
    uniaxial, equibiaxial and planar tension and compression (:func:`drucker_instabilities`).
    An unstable set names the negative coefficients that cause it and is refused when
    ``on_unstable`` is "error" (the default), or returned as messages and warned about
    (:class:`UserWarning`) when it is "warn". Returns the list of warning messages (empty when all
    is well).
    """
    if law not in LAW_COEFFICIENTS:
        raise UserInputError(f"{key}.law = {law!r} is not a material law detachwave knows; allowed: "
                             + ", ".join(repr(k) for k in LAW_COEFFICIENTS) + ".")
    if on_unstable not in ("error", "warn"):
        raise ValueError("on_unstable must be 'error' or 'warn'")
    values = {"c10": c10, "c01": c01, "c20": c20, "c30": c30, "d1": d1}
    if density is not None:
        values["density"] = density
    for name, v in values.items():
        if not (isinstance(v, (int, float, np.floating, np.integer)) and math.isfinite(float(v))):
            raise UserInputError(f"{key}.{name} = {v!r} is not a finite number; give it in "
                                 f"{_AbaqusRubber.units[name]}.")
    takes = LAW_COEFFICIENTS[law]
    for name in ("c01", "c20", "c30"):
        if name not in takes and float(values[name]) != 0.0:
            raise UserInputError(f"{key}.{name} = {values[name]!r} Pa, but the {law} law takes only "
                                 + ", ".join(f"{key}.{t}" for t in takes) + f" and {key}.d1; remove "
                                 f"{key}.{name} or choose the law that uses it (mooney_rivlin: c01; "
                                 "yeoh: c20, c30).")
    if not float(d1) > 0.0:
        raise UserInputError(f"{key}.d1 = {d1!r} 1/Pa: D1 must be > 0 (K0 = 2 / D1 is the small-strain bulk "
                             "modulus; the explicit solver needs a finite one, and D1 = 0, Abaqus' fully "
                             "incompressible case, is not supported). Rubbers are nearly incompressible: "
                             "K0 / mu0 of 20 to 1000, i.e. D1 = 2 / (ratio mu0).")
    mu0 = 2.0 * (float(c10) + float(c01))
    if not mu0 > 0.0:
        what = "2 (C10 + C01)" if law == "mooney_rivlin" else "2 C10"
        raise UserInputError(f"{key}.c10 = {c10!r} Pa" + (f", {key}.c01 = {c01!r} Pa" if law == "mooney_rivlin" else "")
                             + f": the small-strain shear modulus mu0 = {what} = {mu0!r} Pa must be > 0.")
    if density is not None and not float(density) > 0.0:
        raise UserInputError(f"{key}.density = {density!r} kg/m^3 must be > 0.")
    bad = drucker_instabilities(float(c10), float(c01), float(c20), float(c30), stretch_range)
    if not bad:
        return []
    negative = [f"{key}.{n} = {values[n]!r} Pa" for n in takes if float(values[n]) < 0.0]
    where = "; ".join(f"{m} at stretch {s:.4g} (nominal strain {s - 1.0:.4g})" for m, s in bad.items())
    msg = (f"The {law} law with " + (", ".join(negative) if negative else "these coefficients")
           + f" is not Drucker-stable within the stretch range {stretch_range[0]:g} to {stretch_range[1]:g}: "
           f"it becomes unstable in {where}. An unstable law softens without bound and the explicit "
           "solver would collapse elements there. Refit with the negative coefficient(s) named above "
           "closer to zero (or zero), or, if the part never reaches these stretches, narrow the checked "
           "range.")
    if on_unstable == "error":
        raise UserInputError(msg)
    warnings.warn(msg, UserWarning, stacklevel=2)
    return [msg]
