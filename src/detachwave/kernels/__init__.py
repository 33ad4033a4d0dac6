"""Compiled (numba) kernels and their NumPy reference twins.

Threading: numba's default OpenMP layer spin-waits, which made 2 threads far slower than 1 on a
busy 2-vCPU machine; the workqueue layer (or OpenMP with a passive wait policy) does not. These
defaults apply only when the user has not chosen a layer, and are set by :func:`configure_threading`
(not on import): the integrator (:class:`detachwave.integrate.explicit.Explicit`) calls it when it
is built, before its first parallel kernel runs (numba picks its threading layer at the first
parallel launch).

Cache: numba's ``cache=True`` keys a function's cache on its own source file only, so a kernel that
inlines code from another module (``step.advance`` calls ``q4``) would keep running stale machine
code after that module changes. The cache therefore lives in a folder named by a hash of all the
kernel sources and the numba version (unless NUMBA_CACHE_DIR is set).
"""
import hashlib
import os
from pathlib import Path


def configure_threading() -> None:
    """numba's threading layer: OpenMP (then workqueue, then TBB) with OpenMP's passive wait policy,
    unless the user set NUMBA_THREADING_LAYER / NUMBA_THREADING_LAYER_PRIORITY / OMP_WAIT_POLICY
    (also in the environment, for child processes). No effect once numba has launched its threads.
    OpenMP, not workqueue: workqueue's per-launch cost (two launches a step) made the 2-thread Q4
    step ~25 % slower (bench_q4 40k, 2 threads: 25 vs 19 M element-cycles/s, load 2)."""
    import numba

    if "NUMBA_THREADING_LAYER" not in os.environ and "NUMBA_THREADING_LAYER_PRIORITY" not in os.environ:
        os.environ["NUMBA_THREADING_LAYER_PRIORITY"] = "omp workqueue tbb"
        numba.config.THREADING_LAYER_PRIORITY = ["omp", "workqueue", "tbb"]
    os.environ.setdefault("OMP_WAIT_POLICY", "passive")


def source_hash() -> str:
    """Hash (16 hex digits) of all the kernel sources and the numba version: names the numba cache
    folder and stamps checkpoints (:mod:`detachwave.run.checkpoint`)."""
    import numba

    digest = hashlib.sha1(numba.__version__.encode())
    for path in sorted(Path(__file__).parent.glob("*.py")):
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _cache_dir() -> str:
    root = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "detachwave" / "numba"
    return str(root / source_hash())


if "NUMBA_CACHE_DIR" not in os.environ:
    import numba.core.config as _numba_config

    _numba_config.CACHE_DIR = _cache_dir()
