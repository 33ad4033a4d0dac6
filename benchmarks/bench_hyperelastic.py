"""Cost of the Mooney-Rivlin and Yeoh stress against the Neo-Hookean one, and their share of an
element pass and a step: `python benchmarks/bench_hyperelastic.py [--json] [--quick] [--repeats N]`; with `--accuracy` the
laws' max relative errors against the independent truths of tests/core/test_hyperelastic.py.

Stress alone: a tight, vectorizable loop over N points (structure of arrays, as the element
kernels' blocks) that forms J, J^(-1/3) (the kernels' branch-free ``inv_cbrt_poly``) and
b = F F^T from F, calls the stress and stores the in-plane Kirchhoff stress and psi. Variants:

    nh_inline   the Neo-Hookean lines of the Q4/H8 kernels as written today (the baseline)
    law0        detachwave.kernels.hyperelastic, law = NEO_HOOKEAN
    mr, yeoh    the same function with law = MOONEY_RIVLIN, YEOH

(the law's branch taken once outside the loop, a constant law inside: one SIMD loop per law,
as the module docstring of detachwave.kernels.hyperelastic asks of the element kernels).

Element pass and full step, per law (the laws wired into the kernels): the package's serial
element pass (kernels.elements.element_forces_scatter, with the law's coefficients, elements.law_coefficients) and the full
serial step of the integrator (forces, predictor, energy bookkeeping; Explicit.advance_to, the law
from the model's material) over a block mesh of about 40k Q4 and 27k H8 elements at a small random
deformation (|H| ~ 0.03, J - 1 ~ 1e-2: the SIMD path), for the Neo-Hookean law and for
Mooney-Rivlin (C10 = 0.3 mu, C01 = 0.2 mu) and Yeoh (C10 = 0.5 mu, C20 = -0.02 mu, C30 = 0.004 mu)
of the same mu0, K0. The issue's budget: each law at most 10 % over Neo-Hookean, in 2D and 3D.

All variants are timed in alternation (one run of each, repeated, the order rotated), so that a change of machine
load hits them alike, in CPU time of the calling thread (``time.thread_time``: one numba thread
runs in it), so that the time other jobs hold the core is not counted and short and long runs
compare (on a shared machine wall time penalises the longer runs, which are preempted more often);
the medians are reported, in ns per element-cycle (per stress evaluation), with the
element-cycles/s they make, and the ratios of each law to Neo-Hookean (of the medians and of the
minima). One thread (``numba.set_num_threads(1)``), after a warm-up that compiles or loads the cache.
"""
from __future__ import annotations

import dataclasses
import json
import statistics
import sys
import time

import numba
import numpy as np
from numba import njit

from detachwave.kernels import hyperelastic as hk
from detachwave.kernels.blocks import inv_cbrt_poly

_FM = {"contract"}


# ---------------------------------------------------------------------------------------------
# stress loops, 2D (plane strain)

@njit(cache=True, fastmath=_FM, error_model="numpy")
def _nh_inline_2d(F11, F12, F21, F22, mu, K, o0, o1, o2, o3, reps):
    for _ in range(reps):
        for k in range(F11.shape[0]):
            f11, f12, f21, f22 = F11[k], F12[k], F21[k], F22[k]
            J = f11 * f22 - f12 * f21
            c = inv_cbrt_poly(J)
            # the lines of q4.q4_element
            jm23 = c * c
            b11 = f11 * f11 + f12 * f12
            b22 = f21 * f21 + f22 * f22
            b12 = f11 * f21 + f12 * f22
            trb3 = (b11 + b22 + 1.0) * (1.0 / 3.0)
            p = K * J * (J - 1.0)
            o0[k] = mu * jm23 * (b11 - trb3) + p
            o1[k] = mu * jm23 * (b22 - trb3) + p
            o2[k] = mu * jm23 * b12
            o3[k] = 0.5 * mu * (jm23 * 3.0 * trb3 - 3.0) + 0.5 * K * (J - 1.0) * (J - 1.0)


