"""What one frame records, sampled from the integrator's state (lab frame, SI units), in 2D and 3D.

One sampler (:class:`FrameSampler`) reads the body (:class:`~detachwave.mesh.body.Body`): the
kymograph line (2D: the whole contact surface; 3D: the centre line y = 0) gives ``contact(time,
x)``, ``gap(time, x)``, ``brightness(time, x)`` and ``contact_length``; in 3D the contact surface's faces add
``contact_area``, the scratch band (``|x| <= h0 / 2`` on the reference surface) gives
``scratch_contact`` (2D: the contact fraction at x = 0 of the line), and ``tangential_force_y`` and
``tracked_uz`` are added. The 3D contact maps for movies are :mod:`detachwave.run.contact_maps`.

``tol`` (m) = ``output.contact_gap`` (an absolute gap, by default the TIR evanescent depth
1e-7 m, the same at every mesh; older configs: ``output.contact_tolerance *
geometry.element_size_contact``, :meth:`~detachwave.config.schema.Output.contact_threshold`):
open contact nodes less than ``tol`` above the substrate count as contact in ``contact(time,
x)``, ``contact_length``, ``contact_area`` and ``scratch_contact``; ``tol = 0`` is the raw node
status (in both dimensions). ``tracked_status``, the snapshots, the contact maps and the ParaView
fields keep the raw status. ``brightness(time, x)`` = exp(-h / ``output.evanescent_depth``) of the
surface's height h along the line (0 outside the body): the TIR image of the kymograph line.
"""
from __future__ import annotations

import numpy as np

from detachwave.kernels import pendulum as PD
from detachwave.kernels.step import A_FN, A_FT, A_FTY, A_SUB_X
from detachwave.kernels.surface import sample_line, surface_sums


def has_detachment(in_contact: np.ndarray, height: np.ndarray, min_gap: float, min_nodes: int = 2) -> bool:
    """True when >= min_nodes consecutive nodes between two contact nodes are lifted by more than
    ``min_gap`` (m): a detachment, not contact flicker (micrometre gaps).

    in_contact : (n_l,) bool, height : (n_l,) height of the line's nodes above the substrate (m).
    """
    idx = np.flatnonzero(in_contact)
    if idx.size < 2:
        return False
    lifted = (~in_contact[idx[0]:idx[-1] + 1]) & (height[idx[0]:idx[-1] + 1] > min_gap)
    if lifted.sum() < min_nodes:
        return False
    runs = np.diff(np.flatnonzero(np.diff(np.concatenate([[0], lifted.astype(np.int8), [0]]))))[::2]
    return bool(np.any(runs >= min_nodes))


def band_weights(nodes: np.ndarray, surface: np.ndarray, faces: np.ndarray, half_width: float,
                 n_sub: int = 8) -> np.ndarray:
    """Quadrature weights (n_s,) (m^2) of int_band N_k dA over the reference surface quads
    ``faces`` (indices into ``surface``) inside the band |x| <= half_width (midpoint rule on
    n_sub x n_sub cells of each face)."""
    s = (np.arange(n_sub) + 0.5) / n_sub * 2.0 - 1.0
    xi, eta = (a.ravel() for a in np.meshgrid(s, s))
    N = 0.25 * np.stack([(1 - xi) * (1 - eta), (1 + xi) * (1 - eta), (1 + xi) * (1 + eta), (1 - xi) * (1 + eta)])
    dN = 0.25 * np.stack([np.stack([-(1 - eta), (1 - eta), (1 + eta), -(1 + eta)]),
                          np.stack([-(1 - xi), -(1 + xi), (1 + xi), (1 - xi)])])   # (2, 4, n_pts)
    x = nodes[surface[faces]]                                                       # (n_f, 4, 3)
    pts = np.einsum("ap,fai->fpi", N, x)
    t1, t2 = np.einsum("ap,fai->fpi", dN[0], x), np.einsum("ap,fai->fpi", dN[1], x)
    dA = np.linalg.norm(np.cross(t1, t2), axis=-1) * (2.0 / n_sub) ** 2              # (n_f, n_pts)
    inside = np.abs(pts[..., 0]) <= half_width
    w = np.zeros(surface.size)
    np.add.at(w, faces, np.einsum("ap,fp->fa", N, dA * inside))
    return w


