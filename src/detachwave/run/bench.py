"""Throughput of the Q4 step in element-cycles per second (elements x steps / wall s).

Each case: a block mesh of about N elements (aspect 4:1), a smooth velocity pulse (so the state is
not all zeros), ``steps`` steps of the full Neo-Hookean step (forces, bulk viscosity, hourglass,
predictor, update, energy bookkeeping), timed ``repeats`` times after a warm-up that compiles;
the median is reported. Threads: 1 uses the serial scatter assembly, more use the parallel
element pass + node gather (bit-identical forces).
"""
from __future__ import annotations

import json
import statistics
import time

import numpy as np


def _case(n_elements: int, threads: int):
    import numba

    from detachwave.integrate.explicit import Explicit
    from detachwave.kernels import configure_threading
    from detachwave.material import NeoHookean
    from detachwave.mesh.generate import block
    from detachwave.model import build_model

    configure_threading()                   # before numba launches its threads
    numba.set_num_threads(threads)
    ny = max(1, int(round(np.sqrt(n_elements / 4.0))))
    h = 0.01 / ny
    mesh = block(4 * ny * h, ny * h, h)
    model = build_model(mesh, NeoHookean.from_inputs(1.1e6, 1150.0, bulk_to_shear_ratio=20.0))
    ig = Explicit(model, 0.9 * model.stable_time_step(0.06), serial=threads == 1)
    X = mesh.nodes
    ig.v[:, 1] = 0.1 * np.exp(-((X[:, 0] - X[:, 0].mean()) ** 2 + (X[:, 1] - X[:, 1].mean()) ** 2) / (0.002 ** 2))
    ig.vn[:] = ig.v
    return mesh, ig


def run_benchmark(sizes, steps: int = 2000, threads=(1, 2), repeats: int = 3, case=None) -> list[dict]:
    """List of {elements, steps, threads, wall_s, element_cycles_per_s, compile_s, peak_rss_mib}
    (median wall). ``case(n_elements, threads) -> (mesh, integrator)`` builds a case (default:
    the Q4 block)."""
    import resource

    case = case or _case
    results = []
    for n in sizes:
        for th in threads:
            mesh, ig = case(n, th)
            t0 = time.perf_counter()
            ig.advance_to(np.inf, max_steps=2)           # compile (or load the cache) + warm up
            compile_s = time.perf_counter() - t0
            walls = []
            for _ in range(repeats):
                t0 = time.perf_counter()
                ig.advance_to(np.inf, max_steps=steps)
                walls.append(time.perf_counter() - t0)
            wall = statistics.median(walls)
            results.append(dict(elements=mesh.n_elements, steps=steps, threads=th, wall_s=wall,
                                element_cycles_per_s=mesh.n_elements * steps / wall, compile_s=compile_s,
                                peak_rss_mib=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024))
            del mesh, ig
    return results


def print_results(results: list[dict], as_json: bool = False) -> None:
    if as_json:
        print(json.dumps([{k: r[k] for k in ("elements", "steps", "threads", "wall_s", "element_cycles_per_s")}
                          for r in results], indent=1))
        return
    from rich.console import Console
    from rich.table import Table

    table = Table(title="Q4 step throughput (median of repeats, compile excluded)")
    for col in ("elements", "steps", "threads", "wall s", "Melement-cycles/s"):
        table.add_column(col, justify="right")
    for r in results:
        table.add_row(str(r["elements"]), str(r["steps"]), str(r["threads"]), f"{r['wall_s']:.3f}",
                      f"{r['element_cycles_per_s'] / 1e6:.1f}")
    Console().print(table)
