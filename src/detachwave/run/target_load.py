"""Indentation to a target normal load: find the depth of the anchored top that gives
``loading.normal_force`` at the end of step I (indentation + hold) by a secant iteration on
the depth, each try running step I of the same model. The normal force grows monotonically with
the depth, so the secant (safeguarded to stay positive) converges in a few tries."""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from detachwave.config.schema import Config
from detachwave.errors import UserInputError
from detachwave.kernels import step as K


def force_at_depth(config: Config, depth: float) -> float:
    """Mean normal force (N/m) over the last 10 % of the hold after indenting by ``depth`` (m)."""
    from detachwave.run.setup import build

    cfg = config.model_copy(update={"loading": replace_loading(config, depth, 0.0)})
    setup = build(cfg)
    ig, sched = setup.integrator, setup.schedule
    ig.advance_to(0.9 * sched.slide_start)
    forces = []
    while ig.time < sched.slide_start * (1 - 1e-12):
        ig.advance_to(ig.time + 20 * ig.dt)
        forces.append(ig.acc[K.A_FN])
    return float(np.mean(forces))


def replace_loading(config: Config, depth: float, normal_force: float):
    return config.loading.model_copy(update={"indentation_depth": depth, "normal_force": normal_force})


def depth_for_force(config: Config, tol: float = 0.01, max_tries: int = 8) -> tuple[float, float, int]:
    """(depth m, force N/m, tries) with |F - target| <= tol * target."""
    target = config.loading.normal_force
    radius = config.geometry.radius
    d0 = config.loading.indentation_depth or 1e-3
    pts = [(d0, force_at_depth(config, d0))]
    d1 = d0 * (target / pts[0][1]) ** (2.0 / 3.0) if pts[0][1] > 0 else 2 * d0
    for tries in range(2, max_tries + 1):
        d1 = float(np.clip(d1, 1e-7, 0.5 * config.geometry.height))
        pts.append((d1, force_at_depth(config, d1)))
        if abs(pts[-1][1] - target) <= tol * target:
            return pts[-1][0], pts[-1][1], tries
        (da, fa), (db, fb) = pts[-2], pts[-1]
        d1 = db + (target - fb) * (db - da) / (fb - fa) if fb != fa else 1.5 * db
        if d1 <= 0:
            d1 = 0.5 * db
    raise UserInputError(f"loading.normal_force = {target} N/m was not reached within {max_tries} tries "
                         f"(last depth {pts[-1][0]:.4g} m gave {pts[-1][1]:.4g} N/m; R = {radius} m); "
                         "give loading.indentation_depth instead")
