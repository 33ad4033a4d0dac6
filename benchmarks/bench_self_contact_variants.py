"""Self-contact search settings against each other, from one sliding state:
`python benchmarks/bench_self_contact_variants.py [--set key=value ...] [--state FILE] SMOOTH:MARGIN ...`

One run to 1 ms into sliding (self-contact on; `--state FILE` keeps that state in a .npz and
reuses it next time), then, alternately in each of three rounds (the order reversed every other
round), the step loop without self-contact and with it at each setting: ``SMOOTH`` the smooth-pair
angle as a fraction of 90 degrees (``kernels.self_contact.SMOOTH``), ``MARGIN`` the Verlet margin
in median surface element sizes (``MARGIN``), 400 steps each, driven frame by frame as in a run, one
thread. Prints per setting the median and range of the on/off throughput ratio over the rounds,
the candidate-list builds per step and the list's size. The default body is the full hemisphere
at h = 0.4 mm (189,736 H8, docs/numerics.md):

    python benchmarks/bench_self_contact_variants.py 0.5:0.75 0.2:0.75 0.2:1.25
"""
import argparse
import os
import statistics
import time


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("variants", nargs="+", help="SMOOTH:MARGIN, e.g. 0.2:0.75")
    ap.add_argument("--set", action="append", default=[])
    ap.add_argument("--state", default=None, help=".npz of the sliding state (written if absent)")
    ap.add_argument("--steps", type=int, default=400)
    a = ap.parse_args()

    import numba
    import numpy as np

    from detachwave.kernels import configure_threading

    configure_threading()
    import detachwave as dw
    from detachwave.kernels import self_contact as SC
    from detachwave.run.setup import build

    config = dw.load_config(overrides=["geometry.kind=hemisphere", "geometry.element_size_contact=4e-4", *a.set])
    setup = build(config)
    ig = setup.integrator
    on, off = ig.self_contact, SC.SelfContact.off(setup.mesh.dim)
    if a.state and os.path.exists(a.state):
        ig.load_state(dict(np.load(a.state)))
    else:
        ig.advance_to(setup.schedule.slide_start + config.loading.ramp_time + 1e-3)
        if a.state:
            np.savez(a.state, **ig.state_arrays())
    numba.set_num_threads(1)
    state = {k: v.copy() for k, v in ig.state_arrays().items()}
    h = on.par[SC.C_MARGIN] / SC.MARGIN                    # the median surface element size
    frame = config.output.frame_interval
    names = ["off", *a.variants]
    rates = {k: [] for k in names}
    builds = {k: [] for k in a.variants}
    size = {}
    for r in range(3):
        for name in (names if r % 2 == 0 else names[::-1]):
            if name == "off":
                ig.set_self_contact(off)
                ig.load_state({k: v for k, v in state.items() if k not in ("sc_p", "sc_state")})
            else:
                smooth, margin = (float(x) for x in name.split(":"))
                on.par[SC.C_SMOOTH], on.par[SC.C_MARGIN] = smooth, margin * h
                ig.set_self_contact(on)
                ig.load_state(state)
            ig.advance_to(ig.time + frame)                   # the first call: not timed
            b0, n0, t0 = on.state[SC.S_BUILDS], ig.steps, time.perf_counter()
            while ig.steps - n0 < a.steps:
                ig.advance_to(ig.time + frame)
            rates[name].append(setup.mesh.n_elements * (ig.steps - n0) / (time.perf_counter() - t0))
            if name != "off":
                builds[name].append((on.state[SC.S_BUILDS] - b0) / (ig.steps - n0))
                size[name] = int(on.state[SC.S_NIDX])
    print(f"{setup.mesh.n_elements} elements, {on.nodes.size} surface nodes, {a.steps} steps x 3 rounds; "
          f"off: median {statistics.median(rates['off']) / 1e6:.2f} M element-cycles/s")
    for v in a.variants:
        ratios = [x / y for x, y in zip(rates[v], rates["off"])]
        print(f"SMOOTH:MARGIN {v}: on/off median {statistics.median(ratios):.3f} (range {min(ratios):.3f}-"
              f"{max(ratios):.3f}), {statistics.median(builds[v]):.3f} builds per step, list {size[v]} pairs")


if __name__ == "__main__":
    main()
