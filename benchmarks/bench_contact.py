"""Contact overhead on the demo mesh: `python benchmarks/bench_contact.py`.

Prints element-cycles/s of the contact-free step and of the full sliding step (internal forces,
contact, friction, recording) on the demo mesh, one thread, median of 3, and their ratio
(issue target: >= 0.75).

`python benchmarks/bench_contact.py --self-contact [--repeats 7] [--steps 2000] [--set key=value ...]`
instead measures the cost of the free surface's self-contact in the sliding step: one run to
1 ms into sliding (self-contact on), then from that same state, alternately with self-contact on
and off, the step loop driven frame by frame as in a run (``advance_to`` per frame interval), one
thread. Prints the medians and ranges of element-cycles/s and of the on/off ratio of each pair
(issue target: >= 0.85). The default body is the truncated cap (geometry.kind = half_disk_cap);
`--set geometry.kind=half_disk` measures the full half-disk.
"""
import argparse
import statistics
import time


def self_contact_cost(overrides, repeats=7, steps=2000) -> dict:
    import numba

    import detachwave as dw
    from detachwave.kernels.self_contact import SelfContact
    from detachwave.run.setup import build

    from detachwave.kernels import configure_threading

    configure_threading()                   # before numba launches its threads
    numba.set_num_threads(1)
    config = dw.load_config(overrides=["geometry.kind=half_disk_cap", *overrides])
    setup = build(config)
    ig = setup.integrator
    on, off = ig.self_contact, SelfContact.off(setup.mesh.dim)
    ig.advance_to(setup.schedule.slide_start + config.loading.ramp_time + 1e-3)
    state = {k: v.copy() for k, v in ig.state_arrays().items()}
    frame = config.output.frame_interval
    rates = {"on": [], "off": []}
    for r in range(repeats):
        for name in (("on", "off") if r % 2 == 0 else ("off", "on")):
            ig.set_self_contact(on if name == "on" else off)
            ig.load_state(state if name == "on" else {k: v for k, v in state.items() if k not in ("sc_p", "sc_state")})
            ig.advance_to(ig.time + frame)                 # first call of the pair: not timed
            n0, t0 = ig.steps, time.perf_counter()
            while ig.steps - n0 < steps:
                ig.advance_to(ig.time + frame)
            rates[name].append(setup.mesh.n_elements * (ig.steps - n0) / (time.perf_counter() - t0))
    ratios = [a / b for a, b in zip(rates["on"], rates["off"])]
    from detachwave.kernels.self_contact import S_BUILDS, S_NIDX, S_NSL
    return dict(elements=setup.mesh.n_elements, surface_nodes=int(on.nodes.size), steps=steps,
                on=rates["on"], off=rates["off"], ratios=ratios, builds=float(on.state[S_BUILDS]),
                candidates=int(on.state[S_NIDX]), slaves_with_candidates=int(on.state[S_NSL]),
                dt=ig.dt, stable=setup.stable_step, penalty_step=setup.penalty_step)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--self-contact", action="store_true")
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--set", action="append", default=[])
    a = ap.parse_args()
    if not a.self_contact:
        from detachwave.run.bench_contact import measure
        r = measure()
        print(f"demo mesh: {r['elements']} elements, {r['steps']} sliding steps")
        print(f"contact-free step : {r['contact_free_cycles_per_s'] / 1e6:6.1f} M element-cycles/s")
        print(f"full sliding step : {r['sliding_cycles_per_s'] / 1e6:6.1f} M element-cycles/s")
        print(f"ratio             : {r['ratio']:.2f}")
        return
    r = self_contact_cost(a.set, a.repeats, a.steps)
    med = {k: statistics.median(r[k]) for k in ("on", "off", "ratios")}
    print(f"{r['elements']} elements, {r['surface_nodes']} surface nodes, {r['steps']} sliding steps x "
          f"{a.repeats} alternated pairs, {r['builds']:.0f} candidate-list builds in all")
    print(f"candidate list at the end: {r['candidates']} pairs, {r['slaves_with_candidates']} slaves with candidates")
    print(f"time step {r['dt']:.4g} s (elastic stable step {r['stable']:.4g} s, with the penalty springs "
          f"{r['penalty_step']:.4g} s)")
    for k in ("off", "on"):
        print(f"self-contact {k:3s}: median {med[k] / 1e6:6.2f} M element-cycles/s, range "
              f"{min(r[k]) / 1e6:.2f}-{max(r[k]) / 1e6:.2f}")
    print(f"on/off ratio per pair: median {med['ratios']:.3f}, range {min(r['ratios']):.3f}-{max(r['ratios']):.3f}")


if __name__ == "__main__":
    main()
