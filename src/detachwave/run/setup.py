"""From a resolved config to a ready integrator, in 2D and 3D alike: the body (:func:`~detachwave.mesh.body.build_body`:
mesh, contact surface, anchor, kymograph line), the model, the time step and the two-step
procedure's boundary conditions (indentation of the anchor along -y in 2D, -z in 3D, then the
substrate sliding along +x). Nothing here depends on the kind of body, and the dimension only
through ``body.dim``."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from detachwave.config.schema import Config
from detachwave.errors import UserInputError
from detachwave.integrate.explicit import ContactSpec, Explicit, Prescribed
from detachwave.kernels.self_contact import SelfContact
from detachwave.kernels.viscoelastic import prony_parameters
from detachwave.material import NeoHookean, material_from_config
from detachwave.mesh.body import Body, build_body
from detachwave.mesh.importer import contact_element_size
from detachwave.mesh.mesh import Mesh
from detachwave.model import build_model
from detachwave.model_base import ElementModel


@dataclass(frozen=True)
class Schedule:
    """Times of the procedure (s)."""

    indentation_end: float
    slide_start: float
    end: float


@dataclass
class Setup:
    config: Config
    body: Body                  # mesh and node sets (mesh/body.py)
    model: ElementModel         # Q4 or H8 model, with the run's one material
    integrator: Explicit
    schedule: Schedule
    grid: np.ndarray            # kymograph x grid (m)
    stable_step: float          # s, elastic stable step (with bulk viscosity), before safety
    penalty_step: float         # s, stable step with the penalty springs (substrate, self-contact; inf for none)
    stiffness_damping_time: float   # s, t_d of the Kelvin-Voigt damping (kelvin_voigt_time + mesh_damping_ratio x L_min / c_p)
    quality: dict
    arm: object = None          # loading.mode = "pendulum": the arm (run/pendulum.py Arm), else None

    @property
    def mesh(self) -> Mesh:
        return self.body.mesh

    @property
    def bottom(self) -> np.ndarray:
        """Contact-surface node ids (the substrate's candidates), sorted by reference x."""
        return self.body.contact

    @property
    def tracked(self) -> int:
        """The contact node that starts at the contact centre."""
        return self.body.tracked


def material_of(config: Config) -> NeoHookean:
    """The run's material (its wave speeds computed once, with it)."""
    return material_from_config(config.material)     # Neo-Hookean, Mooney-Rivlin or Yeoh


def schedule_of(config: Config) -> Schedule:
    ld = config.loading
    if ld.mode == "pendulum":       # first touch (twice) and the end, from the config alone (run/pendulum.py)
        from detachwave.run.pendulum import schedule_times
        return Schedule(*schedule_times(config))
    slide_start = ld.indentation_time + ld.hold_time
    end = slide_start + (ld.ramp_time + ld.sliding_time if ld.sliding_velocity != 0 else 0.0)
    return Schedule(ld.indentation_time, slide_start, end)


def contact_spec(config: Config, material: NeoHookean, bottom: np.ndarray, tributary: np.ndarray,
                 sched: Schedule, element_size: float | None = None) -> ContactSpec:
    """The substrate, friction and enforcement of the config (penalty stiffness auto = 10 E*/h, h the
    ``element_size`` given, an imported mesh's measured contact edge, else geometry.element_size_contact)."""
    ct, ld = config.contact, config.loading
    k_pen = 0.0
    if ct.enforcement == "penalty":
        h = element_size or config.geometry.element_size_contact
        k_pen = ct.penalty_stiffness or 10.0 * material.plane_strain_modulus / h
    return ContactSpec(bottom, ct.static_friction, ct.kinetic_friction, ct.friction_decay, k_pen,
                       ld.sliding_velocity, sched.slide_start, ld.ramp_time, tributary,
                       friction_law=ct.friction_law, slip_weakening_distance=ct.slip_weakening_distance,
                       normal_stress_regularization=ct.normal_stress_regularization,
                       normal_stress_reference_velocity=ct.normal_stress_reference_velocity)


def stable_steps(config: Config, model, contact: ContactSpec) -> tuple[float, float, float]:
    """(the Kelvin-Voigt stiffness_damping_time t_d = material.kelvin_voigt_time + mesh_damping_ratio
    x L_min / c_p (s), the elastic stable step (s), the stable step with the penalty springs (s, inf
    for kinematic contact)), before the safety factor."""
    sv = config.solver
    damping_time = (config.material.kelvin_voigt_time
                    + sv.mesh_damping_ratio * model.length.min() / model.dilatational_speed)
    stable = model.stable_time_step(sv.bulk_viscosity_linear, damping_time)
    penalty_step = np.inf
    if contact.penalty_stiffness > 0:
        omega_pen = np.sqrt(np.max(contact.penalty_stiffness * contact.tributary / model.mass[contact.nodes]))
        penalty_step = 2.0 / np.sqrt((2.0 / stable) ** 2 + omega_pen ** 2)
    return damping_time, stable, penalty_step


def self_contact_of(config: Config, body: Body, model, stable: float, penalty_step: float) -> tuple[SelfContact, float]:
    """The free surface's self-contact (contact.self_contact; the facets of
    ``body.self_contact_exclude`` left out) and the stable step (s) with all penalty springs:
    2 / sqrt(w^2 + w_sc^2), w = 2 / (step without it), w_sc^2 from :meth:`SelfContact.omega2`
    (automatic stiffness: x 1/sqrt(1 + r))."""
    mesh = body.mesh
    if not config.contact.self_contact:
        return SelfContact.off(body.dim), penalty_step
    sc = SelfContact(mesh.nodes, mesh.elements, model.mass, stable, exclude=body.self_contact_exclude,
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


def indentation(body: Body, depth: float, duration: float) -> Prescribed:
    """The anchor held in the substrate's plane and driven by a smooth step to ``depth`` (m) along
    the normal -(dim - 1) over ``duration`` (s), then held there."""
    normal = body.dim - 1
    held = Prescribed.empty()
    for d in range(normal):
        held = held + Prescribed.of(body.anchor, d, 0.0)
    return held + Prescribed.of(body.anchor, normal, -depth, kind=0, t0=0.0, t1=duration)


def kymograph_grid(body: Body, spacing: float) -> np.ndarray:
    """The uniform lab-frame x grid (m) of the kymograph: ``spacing`` apart, symmetric about 0,
    covering the kymograph line's reference extent."""
    half = np.abs(body.mesh.nodes[body.line, 0]).max()
    n_half = int(np.floor(half / spacing + 1e-9))
    return spacing * np.arange(-n_half, n_half + 1)


def build(config: Config, body: Body | None = None) -> Setup:
    """Everything a run needs, validated (bad input -> UserInputError naming the key); ``body``
    defaults to the one of ``config.geometry``."""
    body = build_body(config.geometry) if body is None else body
    quality = body.mesh.check()
    material = material_of(config)
    ld, sv = config.loading, config.solver
    model = build_model(body.mesh, material, sv.hourglass_stiffness)
    arm = None
    if ld.mode == "pendulum":       # the anchors ride on the arm; the glass stays still (run/pendulum.py)
        from detachwave.run.pendulum import build_arm
        arm = build_arm(config, body, model.mass)
        sched = Schedule(arm.t_touch if np.isfinite(arm.t_touch) else 0.0,
                         arm.t_touch if np.isfinite(arm.t_touch) else 0.0, arm.t_end)
        presc = Prescribed.empty()
        config_still = config.model_copy(update={"loading": ld.model_copy(update={"sliding_velocity": 0.0})})
        contact = contact_spec(config_still, material, body.contact, body.tributary(), sched,
                               contact_element_size(body) if body.kind == "mesh" else None)
    else:
        sched = schedule_of(config)
        presc = indentation(body, ld.indentation_depth, ld.indentation_time)
        contact = contact_spec(config, material, body.contact, body.tributary(), sched,
                           contact_element_size(body) if body.kind == "mesh" else None)   # measured on a user's mesh
    damping_time, stable, penalty_step = stable_steps(config, model, contact)
    self_contact, penalty_step = self_contact_of(config, body, model, stable, penalty_step)
    dt = time_step(config, stable, penalty_step, model.dilatational_speed)
    integrator = Explicit(model, dt, presc, contact,
                          bulk_viscosity=(sv.bulk_viscosity_linear, sv.bulk_viscosity_quadratic),
                          damping=ld.indentation_damping if arm is None else 0.0,    # none on a swinging body
                          damping_until=sched.slide_start, stiffness_damping_time=damping_time)
    integrator.set_self_contact(self_contact)
    # the springs' frequency bound (1/s^2) of the step with all penalty springs: the re-evaluated step
    # 2 / sqrt((2 / dt_el(x))^2 + omega2) (Explicit.current_stable_step) equals min(stable, penalty_step) on X
    integrator.omega2_springs = max(0.0, (2.0 / min(stable, penalty_step)) ** 2 - (2.0 / stable) ** 2)
    integrator.set_prony(prony_parameters(config.material.prony_g, config.material.prony_tau,
                                           config.material.prony_k))   # kernels/viscoelastic.py
    if arm is not None:
        integrator.set_arm(body.anchor, arm.apar, arm.theta_start, arm.omega_start)
    return Setup(config=config, body=body, model=model, integrator=integrator, schedule=sched,
                 grid=kymograph_grid(body, config.output.kymograph_spacing), stable_step=stable,
                 penalty_step=penalty_step, stiffness_damping_time=damping_time, quality=quality, arm=arm)
