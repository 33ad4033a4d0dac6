"""Indentation to a target normal load or mean contact pressure: find the depth of the anchored
top that gives ``loading.normal_force`` (N/m) or ``loading.mean_pressure`` (Pa, normal force over
contact length) at the end of step I (indentation + hold) by a secant iteration on the depth, each
try running step I of the same model. Both grow monotonically with the depth, so the secant
(safeguarded to stay positive) converges in a few tries."""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from detachwave.config.schema import Config
from detachwave.errors import UserInputError
from detachwave.kernels.step import A_FN
from detachwave.run.setup import build


def force_at_depth(config: Config, depth: float) -> tuple[float, float]:
    """Mean normal force (N/m in 2D, N in 3D) and contact size (length m in 2D, area m^2 in 3D,
    from the contact's extent along x: pi (extent/2)^2) over the last 10 % of the hold after
    indenting by ``depth`` (m)."""
    cfg = config.model_copy(update={"loading": replace_loading(config, depth, 0.0)})
    setup = build(cfg)
    ig, sched = setup.integrator, setup.schedule
    ig.advance_to(0.9 * sched.slide_start)
    forces, sizes = [], []
    x = setup.mesh.nodes[setup.bottom, 0]
    while ig.time < sched.slide_start * (1 - 1e-12):
        ig.advance_to(ig.time + 20 * ig.dt)
        forces.append(ig.acc[A_FN])
        xc = x[ig.status > 0] + ig.u[setup.bottom[ig.status > 0], 0]
        extent = xc.max() - xc.min() if xc.size > 1 else 0.0
        sizes.append(extent if setup.body.dim == 2 else np.pi * (0.5 * extent) ** 2)
    return float(np.mean(forces)), float(np.mean(sizes))


def measure(config: Config, depth: float) -> float:
    """The controlled quantity at ``depth``: normal force or mean pressure (Pa)."""
    force, length = force_at_depth(config, depth)
    if config.loading.mean_pressure > 0:
        return force / length if length > 0 else 0.0
    return force


def replace_loading(config: Config, depth: float, normal_force: float, mean_pressure: float = 0.0):
    return config.loading.model_copy(update={"indentation_depth": depth, "normal_force": normal_force,
                                             "mean_pressure": mean_pressure})


def depth_for_force(config: Config, tol: float = 0.01, max_tries: int = 8) -> tuple[float, float, int]:
    """(depth m, reached value, tries) with |value - target| <= tol * target; the value is the
    normal force (N/m) or, when ``loading.mean_pressure`` > 0, the mean pressure (Pa)."""
    ld = config.loading
    target = ld.mean_pressure if ld.mean_pressure > 0 else ld.normal_force
    key = "loading.mean_pressure" if ld.mean_pressure > 0 else "loading.normal_force"
    radius = config.geometry.radius
    # the body's size along the indentation: R for the full half-disk / hemisphere, else its height
    depth_limit = radius if config.geometry.full_body else config.geometry.height
    d0 = ld.indentation_depth or 1e-3
    pts = [(d0, measure(config, d0))]
    power = 2.0 if ld.mean_pressure > 0 else 2.0 / 3.0     # p ~ d^(1/2), F ~ d^(3/2) (Hertz-like)
    d1 = d0 * (target / pts[0][1]) ** power if pts[0][1] > 0 else 2 * d0
    for tries in range(2, max_tries + 1):
        d1 = float(np.clip(d1, 1e-7, 0.5 * depth_limit))
        pts.append((d1, measure(config, d1)))
        if abs(pts[-1][1] - target) <= tol * target:
            return pts[-1][0], pts[-1][1], tries
        (da, fa), (db, fb) = pts[-2], pts[-1]
        d1 = db + (target - fb) * (db - da) / (fb - fa) if fb != fa else 1.5 * db
        if d1 <= 0:
            d1 = 0.5 * db
    raise UserInputError(f"{key} = {target} was not reached within {max_tries} tries "
                         f"(last depth {pts[-1][0]:.4g} m gave {pts[-1][1]:.4g}; R = {radius} m); "
                         "give loading.indentation_depth instead")