@njit(cache=True, inline="always", fastmath=_FM, error_model="numpy")
def _law_loop_2d(law, cm, F11, F12, F21, F22, o0, o1, o2, o3, reps):
    for _ in range(reps):
        for k in range(F11.shape[0]):
            f11, f12, f21, f22 = F11[k], F12[k], F21[k], F22[k]
            J = f11 * f22 - f12 * f21
            c = inv_cbrt_poly(J)
            b11 = f11 * f11 + f12 * f12
            b22 = f21 * f21 + f22 * f22
            b12 = f11 * f21 + f12 * f22
            t11, t22, t33, t12, psi = hk.kirchhoff_2d(law, cm, J, c, b11, b22, b12)
            o0[k] = t11
            o1[k] = t22
            o2[k] = t12
            o3[k] = psi


@njit(cache=True, fastmath=_FM, error_model="numpy")
def _law_2d(law, cm, F11, F12, F21, F22, o0, o1, o2, o3, reps):
    """The law's branch hoisted out of the loop (a constant law in each copy: one SIMD loop per
    law), as the element kernels will call it."""
    if law == hk.MOONEY_RIVLIN:
        _law_loop_2d(hk.MOONEY_RIVLIN, cm, F11, F12, F21, F22, o0, o1, o2, o3, reps)
    elif law == hk.YEOH:
        _law_loop_2d(hk.YEOH, cm, F11, F12, F21, F22, o0, o1, o2, o3, reps)
    else:
        _law_loop_2d(hk.NEO_HOOKEAN, cm, F11, F12, F21, F22, o0, o1, o2, o3, reps)


# ---------------------------------------------------------------------------------------------
# stress loops, 3D

@njit(cache=True, inline="always", fastmath=_FM, error_model="numpy")
def _b3(F11, F12, F13, F21, F22, F23, F31, F32, F33, k):
    f11, f12, f13, f21, f22, f23 = F11[k], F12[k], F13[k], F21[k], F22[k], F23[k]
    f31, f32, f33 = F31[k], F32[k], F33[k]
    J = f11 * (f22 * f33 - f23 * f32) + f12 * (f23 * f31 - f21 * f33) + f13 * (f21 * f32 - f22 * f31)
    b11 = f11 * f11 + f12 * f12 + f13 * f13
    b22 = f21 * f21 + f22 * f22 + f23 * f23
    b33 = f31 * f31 + f32 * f32 + f33 * f33
    b12 = f11 * f21 + f12 * f22 + f13 * f23
    b13 = f11 * f31 + f12 * f32 + f13 * f33
    b23 = f21 * f31 + f22 * f32 + f23 * f33
    return J, b11, b22, b33, b12, b13, b23


@njit(cache=True, fastmath=_FM, error_model="numpy")
def _nh_inline_3d(F11, F12, F13, F21, F22, F23, F31, F32, F33, mu, K, o, reps):
    for _ in range(reps):
        for k in range(F11.shape[0]):
            J, b11, b22, b33, b12, b13, b23 = _b3(F11, F12, F13, F21, F22, F23, F31, F32, F33, k)
            c = inv_cbrt_poly(J)
            # the lines of h8._material
            jm23 = c * c
            trb3 = (b11 + b22 + b33) * (1.0 / 3.0)
            mj = mu * jm23
            pe = K * J * (J - 1.0)
            o[0, k] = mj * (b11 - trb3) + pe
            o[1, k] = mj * (b22 - trb3) + pe
            o[2, k] = mj * (b33 - trb3) + pe
            o[3, k] = mj * b12
            o[4, k] = mj * b13
            o[5, k] = mj * b23
            o[6, k] = 0.5 * mu * (jm23 * 3.0 * trb3 - 3.0) + 0.5 * K * (J - 1.0) * (J - 1.0)


