"""Q4 step throughput: `python benchmarks/bench_q4.py [--json]` (same as `detachwave bench`).

Prints elements, steps, threads, wall time and element-cycles per second (median of 3 runs,
compile time apart) on block meshes of about 10k, 40k and 160k elements for 1 and 2 threads.
"""
import sys

from detachwave.run.bench import print_results, run_benchmark

if __name__ == "__main__":
    print_results(run_benchmark([10_000, 40_000, 160_000], steps=2000, threads=(1, 2), repeats=3),
                  as_json="--json" in sys.argv)
