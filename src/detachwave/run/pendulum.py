"""The pendulum pass (``loading.mode = "pendulum"``, docs/pendulum.md): from the Loading section to
the arm of :mod:`detachwave.kernels.pendulum` (pivot, inertia, start angle and speed), the pass's
schedule, and the sample-following frame the recorder samples the kymograph in.

Geometry (2D in (x, y), 3D in (x, z), rotation about y): the body's reference lowest point X_0 =
(x of the tracked node, 0) hangs ``arm_length`` L below the reference pivot Q = X_0 + L e_z; the
actual pivot P = Q - d e_z, d = ``pendulum_interference``, so that at theta = 0 (the arc's lowest
point) the rigid sample would reach d below first touch (d < 0: it passes -d above the glass). The
arm swings from theta < 0 (sample at +x) towards theta > 0: the sample moves along -x, the
substrate along +x relative to it, as in the two-step procedure.

The arm: I_arm = ``arm_inertia`` or, when 0, ``arm_mass`` L^2 / 3 (a uniform rod from the pivot to
the sample); its weight acts at l_c = ``arm_center_of_mass`` (0: L / 2), gravity g = ``gravity``:
potential m g l_c (1 - cos theta). In 2D the mass and inertia are per metre of depth (kg/m,
kg m^2/m), as the body's. The body itself is weightless (its weight is not in the model); its
rigid inertia about the pivot counts in the free arm's motion (``inertia_free``).

Start: at ``pendulum_start_angle`` (when not 0; e.g. minus the release angle: the whole swing), or
at the angle where the rigid sample's lowest contact node is ``pendulum_start_gap`` above the glass
before first touch; the angular velocity there is the free arm's, from its energy: the speed V =
``pendulum_speed`` of the lowest point at theta = 0 (omega_b = V / L), or the release angle theta_r
(omega_b^2 = 2 m g l_c (1 - cos theta_r) / I_free):

    omega(theta)^2 = omega_b^2 - 2 m g l_c (1 - cos theta) / I_free
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from detachwave.errors import UserInputError
from detachwave.kernels import pendulum as PD


@dataclass(frozen=True)
class Arm:
    """The arm of a pendulum pass (SI; 2D: per metre of depth)."""

    apar: np.ndarray            # kernels.pendulum Q_* parameters
    inertia_arm: float          # kg m^2(/m), I_arm
    inertia_free: float         # kg m^2(/m), I_arm + the body's rigid inertia about the pivot
    gravity_moment: float       # N m(/m), m g l_c
    length: float               # m, L: pivot to the body's lowest point
    omega_bottom: float         # rad/s, the free arm's omega at theta = 0
    theta_start: float          # rad
    omega_start: float          # rad/s
    theta_touch: float          # rad (< 0): first touch of the rigid sample (nan: no touch)
    t_touch: float              # s, the free arm's time from the start to first touch (nan: none)
    t_bottom: float             # s, ... to the arc's lowest point
    t_end: float                # s, the pass's duration
    tracked_x0: float           # m, reference x of the lowest point X_0

    def omega_free(self, theta: float) -> float:
        """The free arm's angular velocity (rad/s) at ``theta`` (NaN where it cannot get)."""
        w2 = self.omega_bottom ** 2 - 2.0 * self.gravity_moment * (1.0 - math.cos(theta)) / self.inertia_free
        return math.sqrt(w2) if w2 >= 0 else math.nan

    def free_time(self, theta_a: float, theta_b: float) -> float:
        """Time (s) the free arm takes from ``theta_a`` to ``theta_b`` (theta_a <= theta_b): the
        closed form with the incomplete elliptic integral of the first kind."""
        return free_time(theta_a, theta_b, self.omega_bottom, self.gravity_moment, self.inertia_free)

    def frame_shift(self, theta: float) -> float:
        """x-displacement (m) of the sample-following frame: that of the lowest point X_0 on the
        arm's rigid map from its reference position (the kymograph grid's frame)."""
        return self.lowest_x(theta) - self.tracked_x0

    def substrate_displacement(self, theta: float) -> float:
        """The glass's displacement along x relative to the sample-following frame since the start
        (m, > 0 as the sample moves along -x)."""
        return self.lowest_x(self.theta_start) - self.lowest_x(theta)

    def lowest_x(self, theta: float) -> float:
        """x (m) of the reference lowest point X_0 on the arm's rigid map at ``theta``."""
        x, _ = PD.rigid_motion(np.array([[self.tracked_x0, 0.0]]), self.apar, theta)   # (x, z) plane
        return float(x[0, 0])


