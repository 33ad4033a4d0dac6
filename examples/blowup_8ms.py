"""Why the 8 m/s runs of the regime map blow up: the time step is never re-evaluated.

Runs one point of the regime map (default: the smallest unstable one, E = 0.3 MPa,
(mu_s, mu_k) = (3, 2), 2 mm indentation, V = 8 m/s, element 0.15 mm at the contact) step by step
through the integrator and records, every step after the slide start:

* the step used, dt (s), and the stable step of the *deformed* mesh,
  dt_crit(x) = 2 / sqrt((2 / dt_el(x))^2 + w_sc^2), with dt_el(x) = min_e L_e(x) / c_d
  (sqrt(1 + xi_e^2) - xi_e), xi_e = b1 + beta c_d / L_e(x), L_e(x) = area / longest diagonal of the
  current element (the formula of ``Model.stable_time_step`` evaluated on x = X + u) and w_sc^2
  the self-contact springs' bound (``SelfContact.omega2``);
* min det F and its element, the element of smallest dt_el(x), the self-contact pairs, the
  hourglass energy and the largest node speed.

``--adaptive`` re-evaluates the step every step, dt = min(dt_0, safety x dt_crit(x)) (what the
solver does not do: it keeps the step of the undeformed mesh for the whole run). The figure
(``--figure``) compares the two runs::

    NUMBA_NUM_THREADS=1 python examples/blowup_8ms.py --figure docs/blowup-8ms.png   # ~25 s
    python examples/blowup_8ms.py --modulus 1.1e6 --friction 1.5 1.0 --adaptive      # one run

Writes ``DIR/blowup_fixed.npz`` / ``DIR/blowup_adaptive.npz`` (the time series, SI units).
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import detachwave as dw
from detachwave.kernels import self_contact as SC
from detachwave.kernels import step as K
from detachwave.run.setup import build

SMALLEST = dict(modulus=0.3e6, friction=(3.0, 2.0), depth=2.0e-3, velocity=8.0)
MAP_SETTINGS = {"geometry.element_size_contact": 1.5e-4, "loading.sliding_time": 4.0e-3}


def config_of(modulus, friction, depth, velocity, settings=None, extra=()):
    ov = [f"material.youngs_modulus={modulus}", f"contact.static_friction={friction[0]}",
          f"contact.kinetic_friction={friction[1]}", f"loading.indentation_depth={depth}",
          f"loading.sliding_velocity={velocity}"]
    ov += [f"{k}={v}" for k, v in (settings or MAP_SETTINGS).items()] + list(extra)
    return dw.load_config(overrides=ov)


def element_lengths(X, u, elements):
    """Current characteristic lengths L_e(x) = area / longest diagonal (m) of Q4 elements."""
    xe = (X + u)[elements]
    area = 0.5 * np.sum(xe[..., 0] * np.roll(xe[..., 1], -1, axis=1)
                        - np.roll(xe[..., 0], -1, axis=1) * xe[..., 1], axis=1)
    diag = np.maximum(np.linalg.norm(xe[:, 2] - xe[:, 0], axis=1), np.linalg.norm(xe[:, 3] - xe[:, 1], axis=1))
    return area / diag


def element_eig_steps(X, u, elements, A0, lam, mu, rho):
    """Undamped stable step 2 / omega_e (s) of each of the given elements alone from its highest eigenvalue at the
    current geometry: omega_e^2 = 4 A(x) lambda_max(B(x)^T C B(x)) / (rho A_0) (one-point Q4, lumped
    mass rho A_0 / 4 per node, C the small-strain plane-strain elasticity of (lambda, mu)); the global
    highest frequency is at most max_e omega_e (element eigenvalue theorem)."""
    try:
        from detachwave.model2d import q4_geometry
    except ImportError:                       # the layout before model2d.py
        from detachwave.model import q4_geometry
    B, A, _, _ = q4_geometry(X + u, elements)
    C = np.array([[lam + 2 * mu, lam, 0.0], [lam, lam + 2 * mu, 0.0], [0.0, 0.0, mu]])
    w, V = np.linalg.eigh(C)
    Ch = V @ np.diag(np.sqrt(w)) @ V.T
    Bm = np.zeros((elements.shape[0], 3, 8))
    Bm[:, 0, 0::2], Bm[:, 1, 1::2], Bm[:, 2, 0::2], Bm[:, 2, 1::2] = B[:, 0], B[:, 1], B[:, 1], B[:, 0]
    M = np.einsum("ij,ejk->eik", Ch, Bm)
    lmax = np.linalg.eigvalsh(np.einsum("eik,ejk->eij", M, M))[:, -1]
    om2 = 4.0 * A * lmax / (rho * A0)
    return np.where((A > 0) & (om2 > 0), 2.0 / np.sqrt(np.maximum(om2, 1e-300)), 0.0)


def run(config, adaptive=False, after=2.0e-3, keep=6, log=print, sc_stiffness=1.0, sc_depth=0.0):
    """Step the run of ``config`` from 20 us before the slide start until it inverts an element,
    completes or reaches ``after`` s of sliding. Returns a dict of time series (SI) and the last
    ``keep`` displacement fields."""
    S = build(config)
    ig, mesh, model = S.integrator, S.mesh, S.model
    ig.serial = True
    sc = ig.self_contact
    # probes of the self-contact's part (the step is NOT changed by them: it stays the solver's)
    sc.par[SC.C_OMEGA2] *= sc_stiffness
    if sc.par[SC.C_K_AREA] > 0:
        sc.par[SC.C_K_AREA] *= sc_stiffness
    if sc_depth > 0:
        sc.par[SC.C_DEPTH] = sc.par[SC.C_DEPTH_HELD] = sc_depth
    t0 = S.schedule.slide_start
    safety = config.solver.safety_factor
    dt0 = ig.dt
    cd, b1, beta = model.dilatational_speed, ig.par[K.P_B1], ig.par[getattr(K, "P_STIFFNESS_DAMPING_TIME", getattr(K, "P_BETA", 15))]
    w_sc2 = sc.omega2()
    w_pen2 = 0.0 if not np.isfinite(S.penalty_step) else 0.0    # kinematic contact: no spring
    mat = model.material
    lam = mat.bulk_modulus - 2.0 * mat.shear_modulus / 3.0
    ig.advance_to(t0 - 20e-6)
    rows, snaps = [], []
    end = min(S.schedule.end, t0 + after)
    status = "reached"
    start = time.perf_counter()
    while ig.time < end * (1 - 1e-12):
        L = element_lengths(mesh.nodes, ig.u, mesh.elements)
        xi = b1 + beta * cd / np.maximum(L, 1e-30)
        dte = np.where(L > 0, L / cd * (np.sqrt(1 + xi * xi) - xi), 0.0)
        ec = int(np.argmin(dte))
        dt_el = float(dte[ec])
        dt_crit = 2.0 / np.sqrt((2.0 / max(dt_el, 1e-30)) ** 2 + w_sc2 + w_pen2)
        if adaptive:
            ig.set_time_step(min(dt0, safety * dt_crit))
        dt = ig.dt
        few = np.argpartition(dte, 32)[:32]        # the 32 elements of smallest L_e(x) / c_d
        dt_eig = float(element_eig_steps(mesh.nodes, ig.u, mesh.elements[few], model.area[few], lam,
                                         mat.shear_modulus, mat.density).min())
        n = ig.advance_to(ig.time + 0.5 * dt)
        en = ig.energies()
        J = ig.J_el
        e = int(np.argmin(np.where(np.isfinite(J), J, -np.inf)))
        pairs = np.flatnonzero(sc.facet >= 0)
        rows.append((ig.time - t0, dt, dt_crit, dt_el, ec, float(J[e]), e, len(pairs),
                     float(sc.state[SC.S_PEN_NOW]), float(ig.e_hg.sum()), float(ig.e_strain.sum()),
                     float(np.nanmax(np.abs(ig.v))), dt_eig, en["ETOTAL"], en["ALLWK"],
                float(sc.state[SC.S_LOST]) if hasattr(SC, "S_LOST") else np.nan))
        snaps.append((ig.time - t0, ig.u.copy(), sc.nodes[pairs].copy(), sc.facets[sc.facet[pairs]].copy()))
        snaps = snaps[-keep:]
        if n < 0 or not np.isfinite(J).all():
            status = "inverted"
            break
    else:
        status = "completed" if ig.time >= S.schedule.end * (1 - 1e-12) else "reached"
    cols = ("t", "dt", "dt_crit", "dt_el", "e_crit", "min_J", "e_min_J", "pairs", "pen", "E_hg", "E_strain",
            "v_max", "dt_eig", "ETOTAL", "ALLWK", "E_lost")
    out = {c: np.array([r[k] for r in rows]) for k, c in enumerate(cols)}
    out.update(status=status, slide_start=t0, dt0=dt0, safety=safety, steps=len(rows), X=mesh.nodes,
               elements=mesh.elements, snaps=snaps, wall=time.perf_counter() - start,
               h=config.geometry.element_size_contact, c_d=cd)
    out["snaps"] = snaps
    k = len(rows) + last_sound(out) + 1 if status == "inverted" else len(rows)      # sound steps
    log(f"{'adaptive' if adaptive else 'fixed   '} step: {status} at {out['t'][-1] * 1e3:.4f} ms after the slide "
        f"start, {len(rows)} steps, dt_0 = {dt0 * 1e6:.3f} us, min dt_crit(x) = {out['dt_crit'].min() * 1e6:.3f} us, "
        f"min dt = {out['dt'].min() * 1e6:.3f} us; deepest self-contact penetration {out['pen'][:k].max() * 1e6:.0f} um "
        f"= {out['pen'][:k].max() / out['h']:.2f} h (detection depth {SC.DEPTH:g} h_s); largest v dt = "
        f"{np.max(out['v_max'][:k] * out['dt'][:k]) * 1e6:.1f} um = {np.max(out['v_max'][:k] * out['dt'][:k]) / out['h']:.3f} h; "
        f"|ETOTAL| / ALLWK at the end {abs(out['ETOTAL'][k - 1]) / max(abs(out['ALLWK'][k - 1]), 1e-300):.3g}, "
        f"lost self-contact energy / ALLWK {out['E_lost'][k - 1] / max(abs(out['ALLWK'][k - 1]), 1e-300):.3g} "
        f"({out['wall']:.1f} s)")
    return out


def first_violation(r):
    """Time (s after the slide start) from which dt > dt_crit(x) (nan when never)."""
    bad = np.flatnonzero(r["dt"] > r["dt_crit"])
    return float(r["t"][bad[0]]) if bad.size else np.nan


def last_sound(r):
    """Index (negative, into the rows and the kept snapshots) of the last step whose mesh is still
    sound: every det F > 0 and the deformed stable step above a quarter of dt_0 (the steps after it
    hold the blown-up state)."""
    n = len(r["snaps"])
    for k in range(-1, -n - 1, -1):
        if r["min_J"][k] > 0 and r["dt_crit"][k] > 0.25 * r["dt0"]:
            return k
    return -n


def describe(r):
    """One paragraph: which element went first, where, and what the step was."""
    X, el = r["X"], r["elements"]
    k = last_sound(r)
    t, u, _, _ = r["snaps"][k]
    e = int(r["e_crit"][k])
    xc = (X + u)[el[e]].mean(axis=0)
    return (f"element {e} (reference centroid ({X[el[e]].mean(axis=0)[0] * 1e3:.2f}, "
            f"{X[el[e]].mean(axis=0)[1] * 1e3:.2f}) mm, current ({xc[0] * 1e3:.2f}, {xc[1] * 1e3:.2f}) mm) "
            f"had the smallest stable step at t - t_s = {t * 1e3:.4f} ms, the last sound step; dt > dt_crit(x) from "
            f"{first_violation(r) * 1e3:.3f} ms on; dt / dt_crit(x) then {r['dt'][k] / r['dt_crit'][k]:.2f}, "
            f"at most {np.max(r['dt'][:k] / r['dt_crit'][:k]):.2f} before; min det F {r['min_J'][k]:.3f} "
            f"(element {int(r['e_min_J'][k])}); largest node speed in the last steps {r['v_max'][-6:].round(1)} m/s")


def figure(fixed, adaptive, path, title=""):
    import matplotlib.pyplot as plt
    from matplotlib.collections import PolyCollection

    fig = plt.figure(figsize=(10.5, 6.6), layout="constrained")
    gs = fig.add_gridspec(2, 2, width_ratios=[1.0, 1.25])
    X, el = fixed["X"], fixed["elements"]
    # (a) deformed mesh near the element that inverts, at the last step before the inversion
    ax = fig.add_subplot(gs[:, 0])
    k = last_sound(fixed)
    t_last, u, slaves, facets = fixed["snaps"][k]
    x = X + u
    e = int(fixed["e_min_J"][-1]) if fixed["status"] == "inverted" else int(fixed["e_crit"][k])
    ec = int(fixed["e_crit"][k])
    c = x[el[ec]].mean(axis=0)
    near = np.flatnonzero(np.max(np.abs(x[el].mean(axis=1) - c), axis=1) < 1.2e-3)
    polys = x[el[near]] * 1e3
    L = element_lengths(X, u, el)[near]
    pc = PolyCollection(polys, array=L * 1e6, cmap="viridis", edgecolors="k", linewidths=0.3)
    ax.add_collection(pc)
    fig.colorbar(pc, ax=ax, label=r"current element length $L_e(x)$ ($\mu$m)", shrink=0.7, location="bottom")
    ax.add_collection(PolyCollection([x[el[e]] * 1e3], facecolors="red", alpha=0.45, edgecolors="r", linewidths=2.0))
    if ec != e:
        ax.add_collection(PolyCollection([x[el[ec]] * 1e3], facecolors="none", edgecolors="m", linewidths=1.5,
                                         linestyles="--"))
    for s, f in zip(slaves, facets):
        ax.plot(*(x[f] * 1e3).T, "-", color="orange", lw=2.0)
        ax.plot(*(x[s] * 1e3), "o", color="orange", ms=4)
    ax.axhline(0.0, color="0.4", lw=1.0)
    ax.set_xlim(c[0] * 1e3 - 1.2, c[0] * 1e3 + 1.2)
    ax.set_ylim(max(-0.05, c[1] * 1e3 - 1.2), c[1] * 1e3 + 1.2)
    ax.set_aspect("equal")
    ax.set_xlabel(r"$x$ (mm)")
    ax.set_ylabel(r"$y$ (mm)")
    ax.set_title(f"(a) fixed step, t - t_s = {t_last * 1e3:.4f} ms (last sound step)\n"
                 "red: element that inverts; orange: self-contact pairs", fontsize=8)
    # (b) step used vs stable step of the deformed mesh
    ax = fig.add_subplot(gs[0, 1])
    for r, lab, col, z in ((adaptive, "step re-evaluated", "C0", 2), (fixed, "fixed step", "C3", 3)):
        ax.plot(r["t"] * 1e3, r["dt_crit"] * 1e6, color=col, lw=0.8, zorder=z,
                label=r"$\Delta t_{crit}(x)$, " + lab)
        ax.plot(r["t"] * 1e3, r["dt"] * 1e6, color=col, lw=1.8, ls="--", zorder=z, label=r"$\Delta t$ used, " + lab)
    ax.plot(fixed["t"] * 1e3, fixed["dt_eig"] * 1e6, color="k", lw=0.8, zorder=4,
            label=r"$\min_e 2/\omega_e(x)$ (undamped element bound), fixed step")
    ax.set_ylim(0, 2.0 * max(fixed["dt"].max(), fixed["dt_crit"][:last_sound(fixed)].max()) * 1e6)
    ax.set_xlim(-0.02, max(1.0, 1.6 * fixed["t"][-1] * 1e3))
    ax.set_xlabel(r"time after the slide start $t - t_s$ (ms)")
    ax.set_ylabel(r"time step ($\mu$s)")
    ax.legend(fontsize=6.5, loc="upper right", ncol=2)
    ax.set_title(r"(b) stable step of the deformed mesh vs the step used (first ms)", fontsize=8)
    # (c) min det F
    ax = fig.add_subplot(gs[1, 1])
    for r, lab, col in ((fixed, "fixed step", "C3"), (adaptive, "step re-evaluated", "C0")):
        ax.plot(r["t"] * 1e3, np.clip(r["min_J"], 0, None), color=col, lw=1.0, label=lab + f" ({r['status']})")
    ax.set_xlabel(r"time after the slide start $t - t_s$ (ms)")
    ax.set_ylabel(r"$\min_e \det F$ (1)")
    ax.set_ylim(0, 1.02)
    ax.legend(fontsize=7)
    ax.set_title("(c) smallest det F of the mesh (clipped at 0)", fontsize=8)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.savefig(path, dpi=150)
    plt.close(fig)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--modulus", type=float, default=SMALLEST["modulus"], help="Pa")
    p.add_argument("--friction", type=float, nargs=2, default=SMALLEST["friction"], metavar=("MU_S", "MU_K"))
    p.add_argument("--depth", type=float, default=SMALLEST["depth"], help="indentation (m)")
    p.add_argument("--velocity", type=float, default=SMALLEST["velocity"], help="m/s")
    p.add_argument("--after", type=float, default=2.0e-3, help="s of sliding to run at most")
    p.add_argument("--adaptive", action="store_true", help="only the run with the step re-evaluated")
    p.add_argument("--fixed", action="store_true", help="only the run with the solver's fixed step")
    p.add_argument("--set", nargs="*", default=[], help="more config overrides key=value")
    p.add_argument("--sc-stiffness", type=float, default=1.0,
                   help="probe: self-contact penalty stiffness x this (the time step is kept)")
    p.add_argument("--sc-depth", type=float, default=0.0,
                   help="probe: self-contact detection depth (fraction of h_s; 0: the default)")
    p.add_argument("-o", "--out", default="blowup-8ms", help="folder of the npz files")
    p.add_argument("--figure", default="", help="write the figure there (runs both)")
    a = p.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    cfg = config_of(a.modulus, tuple(a.friction), a.depth, a.velocity, extra=a.set)
    res = {}
    for mode in ("fixed", "adaptive"):
        if (mode == "fixed" and a.adaptive and not a.figure) or (mode == "adaptive" and a.fixed and not a.figure):
            continue
        r = run(cfg, adaptive=mode == "adaptive", after=a.after, sc_stiffness=a.sc_stiffness, sc_depth=a.sc_depth)
        res[mode] = r
        if r["status"] == "inverted":
            print("  " + describe(r))
        np.savez(out / f"blowup_{mode}.npz", **{k: v for k, v in r.items() if k not in ("snaps",)})
    if a.figure:
        figure(res["fixed"], res["adaptive"], a.figure,
               title=f"E = {a.modulus * 1e-6:g} MPa, (mu_s, mu_k) = ({a.friction[0]:g}, {a.friction[1]:g}), "
                     f"indentation {a.depth * 1e3:g} mm, V = {a.velocity:g} m/s, h = "
                     f"{cfg.geometry.element_size_contact * 1e3:g} mm, safety {cfg.solver.safety_factor:g}")
        print("figure:", a.figure)
    return res


if __name__ == "__main__":
    main()