@njit(cache=True, inline="always", fastmath=_FM, error_model="numpy")
def _law_loop_3d(law, cm, F11, F12, F13, F21, F22, F23, F31, F32, F33, o, reps):
    for _ in range(reps):
        for k in range(F11.shape[0]):
            J, b11, b22, b33, b12, b13, b23 = _b3(F11, F12, F13, F21, F22, F23, F31, F32, F33, k)
            c = inv_cbrt_poly(J)
            r = hk.kirchhoff_3d(law, cm, J, c, b11, b22, b33, b12, b13, b23)
            o[0, k] = r[0]
            o[1, k] = r[1]
            o[2, k] = r[2]
            o[3, k] = r[3]
            o[4, k] = r[4]
            o[5, k] = r[5]
            o[6, k] = r[6]


@njit(cache=True, fastmath=_FM, error_model="numpy")
def _law_3d(law, cm, F11, F12, F13, F21, F22, F23, F31, F32, F33, o, reps):
    """As :func:`_law_2d`: the law's branch hoisted out of the loop."""
    if law == hk.MOONEY_RIVLIN:
        _law_loop_3d(hk.MOONEY_RIVLIN, cm, F11, F12, F13, F21, F22, F23, F31, F32, F33, o, reps)
    elif law == hk.YEOH:
        _law_loop_3d(hk.YEOH, cm, F11, F12, F13, F21, F22, F23, F31, F32, F33, o, reps)
    else:
        _law_loop_3d(hk.NEO_HOOKEAN, cm, F11, F12, F13, F21, F22, F23, F31, F32, F33, o, reps)


# ---------------------------------------------------------------------------------------------

def _stress_cases(n: int, reps: int):
    """{name: zero-argument callable running ``reps`` passes over n points} for 2D and 3D."""
    rng = np.random.default_rng(0)
    mu, K = 0.76e6, 15.2e6
    cms = {"law0": (hk.NEO_HOOKEAN, (0.5 * mu, 0.0, 0.0, 0.0, K)),
           "mr": (hk.MOONEY_RIVLIN, (0.30e6, 0.08e6, 0.0, 0.0, K)),
           "yeoh": (hk.YEOH, (0.38e6, 0.0, -0.02e6, 0.004e6, K))}
    F2 = [np.ascontiguousarray(x) for x in (np.eye(2).reshape(4, 1) + 0.05 * rng.standard_normal((4, n)))]
    o2 = [np.empty(n) for _ in range(4)]
    F3 = [np.ascontiguousarray(x) for x in (np.eye(3).reshape(9, 1) + 0.05 * rng.standard_normal((9, n)))]
    o3 = np.empty((7, n))
    cases = {"2d nh_inline": lambda: _nh_inline_2d(*F2, mu, K, *o2, reps)}
    for name, (law, cm) in cms.items():
        cases[f"2d {name}"] = (lambda law=law, cm=cm: _law_2d(law, cm, *F2, *o2, reps))
    cases["3d nh_inline"] = lambda: _nh_inline_3d(*F3, mu, K, o3, reps)
    for name, (law, cm) in cms.items():
        cases[f"3d {name}"] = (lambda law=law, cm=cm: _law_3d(law, cm, *F3, o3, reps))
    return cases


def _law_materials(mu: float, K: float, rho: float) -> dict:
    """The three laws with the same small-strain moduli mu0 = mu, K0 = K."""
    from detachwave.material import MooneyRivlin, NeoHookean, Yeoh
    d1 = 2.0 / K
    return {"nh": NeoHookean(shear_modulus=mu, bulk_modulus=K, density=rho),
            "mr": MooneyRivlin(c10=0.3 * mu, c01=0.2 * mu, d1=d1, density=rho),
            "yeoh": Yeoh(c10=0.5 * mu, c20=-0.02 * mu, c30=0.004 * mu, d1=d1, density=rho)}