def free_time(theta_a: float, theta_b: float, omega_bottom: float, gravity_moment: float, inertia: float) -> float:
    """Time (s) of the free pendulum (I theta'' = -m g l_c sin theta, omega = omega_bottom at theta =
    0, moving towards +theta) from theta_a to theta_b: with k = sin(theta_0 / 2), theta_0 the
    amplitude (1 - cos theta_0 = I omega_b^2 / (2 m g l_c)), t(theta) = sqrt(I / (m g l_c))
    F(phi, k^2), sin(theta / 2) = k sin(phi) (scipy's ellipkinc, parameter m = k^2); above the top
    (k > 1) the rotating form; without gravity theta / omega_b."""
    from scipy.special import ellipkinc
    if gravity_moment <= 0.0:
        return (theta_b - theta_a) / omega_bottom
    w0 = math.sqrt(gravity_moment / inertia)
    k2 = (omega_bottom / (2.0 * w0)) ** 2                # sin^2(theta_0 / 2)

    def t_of(theta):
        s = math.sin(0.5 * theta)
        if k2 >= 1.0:                                    # rotating: t = 2/(omega_b) F(theta/2, 1/k^2)
            return 2.0 / omega_bottom * ellipkinc(0.5 * theta, 1.0 / k2)
        r = max(-1.0, min(1.0, s / math.sqrt(k2)))
        return ellipkinc(math.asin(r), k2) / w0
    return float(t_of(theta_b) - t_of(theta_a))


def _pendulum_parameters(ld, dim: int):
    L = ld.arm_length
    inertia = ld.arm_inertia if ld.arm_inertia > 0 else ld.arm_mass * L * L / 3.0
    l_c = ld.arm_center_of_mass if ld.arm_center_of_mass > 0 else 0.5 * L
    return L, inertia, ld.arm_mass * ld.gravity * l_c


def _omega_bottom(ld, gravity_moment: float, inertia_free: float) -> float:
    if ld.pendulum_release_angle > 0:
        if gravity_moment <= 0:
            raise UserInputError("loading.pendulum_release_angle needs gravity and an arm mass (loading.gravity > 0, "
                                 "loading.arm_mass > 0): the released arm is driven by its weight; or give "
                                 "loading.pendulum_speed with pendulum_release_angle = 0")
        return math.sqrt(2.0 * gravity_moment * (1.0 - math.cos(ld.pendulum_release_angle)) / inertia_free)
    if ld.pendulum_speed <= 0:
        raise UserInputError("loading.mode = 'pendulum' needs loading.pendulum_speed > 0 (m/s, the sample's speed at "
                             "the arc's lowest point) or loading.pendulum_release_angle > 0 (rad, released at rest); "
                             f"got pendulum_speed = {ld.pendulum_speed} and pendulum_release_angle = 0")
    return ld.pendulum_speed / ld.arm_length


def _lowest(X: np.ndarray, nodes: np.ndarray, apar: np.ndarray, theta: float) -> float:
    x, _ = PD.rigid_motion(X[nodes], apar, theta)
    return float(x[:, -1].min())


def _touch_angle(X: np.ndarray, contact: np.ndarray, apar: np.ndarray, height: float) -> float:
    """The angle theta < 0 where the rigid body's lowest contact node is ``height`` (m) above the
    glass before the arc's lowest point (bisection; NaN when it never gets that low)."""
    if _lowest(X, contact, apar, 0.0) >= height:
        return math.nan
    hi, lo = 0.0, -0.5 * math.pi            # the sample's lowest point is below at hi, above at lo
    if _lowest(X, contact, apar, lo) < height:
        return math.nan
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if _lowest(X, contact, apar, mid) < height:
            hi = mid
        else:
            lo = mid
        if hi - lo < 1e-15:
            break
    return 0.5 * (lo + hi)


