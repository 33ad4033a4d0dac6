"""Q4 step throughput: `python benchmarks/bench_q4.py [--sizes 10000,40000,160000] [--steps 2000]
[--threads 1,2] [--repeats 3] [--json]` (the defaults are those of `detachwave bench`).

Prints elements, steps, threads, wall time and element-cycles per second (median of the repeats,
compile time apart) on block meshes of about the given numbers of elements; 1 thread runs the
serial scatter assembly, more the parallel element pass + node gather (bit-identical forces).
"""
import argparse

from detachwave.run.bench import print_results, run_benchmark

if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="10000,40000,160000")
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    print_results(run_benchmark([int(s) for s in a.sizes.split(",")], steps=a.steps,
                                threads=[int(t) for t in a.threads.split(",")], repeats=a.repeats),
                  as_json=a.json)
