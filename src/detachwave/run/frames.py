"""What one frame records, sampled from the integrator's state (lab frame, SI units)."""
from __future__ import annotations

import numpy as np

from detachwave.kernels import step as K
from detachwave.kernels.surface import sample_line


def has_detachment(in_contact: np.ndarray, height: np.ndarray, min_gap: float, min_nodes: int = 2) -> bool:
    """True when >= min_nodes consecutive nodes between two contact nodes are lifted by more than
    ``min_gap`` (m): a detachment, not contact flicker (micrometre gaps).

    in_contact : (n_b,) bool, height : (n_b,) height of the bottom nodes above the substrate (m).
    """
    idx = np.flatnonzero(in_contact)
    if idx.size < 2:
        return False
    lifted = (~in_contact[idx[0]:idx[-1] + 1]) & (height[idx[0]:idx[-1] + 1] > min_gap)
    if lifted.sum() < min_nodes:
        return False
    runs = np.diff(np.flatnonzero(np.diff(np.concatenate([[0], lifted.astype(np.int8), [0]]))))[::2]
    return bool(np.any(runs >= min_nodes))


class FrameSampler:
    """Fills one frame's record from a :class:`~detachwave.run.setup.Setup` (buffers reused)."""

    def __init__(self, setup):
        self.setup = setup
        self.tracked_k = int(np.flatnonzero(setup.bottom == setup.tracked)[0])
        self.contact = np.zeros(setup.grid.size)
        self.gap = np.zeros(setup.grid.size)
        self.min_dx = np.inf
        self.fold_at = -1
        self.tol = setup.config.output.contact_tolerance * setup.config.geometry.element_size_contact

    def line_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(status, height above the substrate (m)) of the nodes along the kymograph line."""
        s, ig = self.setup, self.setup.integrator
        return ig.status, s.mesh.nodes[s.bottom, 1] + ig.u[s.bottom, 1]

    def __call__(self) -> dict:
        s, ig = self.setup, self.setup.integrator
        length, scratch, self.min_dx, self.fold_at = sample_line(
            s.mesh.nodes, ig.u, ig.status, s.bottom, s.grid, self.tol, self.contact, self.gap)
        scalars = ig.energies()
        scalars.update(
            contact_length=length,
            normal_force=float(ig.acc[K.A_FN]),
            tangential_force=float(ig.acc[K.A_FT]),
            substrate_displacement=float(ig.acc[K.A_SUB_X]),
            tracked_ux=float(ig.u[s.tracked, 0]),
            tracked_uy=float(ig.u[s.tracked, 1]),
            tracked_status=float(ig.status[self.tracked_k]),
            scratch_contact=scratch,
        )
        return scalars