def build_arm(config, body, mass: np.ndarray) -> Arm:
    """The arm of ``config.loading`` for ``body`` (its nodal ``mass``, kg(/m)); UserInputError on a
    pass that cannot be run (naming the key)."""
    ld = config.loading
    X, dim = body.mesh.nodes, body.dim
    L, inertia_arm, gmom = _pendulum_parameters(ld, dim)
    d = ld.pendulum_interference
    x0 = float(X[body.tracked, 0])
    apar = np.zeros(PD.N_APAR)
    apar[PD.Q_QX], apar[PD.Q_QZ] = x0, L
    apar[PD.Q_PX], apar[PD.Q_PZ] = x0, L - d
    z = dim - 1
    r2 = (X[:, 0] - x0) ** 2 + (X[:, z] - L) ** 2            # |X - Q|^2 (rigid: = |x - P|^2)
    anchor = body.anchor
    apar[PD.Q_INERTIA] = inertia_arm + float(np.sum(mass[anchor] * r2[anchor]))
    apar[PD.Q_GRAVITY_MOMENT] = gmom
    inertia_free = inertia_arm + float(np.sum(mass * r2))
    if not apar[PD.Q_INERTIA] > 0:
        raise UserInputError("loading.mode = 'pendulum' needs an arm with inertia: loading.arm_mass > 0 or "
                             f"loading.arm_inertia > 0 (got arm_mass = {ld.arm_mass}, arm_inertia = {ld.arm_inertia})")
    omega_b = _omega_bottom(ld, gmom, inertia_free)
    theta_touch = _touch_angle(X, body.contact, apar, 0.0)
    if ld.pendulum_start_angle != 0:
        theta_s = -abs(ld.pendulum_start_angle)
    else:
        theta_s = _touch_angle(X, body.contact, apar, ld.pendulum_start_gap)
        if not math.isfinite(theta_s):
            raise UserInputError(f"loading.pendulum_interference = {d} m: the sample's lowest point never comes "
                                 f"within loading.pendulum_start_gap = {ld.pendulum_start_gap} m of the glass, so "
                                 "there is no start angle before touch; give a positive interference (m below first "
                                 "touch) or loading.pendulum_start_angle (rad) for a pass without contact")
    w2 = omega_b ** 2 - 2.0 * gmom * (1.0 - math.cos(theta_s)) / inertia_free
    if w2 < -1e-12 * omega_b ** 2 or (w2 <= 0 and ld.pendulum_release_angle == 0):
        raise UserInputError(f"loading.pendulum_speed = {ld.pendulum_speed} m/s is too slow for the arm to swing up to "
                             f"the start angle {theta_s:.4g} rad (loading.pendulum_start_angle / start_gap); give a "
                             "higher speed or a smaller start angle")
    omega_s = math.sqrt(max(w2, 0.0))
    arm = dict(apar=apar, inertia_arm=inertia_arm, inertia_free=inertia_free, gravity_moment=gmom, length=L,
               omega_bottom=omega_b, theta_start=theta_s, omega_start=omega_s, theta_touch=theta_touch,
               tracked_x0=x0)
    t_touch = free_time(theta_s, theta_touch, omega_b, gmom, inertia_free) if math.isfinite(theta_touch) \
        else math.nan
    t_bottom = free_time(theta_s, 0.0, omega_b, gmom, inertia_free)
    if ld.pendulum_time > 0:
        t_end = ld.pendulum_time
    else:                     # to the mirror angle (the same clearance after release), 5 % more for the friction loss
        t_end = 1.05 * free_time(theta_s, -theta_s, omega_b, gmom, inertia_free) if w2 > 0 \
            else 2.0 * t_bottom
    return Arm(**arm, t_touch=t_touch, t_bottom=t_bottom, t_end=t_end)


def schedule_times(config) -> tuple[float, float, float]:
    """(first touch, first touch, end) of the pass (s), from the config alone (the cost estimate):
    the rigid lowest point on a circle of ``geometry.radius`` (round bodies) or the point itself,
    no body inertia. :func:`build_arm` gives the run's own, from the mesh."""
    ld, g = config.loading, config.geometry
    L, inertia, gmom = _pendulum_parameters(ld, config.geometry.dimension if g.kind != "mesh" else 2)
    omega_b = _omega_bottom(ld, gmom, inertia)
    rad = g.radius if g.kind in ("half_disk", "hemisphere", "half_disk_cap", "hemisphere_cap") else 0.0
    lever = max(L - rad, 1e-12)

    def angle(h):             # (L - R)(1 - cos theta) - d = h
        c = 1.0 - (h + ld.pendulum_interference) / lever
        return -math.acos(c) if -1.0 <= c <= 1.0 and c < 1.0 else math.nan

    theta_s = -abs(ld.pendulum_start_angle) if ld.pendulum_start_angle != 0 else angle(ld.pendulum_start_gap)
    if not math.isfinite(theta_s):
        theta_s = -0.1
    touch = angle(0.0)
    t_touch = free_time(theta_s, touch, omega_b, gmom, inertia) if math.isfinite(touch) else 0.0
    end = ld.pendulum_time if ld.pendulum_time > 0 else 1.05 * free_time(theta_s, -theta_s, omega_b, gmom, inertia)
    return t_touch, t_touch, end


