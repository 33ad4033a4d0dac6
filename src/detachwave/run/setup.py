"""From a resolved config to a ready integrator: mesh, model, time step, the two-step procedure's
boundary conditions (indentation of the anchored top, then the sliding substrate)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from detachwave.config.schema import Config
from detachwave.errors import UserInputError
from detachwave.integrate.explicit import ContactSpec, Explicit, Prescribed
from detachwave.kernels.self_contact import SelfContact
from detachwave.kernels.viscoelastic import prony_parameters
from detachwave.material import NeoHookean
from detachwave.mesh import generate
from detachwave.mesh.mesh import Mesh
from detachwave.model import Model, build_model


@dataclass(frozen=True)
class Schedule:
    """Times of the procedure (s)."""

    indentation_end: float
    slide_start: float
    end: float


@dataclass
class Setup:
    config: Config
    mesh: Mesh
    model: Model
    integrator: Explicit
    schedule: Schedule
    bottom: np.ndarray          # bottom node ids, sorted by reference x
    tracked: int                # bottom node that starts at the contact centre
    grid: np.ndarray            # kymograph x grid (m)
    stable_step: float          # s, elastic stable step (with bulk viscosity), before safety
    penalty_step: float         # s, stable step with the penalty springs (substrate, self-contact; inf for none)
    stiffness_damping: float    # s, beta of the Kelvin-Voigt damping
    quality: dict


def material_of(config: Config) -> NeoHookean:
    m = config.material
    return NeoHookean.from_inputs(m.youngs_modulus, m.density, poisson_ratio=m.poisson_ratio,
                                  bulk_to_shear_ratio=m.bulk_to_shear_ratio, d1=m.d1)


def schedule_of(config: Config) -> Schedule:
    ld = config.loading
    slide_start = ld.indentation_time + ld.hold_time
    end = slide_start + (ld.ramp_time + ld.sliding_time if ld.sliding_velocity != 0 else 0.0)
    return Schedule(ld.indentation_time, slide_start, end)


def tributary_lengths(x: np.ndarray) -> np.ndarray:
    """Half the sum of the neighbouring segment lengths of boundary nodes at positions x (m)."""
    seg = np.abs(np.diff(x))
    trib = np.zeros(x.size)
    trib[:-1] += 0.5 * seg
    trib[1:] += 0.5 * seg
    return trib


def contact_spec(config: Config, material: NeoHookean, bottom: np.ndarray, tributary: np.ndarray,
                 sched: Schedule) -> ContactSpec:
    """The substrate, friction and enforcement of the config (penalty stiffness auto = 10 E*/h)."""
    ct, ld = config.contact, config.loading
    k_pen = 0.0
    if ct.enforcement == "penalty":
        k_pen = ct.penalty_stiffness or 10.0 * material.plane_strain_modulus / config.geometry.element_size_contact
    return ContactSpec(bottom, ct.static_friction, ct.kinetic_friction, ct.friction_decay, k_pen,
                       ld.sliding_velocity, sched.slide_start, ld.ramp_time, tributary,
                       friction_law=ct.friction_law, slip_weakening_distance=ct.slip_weakening_distance,
                       normal_stress_regularization=ct.normal_stress_regularization,
                       normal_stress_reference_velocity=ct.normal_stress_reference_velocity)


def stable_steps(config: Config, model, contact: ContactSpec, bottom: np.ndarray) -> tuple[float, float, float]:
    """(beta of the mesh damping (s), elastic stable step (s), stable step with the penalty
    springs (s, inf for kinematic contact)), before the safety factor."""
    sv = config.solver
    beta = sv.mesh_damping_ratio * model.length.min() / model.dilatational_speed
    stable = model.stable_time_step(sv.bulk_viscosity_linear, beta)
    penalty_step = np.inf
    if contact.penalty_stiffness > 0:
        omega_pen = np.sqrt(np.max(contact.penalty_stiffness * contact.tributary / model.mass[bottom]))
        penalty_step = 2.0 / np.sqrt((2.0 / stable) ** 2 + omega_pen ** 2)
    return beta, stable, penalty_step


def self_contact_of(config: Config, mesh: Mesh, model, stable: float, penalty_step: float,
                    anchored: np.ndarray) -> tuple[SelfContact, float]:
    """The free surface's self-contact (contact.self_contact; the ``anchored`` nodes' facets left
    out) and the stable step (s) with all penalty springs: 2 / sqrt(w^2 + w_sc^2), w = 2 / (step
    without it), w_sc^2 from :meth:`SelfContact.omega2` (automatic stiffness: x 1/sqrt(1 + r))."""
    if not config.contact.self_contact:
        return SelfContact.off(mesh.dim), penalty_step
    sc = SelfContact(mesh.nodes, mesh.elements, model.mass, stable, exclude=anchored,
                     stiffness=config.contact.self_contact_stiffness)
    w = 2.0 / min(stable, penalty_step)
    return sc, 2.0 / np.sqrt(w * w + sc.omega2())


def time_step(config: Config, stable: float, penalty_step: float, c_p: float) -> float:
    """The step (s) to run with: safety x the stable one, or the user's if it is not above it."""
    sv = config.solver
    limit = min(stable, penalty_step)
    if sv.time_step <= 0:
        return sv.safety_factor * limit
    if sv.time_step > limit and not sv.force_time_step:
        raise UserInputError(f"solver.time_step = {sv.time_step:.4g} s is above the stable step {limit:.4g} s of "
                             f"this mesh (element size {config.geometry.element_size_contact} m, c_p = {c_p:.4g} "
                             "m/s); use 0 (automatic), a smaller step, or set solver.force_time_step = true")
    return sv.time_step


def build(config: Config) -> Setup:
    """Everything a run needs, validated (bad input -> UserInputError naming the key)."""
    mesh = generate.from_config(config.geometry)
    quality = mesh.check()
    material = material_of(config)
    model = build_model(mesh, material, config.solver.hourglass_stiffness)
    sched = schedule_of(config)
    bottom = mesh.boundary("bottom")
    top = mesh.boundary("top")
    ld, sv = config.loading, config.solver

    presc = (Prescribed.of(top, 0, 0.0) +
             Prescribed.of(top, 1, -ld.indentation_depth, kind=0, t0=0.0, t1=ld.indentation_time))
    trib = tributary_lengths(mesh.nodes[bottom, 0])
    contact = contact_spec(config, material, bottom, trib, sched)
    beta, stable, penalty_step = stable_steps(config, model, contact, bottom)
    self_contact, penalty_step = self_contact_of(config, mesh, model, stable, penalty_step, top)
    dt = time_step(config, stable, penalty_step, model.dilatational_speed)
    damping = ld.indentation_damping
    integrator = Explicit(model, dt, presc, contact,
                          bulk_viscosity=(sv.bulk_viscosity_linear, sv.bulk_viscosity_quadratic),
                          damping=damping, damping_until=sched.slide_start,
                          stiffness_damping_time=beta)
    integrator.set_self_contact(self_contact)
    integrator.set_prony(prony_parameters(config.material.prony_g, config.material.prony_tau,
                                           config.material.prony_k))   # kernels/viscoelastic.py
    half = mesh.nodes[bottom, 0].max()
    n_half = int(np.floor(half / config.output.kymograph_spacing + 1e-9))
    grid = config.output.kymograph_spacing * np.arange(-n_half, n_half + 1)
    tracked = int(bottom[np.argmin(np.abs(mesh.nodes[bottom, 0]))])
    return Setup(config, mesh, model, integrator, sched, bottom, tracked, grid, stable, penalty_step, beta, quality)