def _element_cases(n2: int, n3: int, steps: int):
    """The serial element pass and the full serial step per element, Q4 and H8, per law."""
    from detachwave.integrate.explicit import Explicit
    from detachwave.kernels import elements
    from detachwave.material import NeoHookean
    from detachwave.mesh.generate import block
    from detachwave.mesh.generate3d import block3d
    from detachwave.model import build_model

    base = NeoHookean.from_inputs(1.1e6, 1150.0, bulk_to_shear_ratio=20.0)
    laws = _law_materials(base.shear_modulus, base.bulk_modulus, base.density)
    cases, sizes = {}, {}
    ny = max(1, int(round(np.sqrt(n2 / 4.0))))
    nz = max(1, int(round((n3 / 4.0) ** (1 / 3))))
    for dim, mesh in ((2, block(4 * ny * 1e-3, ny * 1e-3, 1e-3)),
                      (3, block3d(2 * nz * 1e-3, 2 * nz * 1e-3, nz * 1e-3, 1e-3))):
        tag = "q4" if dim == 2 else "h8"
        sizes[tag] = mesh.n_elements
        for name, mat in laws.items():
            model = build_model(mesh, mat)
            ig = Explicit(model, 0.5 * model.stable_time_step(0.06), serial=True)
            rng = np.random.default_rng(1)
            ig.u[:] = 0.02e-3 * rng.standard_normal(ig.u.shape)       # |H| ~ 0.03: J - 1 ~ 1e-2
            ig.v[:] = 0.01 * rng.standard_normal(ig.v.shape)
            ig.vn[:] = ig.v
            cd = mat.wave_speeds().longitudinal
            args = (ig.u, ig.v, ig.conn, ig.geo, mat.shear_modulus, mat.bulk_modulus, mat.density, cd, 0.06, 1.2,
                    0.0, ig.dt, False, ig.f_int, ig.vis, ig.J_el, ig.e_strain, ig.e_hg, ig.e_vd, ig.prony, ig.ppar,
                    ig.dt, ig.rubber_coefficients())

            def passes(args=args):
                for _ in range(steps):
                    elements.element_forces_scatter(*args)

            cases[f"{tag} {name} element pass"] = passes
            cases[f"{tag} {name} full step"] = (lambda ig=ig: ig.advance_to(np.inf, max_steps=steps))
    return cases, sizes


def run(quick: bool = False, repeats: int | None = None) -> dict:
    numba.set_num_threads(1)
    n, reps, steps, default = (4096, 200, 10, 5) if quick else (4096, 1000, 40, 11)
    repeats = repeats or default
    stress = _stress_cases(n, reps)
    elems, sizes = _element_cases(40_000, 27_000, steps)
    per = {k: n * reps for k in stress}
    per.update({k: sizes[k[:2]] * steps for k in elems})
    cases = {**stress, **elems}
    for f in cases.values():                # compile / load the cache, warm up
        f()
    times = {k: [] for k in cases}
    keys = list(cases)
    for r in range(repeats):                # alternating runs, the order rotated every repeat (no case
        for k in keys[r % len(keys):] + keys[:r % len(keys)]:      # always runs after the same one)
            t0 = time.thread_time()         # CPU time of this thread: not the time other jobs hold the core
            cases[k]()
            times[k].append((time.thread_time() - t0) / per[k] * 1e9)
    med = {k: statistics.median(v) for k, v in times.items()}
    low = {k: min(v) for k, v in times.items()}
    out = {"ns_per_element": med, "min_ns": low, "max_ns": {k: max(v) for k, v in times.items()},
           "element_cycles_per_s": {k: 1e9 / v for k, v in med.items() if k[:2] in ("q4", "h8")},
           "elements": sizes, "points": n, "repeats": repeats, "steps": steps}
    # the ratios from the medians and, on a shared machine where other jobs take the cores in
    # turn, from the fastest runs (the least disturbed)
    for key, t in (("ratios", med), ("ratios_of_minima", low)):
        ratios = {}
        for d, tag in (("2d", "q4"), ("3d", "h8")):
            base = t[f"{d} nh_inline"]
            for law in ("law0", "mr", "yeoh"):
                ratios[f"{d} stress {law} / nh_inline"] = t[f"{d} {law}"] / base
            for what in ("element pass", "full step"):
                for law in ("mr", "yeoh"):
                    ratios[f"{tag} {law} / nh {what}"] = t[f"{tag} {law} {what}"] / t[f"{tag} nh {what}"]
        out[key] = ratios
    return out