def provenance(arm: Arm) -> dict:
    """The pass's parameters for the result's attributes (results contract)."""
    return dict(arm_length=arm.length, arm_inertia_total=float(arm.apar[PD.Q_INERTIA]), arm_free_inertia=arm.inertia_free,
                arm_gravity_moment=arm.gravity_moment, arm_start_angle=arm.theta_start,
                arm_start_angular_velocity=arm.omega_start, arm_touch_angle=arm.theta_touch,
                pendulum_free_speed=arm.omega_bottom * arm.length, pendulum_touch_time=arm.t_touch,
                pendulum_bottom_time=arm.t_bottom)


def bottom_pressure(ds, half_window: float = 1.0e-4) -> dict:
    """The contact at the arc's lowest point, averaged over ``pendulum_bottom_time`` +-
    ``half_window`` (s): the normal force (N/m in 2D, N in 3D), the touching length or area
    (``contact_length`` / ``contact_area``: where the gap is below ``contact_gap``), the patch
    (the extent of the kymograph's contact >= 0.5 along x, detached folds inside it included: in
    2D its width, in 3D the disk of that diameter) and two mean pressures (Pa): over the
    touching part, and over the patch (the nominal pressure, Hertz's mean pressure F / (2 a) or
    F / (pi a^2)). Between detachment waves the touching part is a fraction of the patch, so the
    first is the larger."""
    t = np.asarray(ds["time"].values, float)
    keep = np.abs(t - float(ds.attrs["pendulum_bottom_time"])) <= half_window
    if not keep.any():
        raise ValueError("no frame within the half window of the lowest point")
    three_d = int(ds.attrs.get("dimension", 2)) == 3
    x = np.asarray(ds["x"].values, float)
    dx = float(x[1] - x[0]) if x.size > 1 else 0.0
    rows = np.nan_to_num(np.asarray(ds["contact"].transpose("time", "x").values, float))[keep] >= 0.5
    width = np.array([x[r].max() - x[r].min() + dx if r.any() else 0.0 for r in rows])
    fn = float(np.mean(ds["normal_force"].values[keep]))
    touching = float(np.mean(ds["contact_area" if three_d else "contact_length"].values[keep]))
    patch = float(np.mean(np.pi * width ** 2 / 4 if three_d else width))
    return {"normal_force": fn, "touching": touching, "patch": patch,
            "pressure_touching": fn / touching if touching > 0 else np.nan,
            "pressure_patch": fn / patch if patch > 0 else np.nan, "dimension": 3 if three_d else 2}


def describe_bottom(ds) -> str:
    """One line of :func:`bottom_pressure` for the demo's output."""
    b = bottom_pressure(ds)
    if b["dimension"] == 3:
        sizes = f"touching {b['touching'] * 1e6:.3g} mm^2, patch {b['patch'] * 1e6:.3g} mm^2"
        force = f"{b['normal_force']:.3g} N"
    else:
        sizes = f"touching {b['touching'] * 1e3:.3g} mm, patch {b['patch'] * 1e3:.3g} mm"
        force = f"{b['normal_force']:.3g} N/m"
    return (f"at the lowest point (+-0.1 ms): normal force {force}, {sizes}; mean pressure "
            f"{b['pressure_touching'] / 1e3:.3g} kPa over the touching part, {b['pressure_patch'] / 1e3:.3g} kPa "
            "over the patch")


def pass_figure(ds, path, figure_format: str = "png"):
    """The pass at a glance: the sample's speed against the free arm's at the same angle (the
    closed form of its energy), and the contact forces, against time; into ``path`` (its suffix
    replaced by ``figure_format``)."""
    from detachwave.plot.save import new_figure, save_figure
    t = ds["time"].values * 1e3
    theta, speed = ds["arm_angle"].values, ds["sample_speed"].values
    L, V = float(ds.attrs["arm_length"]), float(ds.attrs["pendulum_free_speed"])
    w2 = (V / L) ** 2 - 2.0 * float(ds.attrs["arm_gravity_moment"]) * (1.0 - np.cos(theta)) \
        / float(ds.attrs["arm_free_inertia"])
    free = L * np.sqrt(np.clip(w2, 0.0, None))
    fig = new_figure((6.4, 6.0))
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    ax1.plot(t, speed, label="sample (the arm's equation, with contact)")
    ax1.plot(t, free, "--", label="free arm (no contact, closed form)")
    ax1.set_ylabel("sample speed (m/s)")
    ax1.legend(loc="best", fontsize="small")
    unit = "N" if int(ds.attrs.get("dimension", 2)) == 3 else "N/m"
    ax2.plot(t, ds["normal_force"].values, label="normal")
    ax2.plot(t, ds["tangential_force"].values, label="tangential")
    ax2.set_xlabel("time $t$ (ms)")
    ax2.set_ylabel(f"contact force ({unit})")
    ax2.legend(loc="best", fontsize="small")
    return save_figure(fig, path, figure_format, dpi=100)
