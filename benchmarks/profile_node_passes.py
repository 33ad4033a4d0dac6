"""Share of the node passes in the Q4 step: `python benchmarks/profile_node_passes.py [--elements 160000] [--steps 200]`.

Times the whole step of the benchmark's block (``detachwave.run.bench``, one thread) and, on the
same arrays, the predictor, the position update and the zeroing of f_int alone, per step (ms).
Their sum over the step's time bounds what fusing the node passes can save.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from detachwave.kernels import step as S
from detachwave.run.bench import _case


def per_step(fn, steps: int) -> float:
    t0 = time.perf_counter()
    for _ in range(steps):
        fn()
    return (time.perf_counter() - t0) / steps


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--elements", type=int, default=160000)
    ap.add_argument("--steps", type=int, default=200)
    a = ap.parse_args()
    mesh, ig = _case(a.elements, 1)
    ig.advance_to(np.inf, max_steps=2)                       # compile / load the cache
    t0 = time.perf_counter()
    ig.advance_to(np.inf, max_steps=a.steps)
    full = (time.perf_counter() - t0) / a.steps
    f, vn, u, mass, none = np.zeros_like(ig.u), ig.vn.copy(), ig.u.copy(), ig.model.mass, np.zeros((0, 2))
    S._predict(f, none, mass, ig.v, vn, 1e-8, 0.0)
    S._move(u, vn, 1e-8)
    pred = per_step(lambda: S._predict(f, none, mass, ig.v, vn, 1e-8, 0.0), a.steps)
    move = per_step(lambda: S._move(u, vn, 1e-8), a.steps)
    zero = per_step(lambda: f.fill(0.0), a.steps)
    print(f"{mesh.n_elements} elements, {mesh.nodes.shape[0]} nodes: step {full * 1e3:.2f} ms "
          f"({mesh.n_elements / full / 1e6:.1f} M element-cycles/s); predictor {pred * 1e3:.3f} ms, "
          f"update {move * 1e3:.3f} ms, zeroing {zero * 1e3:.3f} ms: {100 * (pred + move + zero) / full:.1f} % of the step")