def pendulum_scalars(setup) -> dict:
    """The arm's record of one frame (loading.mode = "pendulum"): angle, angular velocity (at the
    frame's time: omega_{n+1/2} + alpha_n dt / 2), the sample's speed L omega, the arm's energy at
    t_n (:func:`~detachwave.kernels.pendulum.arm_energy`, the energies' time) and the substrate's
    displacement relative to the sample since the start (m)."""
    ig, arm = setup.integrator, setup.arm
    omega = float(ig.arm[PD.R_OMEGA] + 0.5 * ig.dt * ig.arm[PD.R_ALPHA]) if ig.steps else float(ig.arm[PD.R_OMEGA])
    return dict(arm_angle=float(ig.arm[PD.R_THETA]), arm_angular_velocity=omega, sample_speed=arm.length * omega,
                arm_energy=PD.arm_energy(ig.arm, arm.inertia_arm, arm.gravity_moment),
                substrate_displacement=arm.substrate_displacement(float(ig.arm[PD.R_THETA])))


class FrameSampler:
    """Fills one frame's record from a :class:`~detachwave.run.setup.Setup` (buffers reused).

    ``contact``, ``gap`` and ``brightness`` (n_x,) are the frame's kymograph rows; :meth:`line_state` is the raw
    status and height of the kymograph line's nodes (what the "before the first wave" snapshot
    looks at); in 3D ``scratch_weights`` (n_c,) are the scratch band's quadrature weights.
    """

    def __init__(self, setup):
        self.setup, body = setup, setup.body
        self.dim = body.dim
        self.line, self.line_k = body.line, body.line_k
        self.tracked_k = int(np.flatnonzero(body.contact == body.tracked)[0])
        self.contact = np.zeros(setup.grid.size)
        self.gap = np.zeros(setup.grid.size)
        self.brightness = np.zeros(setup.grid.size)
        out = setup.config.output
        self.tol = out.contact_threshold(setup.config.geometry.element_size_contact)
        self.depth = out.evanescent_depth
        if self.dim == 3:
            x_line = body.mesh.nodes[self.line, 0]
            h0 = float(np.min(np.abs(np.diff(x_line)[np.argsort(np.abs(x_line[:-1]))[:2]])))
            self.scratch_weights = band_weights(body.mesh.nodes, body.contact, body.contact_faces, 0.5 * h0)

    def line_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(raw status, height above the substrate (m)) of the kymograph line's nodes."""
        ig, up = self.setup.integrator, self.dim - 1
        return ig.status[self.line_k], self.setup.mesh.nodes[self.line, up] + ig.u[self.line, up]

    def _line(self, X, u, status) -> tuple[float, float]:
        """(contact length along the line (m), contact fraction at x = 0 (1; 3D: NaN, from the band))."""
        length, scratch, _, _ = sample_line(X, u, status[self.line_k], self.line, self.setup.grid, self.tol,
                                            self.contact, self.gap, self.depth, self.brightness)
        return length, scratch if self.dim == 2 else np.nan

    def __call__(self) -> dict:
        s, ig = self.setup, self.setup.integrator
        X, body = s.mesh.nodes, s.body
        u = ig.u
        if s.arm is not None:       # the pendulum: the kymograph in the sample-following frame (run/pendulum.py)
            u = ig.u.copy()
            u[:, 0] -= s.arm.frame_shift(float(ig.arm[PD.R_THETA]))
        length, scratch = self._line(X, u, ig.status)
        scalars = ig.energies()
        scalars.update(
            contact_length=length,
            normal_force=float(ig.acc[A_FN]),
            tangential_force=float(ig.acc[A_FT]),
            substrate_displacement=float(ig.acc[A_SUB_X]),
            tracked_ux=float(u[body.tracked, 0]),
            tracked_uy=float(ig.u[body.tracked, 1]),
            tracked_status=float(ig.status[self.tracked_k]),
            scratch_contact=scratch,
        )
        if s.arm is not None:
            scalars.update(pendulum_scalars(s))
        if self.dim == 3:
            area, scalars["scratch_contact"] = surface_sums(X, ig.u, ig.status, body.contact, body.contact_faces,
                                                            self.scratch_weights, self.tol)
            scalars.update(contact_area=area, tangential_force_y=float(ig.acc[A_FTY]),
                           tracked_uz=float(ig.u[body.tracked, 2]))
        return scalars