# ---------------------------------------------------------------------------------------------
# accuracy figures (the quantities tests/core/test_hyperelastic.py asserts, as numbers)

def accuracy() -> dict:
    """Max relative errors of the laws against their independent truths (see the tests)."""
    from scipy.optimize import brentq

    from detachwave.material.hyperelastic import MooneyRivlin, Yeoh, kernel_law, neo_hookean_coefficients
    from detachwave.material.neo_hookean import NeoHookean

    rho = 1150.0
    laws = {"mooney_rivlin": MooneyRivlin(0.30e6, 0.08e6, 2.0 / (20 * 0.76e6), rho),
            "yeoh": Yeoh(0.30e6, -0.03e6, 0.006e6, 2.0 / (20 * 0.60e6), rho)}
    rng = np.random.default_rng(7)

    def rand_F(plane):
        while True:
            F = np.eye(3) + 0.3 * rng.standard_normal((3, 3))
            if plane:
                F[2, :2] = F[:2, 2] = 0.0
                F[2, 2] = 1.0
            if 0.7 <= np.linalg.det(F) <= 1.4:
                return F

    def compiled(mat, F, plane):
        law, cm = kernel_law(mat)
        if plane:
            t = hk.stress_2d(law, cm, F[None, :2, :2].copy())[0][0]
            return np.array([[t[0], t[3], 0], [t[3], t[1], 0], [0, 0, t[2]]])
        t = hk.stress_3d(law, cm, F[None].copy())[0][0]
        return np.array([[t[0], t[3], t[4]], [t[3], t[1], t[5]], [t[4], t[5], t[2]]])

    res = {}
    for name, mat in laws.items():
        cs = cd = cp = 0.0
        for plane in (False, True):
            for _ in range(100):
                F = rand_F(plane)
                P = mat.first_piola(F)
                s = np.abs(P).max()
                d1 = np.zeros((3, 3))
                d2 = np.zeros((3, 3))
                for i in range(3):
                    for j in range(3):
                        E = np.zeros((3, 3))
                        E[i, j] = 1.0
                        d1[i, j] = mat.strain_energy(F + 1e-30j * E).imag / 1e-30
                        d2[i, j] = (mat.strain_energy(F + 1e-5 * E) - mat.strain_energy(F - 1e-5 * E)) / 2e-5
                cs = max(cs, np.abs(P - d1).max() / s)
                cd = max(cd, np.abs(P - d2).max() / s)
                tau = mat.kirchhoff_stress(F)
                # in ulps of the stress scale max|tau| + K0 (one ulp of J moves the pressure by eps K0)
                cp = max(cp, np.abs(compiled(mat, F, plane) - tau).max() / (np.abs(tau).max() + mat.bulk_modulus))
        res[f"{name}: P vs complex step"] = cs
        res[f"{name}: P vs central differences (h = 1e-5)"] = cd
        res[f"{name}: compiled vs Python (in eps of max|tau| + K0)"] = cp / np.finfo(float).eps
        # tangent at I
        mu0, K0 = mat.shear_modulus, mat.bulk_modulus
        d = np.eye(3)
        ref = (K0 * np.einsum("ij,kl->ijkl", d, d) + mu0 * (np.einsum("ik,jl->ijkl", d, d)
               + np.einsum("il,jk->ijkl", d, d) - 2 / 3 * np.einsum("ij,kl->ijkl", d, d)))
        A = np.zeros((3, 3, 3, 3))
        for k in range(3):
            for L in range(3):
                E = np.zeros((3, 3))
                E[k, L] = 1e-6
                A[:, :, k, L] = (mat.first_piola(d + E) - mat.first_piola(d - E)) / 2e-6
        res[f"{name}: tangent at I vs isotropic (mu0, K0), / K0"] = np.abs(A - ref).max() / K0
        # uniaxial, K0/mu0 = 1e5, and simple shear
        m = dataclasses.replace(mat, d1=2.0 / (1e5 * mu0))
        worst = 0.0
        for lam in (0.5, 0.8, 1.2, 2.0, 3.0):
            def P22(t):
                F = np.diag([lam, t, t])
                return m.kirchhoff_stress(F) @ np.linalg.inv(F).T
            t = brentq(lambda t: P22(t)[1, 1], 0.5 * lam ** -0.5, 2 * lam ** -0.5, xtol=1e-15, rtol=1e-15)
            got = P22(t)[0, 0]
            if name == "mooney_rivlin":
                ex = 2 * (lam - lam ** -2) * (m.c10 + m.c01 / lam)
            else:
                x = lam ** 2 + 2 / lam - 3
                ex = 2 * (lam - lam ** -2) * (m.c10 + 2 * m.c20 * x + 3 * m.c30 * x * x)
            worst = max(worst, abs(got / ex - 1))
        res[f"{name}: uniaxial vs incompressible closed form, K0/mu0 = 1e5"] = worst
        worst = 0.0
        for g in (0.05, 0.4, 1.0, 2.5):
            F = np.eye(3)
            F[0, 1] = g
            ex = (2 * (mat.c10 + mat.c01) * g if name == "mooney_rivlin"
                  else 2 * g * (mat.c10 + 2 * mat.c20 * g ** 2 + 3 * mat.c30 * g ** 4))
            for tau in (mat.kirchhoff_stress(F), compiled(mat, F, True), compiled(mat, F, False)):
                worst = max(worst, abs(tau[0, 1] / ex - 1))
        res[f"{name}: simple shear vs closed form"] = worst
    # Neo-Hookean limit
    nh = NeoHookean.from_inputs(1.1e6, rho, bulk_to_shear_ratio=20.0)
    c10, d1 = neo_hookean_coefficients(nh)
    worst = 0.0
    for m in (MooneyRivlin(c10, 0.0, d1, rho), Yeoh(c10, 0.0, 0.0, d1, rho)):
        for plane in (False, True):
            for _ in range(100):
                F = rand_F(plane)
                ref = nh.kirchhoff_stress(F)
                s = np.abs(ref).max()
                worst = max(worst, np.abs(m.kirchhoff_stress(F) - ref).max() / (s + nh.bulk_modulus),
                            np.abs(compiled(m, F, plane) - ref).max() / (s + nh.bulk_modulus))
    res["Neo-Hookean limit (Python and compiled) vs NeoHookean, in eps of max|tau| + K"] = worst / np.finfo(float).eps
    return res


