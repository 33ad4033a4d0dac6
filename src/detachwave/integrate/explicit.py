"""The explicit integrator of a Q4 (2D) or H8 (3D) model: holds the state arrays and drives the
compiled step loop (:func:`detachwave.kernels.step.advance`, one loop for both).

State (float64, SI; dim = 2 or 3 from the model's nodes): ``u`` (n_nodes, dim) displacement u_n
(m), ``v`` (n_nodes, dim) v_{n+1/2} after a call (m/s), ``vn`` the previous half-step velocity,
``clock`` = [t, dt, dt_prev, step], ``acc`` the work accumulators (see
:mod:`detachwave.kernels.step`), contact ``status`` (n_c,), ``f_n`` (n_c,) and ``f_t`` per candidate
node: (n_c,) in 2D, (n_c, 2) in 3D (the kernel sees (n_c, dim - 1), a view), ``e_vd`` (n_el,),
``vis`` the last step's viscous stress per element (:func:`detachwave.kernels.elements.vis_state`).
Forces are N/m and energies J/m in 2D (per unit depth), N and J in 3D.
:meth:`Explicit.state_arrays` lists the state for checkpoints.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from detachwave.kernels import configure_threading
from detachwave.kernels import friction as FR
from detachwave.kernels import h8, q4, step
from detachwave.kernels import pendulum as PD
from detachwave.kernels import viscoelastic as VE
from detachwave.kernels.elements import law_coefficients, vis_state
from detachwave.kernels.self_contact import S_ENERGY, SelfContact
from detachwave.material.hyperelastic import kernel_law
from detachwave.kernels.surface import energy_sums


@dataclass(frozen=True)
class Prescribed:
    """Prescribed displacements ``u[node, dof] = scale * amplitude(kind, t0, t1, t)``.

    kind 0 smooth step t0 -> t1, 1 raised-cosine pulse on [t0, t1], 2 constant (held at scale).
    """

    node: np.ndarray
    dof: np.ndarray
    scale: np.ndarray
    kind: np.ndarray
    t0: np.ndarray
    t1: np.ndarray

    @staticmethod
    def empty() -> "Prescribed":
        z = np.zeros(0)
        return Prescribed(z.astype(np.int64), z.astype(np.int64), z, z.astype(np.int64), z, z)

    @staticmethod
    def of(nodes, dof: int, scale: float, kind: int = 2, t0: float = 0.0, t1: float = 1.0) -> "Prescribed":
        nodes = np.asarray(nodes, dtype=np.int64)
        n = nodes.size
        return Prescribed(nodes, np.full(n, dof, np.int64), np.full(n, float(scale)), np.full(n, kind, np.int64),
                          np.full(n, float(t0)), np.full(n, float(t1)))

    def __add__(self, other: "Prescribed") -> "Prescribed":
        return Prescribed(*(np.concatenate([getattr(self, f), getattr(other, f)])
                            for f in ("node", "dof", "scale", "kind", "t0", "t1")))


@dataclass
class ContactSpec:
    """Rigid plane normal to the last axis (y = 0 in 2D, z = 0 in 3D) under ``nodes`` (candidate
    node ids, sorted along the surface); it slides along +x."""

    nodes: np.ndarray
    static_friction: float = 0.0
    kinetic_friction: float = 0.0
    friction_decay: float = 0.0
    penalty_stiffness: float = 0.0          # Pa/m; > 0 selects penalty enforcement
    sliding_velocity: float = 0.0
    slide_start: float = 0.0
    ramp_time: float = 1e-4
    tributary: np.ndarray = field(default_factory=lambda: np.zeros(0))
    friction_law: str = "coulomb"                  # kernels.friction.LAWS: coulomb | slip_weakening
    slip_weakening_distance: float = 1e-4          # m, D_c of slip_weakening
    normal_stress_regularization: float = 0.0      # m, Prakash-Clifton slip length L; 0 = off
    normal_stress_reference_velocity: float = 0.0  # m/s, Prakash-Clifton v*


def solver_parameters(model, contact: ContactSpec, bulk_viscosity, damping: float, damping_until: float,
                      stiffness_damping_time: float) -> np.ndarray:
    """The ``par`` array of the compiled loop (layout in :mod:`detachwave.kernels.step`): the one
    place where the material constants the kernels need (mu, K, rho and c_p from
    ``model.material.wave_speeds()``) and the contact's and the damping's parameters meet."""
    mat, c = model.material, contact
    par = np.zeros(step.N_PAR)
    par[step.P_MU], par[step.P_BULK], par[step.P_RHO] = mat.shear_modulus, mat.bulk_modulus, mat.density
    par[step.P_CD] = mat.wave_speeds().longitudinal
    par[step.P_B1], par[step.P_B2] = bulk_viscosity
    par[step.P_MU_S], par[step.P_MU_K], par[step.P_DECAY] = c.static_friction, c.kinetic_friction, c.friction_decay
    par[step.P_V], par[step.P_T_SLIDE], par[step.P_RAMP] = c.sliding_velocity, c.slide_start, c.ramp_time
    par[step.P_ALPHA], par[step.P_T_ALPHA_END] = damping, damping_until
    par[step.P_PENALTY] = 1.0 if c.penalty_stiffness > 0 else 0.0
    par[step.P_STIFFNESS_DAMPING_TIME] = stiffness_damping_time
    par[step.P_LAW], par[step.P_DC] = FR.LAWS[c.friction_law], c.slip_weakening_distance
    par[step.P_PC_LENGTH], par[step.P_PC_VREF] = c.normal_stress_regularization, c.normal_stress_reference_velocity
    law, cm = kernel_law(mat)                       # the rubber (Neo-Hookean, Mooney-Rivlin, Yeoh) and its C's
    par[step.P_MAT_LAW] = law
    par[step.P_C10], par[step.P_C01], par[step.P_C20], par[step.P_C30] = cm[:4]
    return par


class Explicit:
    """Central-difference integrator of one model (Q4 or H8, the dimension from its nodes) with its
    constraints.

    ``dt`` the step (s); ``bulk_viscosity`` (b1, b2) (1); ``damping`` the mass-proportional damping
    alpha (1/s) applied until ``damping_until`` (s); ``stiffness_damping_time`` the
    stiffness-proportional (Kelvin-Voigt) damping time t_d (s); ``serial``: the one-thread scatter
    assembly (default: when numba runs one thread), else the parallel element pass + node gather
    (bit-identical forces).
    """

    STATE = ("u", "v", "vn", "clock", "acc", "status", "f_n", "f_t", "e_vd", "vis", "sc_state", "sc_p", "fr_state",
             "prony", "arm")

    def __init__(self, model, dt: float, prescribed: Prescribed | None = None, contact: ContactSpec | None = None,
                 bulk_viscosity=(0.06, 1.2), damping: float = 0.0, damping_until: float = 0.0,
                 serial: bool | None = None, stiffness_damping_time: float = 0.0):
        import numba

        configure_threading()                       # before numba launches its threads
        self.model = model
        mesh = model.mesh
        self.dim = dim = mesh.nodes.shape[1]
        self.serial = numba.get_num_threads() == 1 if serial is None else bool(serial)
        nn, ne = mesh.n_nodes, mesh.n_elements
        self.u, self.v, self.vn = np.zeros((nn, dim)), np.zeros((nn, dim)), np.zeros((nn, dim))
        self.f_ext, self.f_int = np.zeros((nn, dim)), np.zeros((nn, dim))
        self.J_el = np.ones(ne)
        self.e_strain, self.e_hg, self.e_vd = np.zeros(ne), np.zeros(ne), np.zeros(ne)
        self.clock = np.array([0.0, dt, dt, 0.0])
        self.acc = np.zeros(step.N_ACC)
        self.prescribed = prescribed or Prescribed.empty()
        self.contact = contact or ContactSpec(np.zeros(0, np.int64))
        nc = self.contact.nodes.size
        self.status = np.zeros(nc, np.int64)
        self.f_n = np.zeros(nc)
        self.f_t = np.zeros(nc) if dim == 2 else np.zeros((nc, 2))
        self.fr_state = np.zeros((nc, FR.N_STATE))    # friction state per candidate (kernels.friction)
        self.k_pen = self.contact.penalty_stiffness * (self.contact.tributary if nc else np.zeros(0))
        self.par = solver_parameters(model, self.contact, bulk_viscosity, damping, damping_until,
                                     stiffness_damping_time)
        self.vis = vis_state(ne, dim)               # the last step's generalized viscous stress per element
        self.fe = np.zeros((0, 0))                  # the parallel pass's element forces (allocated on first use)
        if dim == 2:
            self.conn, self.geo = q4.pack(mesh.elements, model.B, model.gamma, model.area, model.k_hg, model.length)
        else:
            self.conn, self.geo = h8.pack(mesh.elements, model.B, model.hX, model.volume, model.k_hg, model.length)
        self.set_self_contact(SelfContact.off(dim))
        self.set_prony(np.zeros((3, 0)))
        self.arm_nodes = np.zeros(0, np.int64)      # the pendulum arm's anchor nodes (none: two-step)
        self.arm = np.zeros(PD.N_ARM)               # its state (kernels.pendulum R_*)
        self.apar = np.zeros(PD.N_APAR)             # its parameters (kernels.pendulum Q_*)

    @property
    def time(self) -> float:
        return float(self.clock[0])

    @property
    def dt(self) -> float:
        return float(self.clock[1])

    @property
    def steps(self) -> int:
        return int(self.clock[3])

    def energy_time(self) -> float:
        """The time of the reported energies: the start of the last step, t_n (s)."""
        return float(self.clock[0] - self.clock[2])

    def state_arrays(self) -> dict[str, np.ndarray]:
        return {name: getattr(self, name) for name in self.STATE}

    def load_state(self, arrays: dict[str, np.ndarray]) -> None:
        for name in self.STATE:
            if name in ("sc_state", "sc_p") and name not in arrays:   # a checkpoint from before self-contact
                continue
            if name == "prony" and name not in arrays and self.prony.size == 0:   # from before the Prony series
                continue
            if name == "fr_state" and name not in arrays:       # from before the friction state (coulomb)
                continue
            if name == "arm" and name not in arrays and self.arm_nodes.size == 0:   # from before the pendulum
                continue
            getattr(self, name)[...] = arrays[name]
        self.self_contact.invalidate()

    def set_self_contact(self, sc: SelfContact) -> None:
        """Self-contact of the free surface (:mod:`detachwave.kernels.self_contact`); its penalty
        potential is booked in ALLIE (:meth:`energies`) and its state checkpointed."""
        self.self_contact = sc
        self.sc_state = sc.state
        self.sc_p = sc.p                    # the last step's self-contact forces (the held-contact depth)

    def set_prony(self, ppar: np.ndarray) -> None:
        """The Prony series of the material (:mod:`detachwave.kernels.viscoelastic`): ``ppar`` (3, nt)
        rows g_i (1), k_i (1), tau_i (s); nt = 0 (the default) is the elastic material. Resets the
        state (call it before stepping). On the Neo-Hookean law only (ValueError for the others)."""
        self.ppar = np.ascontiguousarray(ppar, dtype=float).reshape(3, -1)
        if self.ppar.shape[1] > 0 and int(self.par[step.P_MAT_LAW]) != 0:
            raise ValueError("the Prony series runs on the Neo-Hookean law only")
        self._prony_nc = VE.n_components(self.dim, self.ppar)
        self.prony = VE.state(self.model.mesh.n_elements, self._prony_nc, self.ppar.shape[1])

    def set_arm(self, nodes: np.ndarray, apar: np.ndarray, theta: float, omega: float) -> None:
        """The pendulum arm (:mod:`detachwave.kernels.pendulum`): its anchor ``nodes`` ride on it,
        ``apar`` its parameters (pivots, I_tot, m g l_c), at angle ``theta`` (rad) turning at
        ``omega`` (rad/s). Puts the whole body on the arm's rigid motion (u, and v = vn = omega
        d x / d theta) and books the body's kinetic energy as work the arm did before the start
        (ALLWK), so that ETOTAL starts at 0. Call it before stepping."""
        self.arm_nodes = np.ascontiguousarray(nodes, dtype=np.int64)
        self.apar = np.ascontiguousarray(apar, dtype=float)
        self.arm[:] = 0.0
        self.arm[PD.R_THETA] = self.arm[PD.R_THETA_PREV] = theta
        self.arm[PD.R_OMEGA] = self.arm[PD.R_OMEGA_PREV] = omega
        X = self.model.mesh.nodes
        x, rate = PD.rigid_motion(X, self.apar, theta)
        self.u[...] = x - X
        self.v[...] = omega * rate
        self.vn[...] = self.v
        self.acc[step.A_WK] = 0.5 * float(np.sum(self.model.mass[:, None] * self.v * self.vn))

    @property
    def prony_energy_shift(self) -> float:
        """The Prony energy shift of the last energy step (J/m in 2D, J in 3D): moved from ALLIE (the
        instantaneous strain energy) to ALLVD, so that ALLIE is the stored and ALLVD the dissipated
        energy (:mod:`detachwave.kernels.viscoelastic`); 0 without Prony terms."""
        return VE.energy_shift(self.prony, self.model.mesh.n_elements, self._prony_nc, self.ppar.shape[1])

    @property
    def self_contact_energy(self) -> float:
        """Penalty potential of the self-contact at t_n (J/m in 2D, J in 3D), included in ALLIE."""
        return float(self.sc_state[S_ENERGY])

    def rubber_coefficients(self) -> tuple[float, ...]:
        """The element passes' ``cm`` of this run's law from ``par``
        (:func:`detachwave.kernels.elements.law_coefficients`: () Neo-Hookean, (C10, C01)
        Mooney-Rivlin, (C10, C20, C30) Yeoh, Pa); its length is the law, so the step loop compiles
        that law's element code only."""
        return law_coefficients(int(self.par[step.P_MAT_LAW]), *(float(self.par[i]) for i in
                                (step.P_C10, step.P_C01, step.P_C20, step.P_C30)))

    def advance_to(self, t_stop: float, max_steps: int = 2 ** 62) -> int:
        """Step until the time reaches ``t_stop``; returns the steps taken (negative: an element
        inverted in step -(r + 1) of this call)."""
        m, mesh, p = self.model, self.model.mesh, self.prescribed
        if not self.serial and self.fe.shape[0] != mesh.n_elements:
            self.fe = np.zeros((mesh.n_elements, mesh.elements.shape[1] * self.dim))
        f_ext = self.f_ext if self.f_ext.any() else self.f_ext[:0]       # all zero: not read
        f_t = self.f_t.reshape(self.f_t.shape[0], self.dim - 1)          # a view: (n_c, 1) in 2D
        taken = step.advance(t_stop, max_steps, self.serial, self.clock, mesh.nodes, self.u, self.v, self.vn, f_ext,
                             self.f_int, self.vis, m.mass, self.conn, self.geo, self.fe, self.J_el,
                             self.e_strain, self.e_hg, self.e_vd, m.node_ptr, m.node_slot,
                             p.node, p.dof, p.scale, p.kind, p.t0, p.t1, self.contact.nodes, self.k_pen,
                             self.status, self.f_n, f_t, self.par, self.acc, self.self_contact.arrays(),
                             self.fr_state, self.prony, self.ppar, self.arm_nodes, self.arm, self.apar,
                             self.rubber_coefficients())
        self.self_contact.after_advance()
        return taken

    # ------------------------------------------------------------------ energies
    def energies(self) -> dict[str, float]:
        """Energies (J/m in 2D, J in 3D) at the start of the last step, t_n = time - dt_prev (Abaqus
        names)."""
        # kinetic energy 0.5 m v_{n-1/2} . v_{n+1/2}: the form central differences conserve exactly
        # for linear systems (the average-velocity square differs by (a dt)^2 / 4)
        ke, es, ae, _ = energy_sums(self.model.mass, self.v, self.vn, self.e_strain, self.e_hg, self.e_vd)
        ie = es + ae + self.self_contact_energy      # the self-contact penalty potential in ALLIE
        vd = float(self.acc[step.A_VD] + self.acc[step.A_VD_DAMP])     # booked up to t_n exactly
        shift = self.prony_energy_shift              # Prony: stored vs dissipated energy (0 without)
        ie, vd = ie - shift, vd + shift
        # works up to t_n: without the halves booked over the step ahead
        fd = float(self.acc[step.A_FD] - self.acc[step.A_FD_AHEAD])
        wk = float(self.acc[step.A_WK] - self.acc[step.A_WK_AHEAD])
        return {"ALLKE": ke, "ALLIE": ie, "ALLAE": ae, "ALLVD": vd, "ALLFD": fd, "ALLWK": wk,
                "ETOTAL": ke + ie + vd + fd - wk}

    @property
    def tangential_force(self) -> tuple[float, float]:
        """Sum of the friction forces on the elastomer along x and y (N/m or N; y is 0 in 2D)."""
        return float(self.acc[step.A_FT]), float(self.acc[step.A_FTY])

    def set_time_step(self, dt: float) -> None:
        """The step (s) of the next steps; the clock keeps the previous one (dt_prev), so the
        central-difference update and the energy booking use dt_avg = (dt + dt_prev) / 2 across
        the change."""
        self.clock[1] = float(dt)

    def current_stable_step(self, b1: float | None = None) -> float:
        """Stable step of the deformed mesh (s), before the safety factor
        (:mod:`detachwave.kernels.stable_step`): min_e L_e(x) / c_d (sqrt(1 + xi_e^2) - xi_e),
        xi_e = b1 + t_d c_d / L_e(x), L_e the model's characteristic length on x = X + u, combined
        with the springs' bound :attr:`omega2_springs` (1/s^2: the penalty and self-contact
        springs, set by the setup) as 2 / sqrt((2 / dt_el)^2 + omega2_springs). ``b1``: the
        linear bulk viscosity (default: the integrator's)."""
        from detachwave.kernels.stable_step import DeformedStableStep
        b1 = float(self.par[step.P_B1]) if b1 is None else float(b1)
        d = getattr(self, "_deformed_step", None)
        if d is None or d.b1 != b1:
            d = self._deformed_step = DeformedStableStep(self.model.mesh.nodes, self.model.mesh.elements,
                                                         self.model.dilatational_speed, b1,
                                                         float(self.par[step.P_STIFFNESS_DAMPING_TIME]))
        d.omega2_springs = float(getattr(self, "omega2_springs", 0.0))
        return d(self.u)
