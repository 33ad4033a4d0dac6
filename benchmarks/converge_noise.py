"""The round-off noise of a convergence study's level (detachwave.sweep.noise):

    NUMBA_NUM_THREADS=1 python benchmarks/converge_noise.py STUDY --level K -o DIR [--seeds 3] [--first-seed 1]
    python benchmarks/converge_noise.py STUDY -o DIR --summary

Reruns level K of the finished ``detachwave converge`` folder STUDY on its own mesh with the nodes
on none of its named sets moved by at most 1e-9 of the body's extent (``--amplitude`` in m to
change it), one run folder per level and seed under DIR (``level<K>-seed<S>``), and appends each
run's quantities (those of converge.csv) to DIR/rows.jsonl; ``--seeds 0 --check`` (or ``--check`` with seeds) first reruns
the unperturbed mesh, which must reproduce the level's numbers exactly. Two processes may share
DIR with different levels or seeds. The summary prints, per level and quantity, the level's value,
the band of the level and its seeds, and the change to the study's next finer level.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from detachwave.sweep import noise

# `detachwave converge ... --resume --noise-seeds N` does the same for the two finest levels and
# puts the bands in converge.md; this script runs any level, and seed 0 (--check).


def _fmt(x: float) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{x:.6g}"


def summary(study: Path, out: Path) -> None:
    table = noise.noise_table(study, out)
    if table.empty:
        print(f"{out / noise.ROWS}: no rows yet")
        return
    print("| level | quantity | level value | band (level and seeds) | runs | spread | change to finer |")
    print("|---|---|---|---|---|---|---|")
    for r in table.itertuples():
        absolute = r.quantity == "slip_fraction_in_contact"
        pct = (lambda x: _fmt(x)) if absolute else (lambda x: "-" if not math.isfinite(x) else f"{100 * x:+.1f} %")
        print(f"| {r.level} | {r.quantity} | {_fmt(r.level_value)} | {_fmt(r.min)} .. {_fmt(r.max)} | {r.runs} "
              f"| {pct(r.spread).lstrip('+')} | {pct(r.change_to_finer)} |")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("study", type=Path, help="a finished `detachwave converge` folder")
    ap.add_argument("-o", "--out", type=Path, required=True, help="folder of the seeds' runs and rows.jsonl")
    ap.add_argument("--level", type=int, default=0, help="level of the study (0 = coarsest)")
    ap.add_argument("--seeds", type=int, default=3, help="perturbed runs")
    ap.add_argument("--first-seed", type=int, default=1)
    ap.add_argument("--amplitude", type=float, default=None, help="largest node move per coordinate, m")
    ap.add_argument("--check", action="store_true", help="first rerun the unperturbed mesh (seed 0)")
    ap.add_argument("--summary", action="store_true", help="only print the table of rows.jsonl")
    a = ap.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    if not a.summary:
        seeds = ([0] if a.check else []) + list(range(a.first_seed, a.first_seed + a.seeds))
        for seed in seeds:
            row = noise.run_seed(a.study, a.level, seed, a.out, amplitude=a.amplitude)
            noise.append_row(a.out, row)
            line = (f"level {a.level} seed {seed}: onset {_fmt(row['onset_time'])} s, forward median "
                    f"{_fmt(row['forward_speed_median'])} m/s, Ft/Fn {_fmt(row['ft_fn_mean'])}, "
                    f"crossings {_fmt(row['front_frequency'])} Hz")
            if seed == 0:
                differ = noise.compare_to_level(a.study, row)
                line += "; reproduces the level" if not differ else f"; DIFFERS from the level in {differ}"
            print(line, flush=True)
    summary(a.study, a.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