def main(argv) -> None:
    if "--accuracy" in argv:
        for k, v in accuracy().items():
            print(f"  {k:66s} {v:.3g}")
        return
    repeats = int(argv[argv.index("--repeats") + 1]) if "--repeats" in argv else None
    res = run(quick="--quick" in argv, repeats=repeats)
    if "--json" in argv:
        print(json.dumps(res, indent=2))
        return
    print(f"CPU ns per element-cycle / per stress evaluation (median of {res['repeats']} alternating runs, 1 thread; "
          f"{res['points']} points, Q4 {res['elements']['q4']} and H8 {res['elements']['h8']} elements, "
          f"{res['steps']} steps a run)")
    for k, v in res["ns_per_element"].items():
        rate = res["element_cycles_per_s"].get(k)
        extra = f"   {rate / 1e6:6.2f} M element-cycles/s" if rate else ""
        print(f"  {k:24s} {v:9.2f}   [min {res['min_ns'][k]:.2f}, max {res['max_ns'][k]:.2f}]{extra}")
    print("ratios: of the medians, of the minima")
    for k, v in res["ratios"].items():
        print(f"  {k:44s} {v:7.3f} {res['ratios_of_minima'][k]:7.3f}")


if __name__ == "__main__":
    main(sys.argv[1:])
