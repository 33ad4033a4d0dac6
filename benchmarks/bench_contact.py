"""Contact overhead on the demo mesh: `python benchmarks/bench_contact.py`.

Prints element-cycles/s of the contact-free step and of the full sliding step (internal forces,
contact, friction, recording) on the demo mesh, one thread, median of 3, and their ratio
(issue target: >= 0.75).
"""
from detachwave.run.bench_contact import measure

if __name__ == "__main__":
    r = measure()
    print(f"demo mesh: {r['elements']} elements, {r['steps']} sliding steps")
    print(f"contact-free step : {r['contact_free_cycles_per_s'] / 1e6:6.1f} M element-cycles/s")
    print(f"full sliding step : {r['sliding_cycles_per_s'] / 1e6:6.1f} M element-cycles/s")
    print(f"ratio             : {r['ratio']:.2f}")
