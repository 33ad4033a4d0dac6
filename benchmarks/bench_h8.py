"""H8 step throughput: `python benchmarks/bench_h8.py [--sizes 50000,200000,800000] [--steps 200]
[--threads 1,2] [--json]`.

Element-cycles per second (elements x steps / wall s) of the full 3D step (H8 forces with bulk
viscosity and hourglass, predictor, update, energy bookkeeping) on cube-shaped 3D blocks, median of
3 timings after a warm-up that compiles; 1 thread uses the serial scatter, more the parallel
element pass + node gather (bit-identical forces). Also prints the peak resident memory.
"""
from __future__ import annotations

import argparse
import json

import numpy as np

import detachwave.run.bench as q4_bench


def _case(n_elements: int, threads: int):
    import numba

    from detachwave.integrate.explicit import Explicit
    from detachwave.material import NeoHookean
    from detachwave.mesh.generate3d import block3d
    from detachwave.model import build_model

    from detachwave.kernels import configure_threading

    configure_threading()                   # before numba launches its threads
    numba.set_num_threads(threads)
    n = max(2, int(round((n_elements / 4.0) ** (1.0 / 3.0))))        # 4n x n x n block
    h = 0.01 / n
    mesh = block3d(4 * n * h, n * h, n * h, h)
    model = build_model(mesh, NeoHookean.from_inputs(1.1e6, 1150.0, bulk_to_shear_ratio=20.0))
    ig = Explicit(model, 0.9 * model.stable_time_step(0.06), serial=threads == 1)
    X = mesh.nodes - mesh.nodes.mean(axis=0)
    ig.v[:, 2] = 0.1 * np.exp(-np.sum(X ** 2, axis=1) / 0.002 ** 2)
    ig.vn[:] = ig.v
    return mesh, ig


def run_benchmark(sizes, steps: int = 200, threads=(1, 2), repeats: int = 3) -> list[dict]:
    """The Q4 benchmark's timing loop (detachwave.run.bench) on H8 blocks."""
    return q4_bench.run_benchmark(sizes, steps, threads, repeats, case=_case)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="50000,200000,800000")
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    res = run_benchmark([int(s) for s in a.sizes.split(",")], a.steps, [int(t) for t in a.threads.split(",")])
    if a.json:
        print(json.dumps(res, indent=1))
        return
    print(f"{'elements':>9} {'steps':>6} {'thr':>4} {'wall s':>8} {'Mel-cyc/s':>10} {'peak MiB':>9}")
    for r in res:
        print(f"{r['elements']:>9} {r['steps']:>6} {r['threads']:>4} {r['wall_s']:>8.3f} "
              f"{r['element_cycles_per_s'] / 1e6:>10.2f} {r['peak_rss_mib']:>9.0f}")


if __name__ == "__main__":
    main()
