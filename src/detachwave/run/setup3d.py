"""From a resolved 3D config (``geometry.dimension == 3``) to a ready integrator: the H8 mesh,
model, time step and the two-step procedure (indentation of the anchored top along -z, then the
substrate z = 0 sliding along +x). Returns the 2D :class:`~detachwave.run.setup.Setup`, so the
run loop and the recorder drive it unchanged."""
from __future__ import annotations

import numpy as np

from detachwave.config.schema import Config
from detachwave.errors import UserInputError
from detachwave.integrate.explicit import ContactSpec, Prescribed
from detachwave.integrate.explicit3d import Explicit3D
from detachwave.mesh import generate3d
from detachwave.model import build_model
from detachwave.run.frames3d import bottom_faces
from detachwave.run.setup import Setup, material_of, schedule_of

# the paper's 3D case (configs/paper_3d.toml) and its quick variant, as config dicts
DEMO_3D = {
    "geometry": {"kind": "hemisphere", "radius": 0.020, "width": 0.024, "height": 0.009,
                 "element_size_contact": 2.0e-4, "element_size_far": 1.0e-3, "fine_zone_width": 0.0108},
    "output": {"frame_interval": 2.0e-6, "kymograph_spacing": 2.0e-4},
}
QUICK_3D = {
    "geometry": {**DEMO_3D["geometry"], "element_size_contact": 4.0e-4, "element_size_far": 1.5e-3,
                 "fine_zone_width": 0.0108},
    "loading": {"indentation_time": 1.0e-3, "hold_time": 0.8e-3, "sliding_time": 2.5e-3},
    "output": {"frame_interval": 4.0e-6, "kymograph_spacing": 4.0e-4},
}


def demo_base_3d(quick: bool = False) -> dict:
    """Config dict of ``detachwave demo --3d [--quick]``."""
    return QUICK_3D if quick else DEMO_3D


def tributary_areas(nodes: np.ndarray, bottom: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """A quarter of the area of each bottom face to each of its corners (m^2), shape (n_b,)."""
    x = nodes[bottom[faces]]
    area = 0.5 * np.linalg.norm(np.cross(x[:, 2] - x[:, 0], x[:, 3] - x[:, 1]), axis=1)
    trib = np.zeros(bottom.size)
    np.add.at(trib, faces, np.repeat(0.25 * area[:, None], 4, axis=1))
    return trib


def time_step(config: Config, stable: float, penalty_step: float, c_p: float) -> float:
    """The step (s) to run with: safety x the stable one, or the user's if it is not above it."""
    sv = config.solver
    limit = min(stable, penalty_step)
    dt = sv.safety_factor * limit
    if sv.time_step > 0:
        if sv.time_step > limit and not sv.force_time_step:
            raise UserInputError(f"solver.time_step = {sv.time_step:.4g} s is above the stable step {limit:.4g} s of "
                                 f"this mesh (element size {config.geometry.element_size_contact} m, c_p = {c_p:.4g} "
                                 "m/s); use 0 (automatic), a smaller step, or set solver.force_time_step = true")
        dt = sv.time_step
    if config.output.frame_interval < dt:
        raise UserInputError(f"output.frame_interval = {config.output.frame_interval:.3g} s is shorter than the "
                             f"time step {dt:.3g} s; use a frame interval >= the time step")
    return dt


def build3d(config: Config) -> Setup:
    """Everything a 3D run needs, validated (bad input -> UserInputError naming the key)."""
    ld, ct, sv = config.loading, config.contact, config.solver
    if ld.normal_force > 0:
        raise UserInputError("loading.normal_force (a target load) is not supported by this version; "
                             "give loading.indentation_depth instead")
    mesh = generate3d.from_config(config.geometry)
    quality = mesh.check()
    material = material_of(config)
    model = build_model(mesh, material, sv.hourglass_stiffness)
    sched = schedule_of(config)
    bottom, top = mesh.boundary("bottom"), mesh.boundary("top")
    presc = (Prescribed.of(top, 0, 0.0) + Prescribed.of(top, 1, 0.0) +
             Prescribed.of(top, 2, -ld.indentation_depth, kind=0, t0=0.0, t1=ld.indentation_time))
    trib = tributary_areas(mesh.nodes, bottom, bottom_faces(mesh.elements, bottom, mesh.n_nodes))
    k_pen = 0.0
    if ct.enforcement == "penalty":
        k_pen = ct.penalty_stiffness or 10.0 * material.plane_strain_modulus / config.geometry.element_size_contact
    contact = ContactSpec(bottom, ct.static_friction, ct.kinetic_friction, ct.friction_decay, k_pen,
                          ld.sliding_velocity, sched.slide_start, ld.ramp_time, trib)
    beta = sv.mesh_damping_ratio * model.length.min() / model.dilatational_speed
    stable = model.stable_time_step(sv.bulk_viscosity_linear, beta)
    penalty_step = np.inf
    if k_pen > 0:
        omega_pen = np.sqrt(np.max(k_pen * trib / model.mass[bottom]))
        penalty_step = 2.0 / np.sqrt((2.0 / stable) ** 2 + omega_pen ** 2)
    dt = time_step(config, stable, penalty_step, model.dilatational_speed)
    integrator = Explicit3D(model, dt, presc, contact,
                            bulk_viscosity=(sv.bulk_viscosity_linear, sv.bulk_viscosity_quadratic),
                            damping=ld.indentation_damping, damping_until=sched.slide_start,
                            stiffness_damping=beta)
    line = mesh.boundary("centre_line")
    if line.size < 2:
        raise UserInputError("the 3D mesh has no node line on y = 0 for the kymograph; use an even number of "
                             "elements across (geometry.depth / geometry.element_size_contact even)")
    half = np.abs(mesh.nodes[line, 0]).max()
    n_half = int(np.floor(half / config.output.kymograph_spacing + 1e-9))
    grid = config.output.kymograph_spacing * np.arange(-n_half, n_half + 1)
    tracked = int(bottom[np.argmin(np.sum(mesh.nodes[bottom, :2] ** 2, axis=1))])
    return Setup(config=config, mesh=mesh, model=model, integrator=integrator, schedule=sched, bottom=bottom,
                 tracked=tracked, grid=grid, stable_step=stable, penalty_step=penalty_step,
                 stiffness_damping=beta, quality=quality)
