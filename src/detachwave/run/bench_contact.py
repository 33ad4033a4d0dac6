"""Contact overhead on the demo mesh: element-cycles per second of the contact-free step against
the full sliding step (internal forces + contact + friction + frame recording), one thread.

The sliding measurement runs the demo's procedure through its sliding phase with the real frame
schedule; the contact-free one steps the same model with no constraints for the same number of
steps from the same state.
"""
from __future__ import annotations

import statistics
import time
from dataclasses import replace

import numpy as np


def measure(repeats: int = 3, sliding_steps: int = 3000) -> dict:
    import numba

    import detachwave as dw
    from detachwave.integrate.explicit import Explicit
    from detachwave.kernels import configure_threading
    from detachwave.kernels.step import P_B1, P_B2, P_STIFFNESS_DAMPING_TIME
    from detachwave.run.procedure import Run, run_loop
    from detachwave.run.setup import build

    configure_threading()                   # before numba launches its threads
    numba.set_num_threads(1)
    free, full = [], []
    for r in range(repeats):
        import tempfile
        config = dw.load_config()
        setup = build(config)
        with tempfile.TemporaryDirectory() as tmp:
            run = Run(setup, tmp)
            ig = setup.integrator
            ig.advance_to(setup.schedule.slide_start + setup.config.loading.ramp_time)   # indent + hold + ramp
            run.frame_index = int(np.ceil(ig.time / config.output.frame_interval))
            run.resumed = True
            end = ig.time + sliding_steps * ig.dt
            setup.schedule = replace(setup.schedule, end=end)
            steps0, t0 = ig.steps, time.perf_counter()
            run_loop(run)
            wall = time.perf_counter() - t0
            full.append(setup.mesh.n_elements * (ig.steps - steps0) / wall)
            run.finish("benchmark")
            bare = Explicit(setup.model, ig.dt, serial=True, bulk_viscosity=tuple(ig.par[[P_B1, P_B2]]),
                            stiffness_damping_time=float(ig.par[P_STIFFNESS_DAMPING_TIME]))
            bare.load_state({k: v for k, v in ig.state_arrays().items() if k not in ("status", "f_n", "f_t")} |
                            {"status": bare.status, "f_n": bare.f_n, "f_t": bare.f_t})
            bare.advance_to(np.inf, max_steps=2)
            t0 = time.perf_counter()
            bare.advance_to(np.inf, max_steps=sliding_steps)
            free.append(setup.mesh.n_elements * sliding_steps / (time.perf_counter() - t0))
    f, s = statistics.median(free), statistics.median(full)
    return dict(elements=setup.mesh.n_elements, steps=sliding_steps, contact_free_cycles_per_s=f,
                sliding_cycles_per_s=s, ratio=s / f)
