"""Compiled (numba) kernels and their NumPy reference twins.

Numba's default OpenMP layer spin-waits, which made 2 threads far slower than 1 on a busy 2-vCPU
machine; the workqueue layer (or OpenMP with a passive wait policy) does not. These defaults apply
only when the user has not chosen a layer.
"""
import os

os.environ.setdefault("NUMBA_THREADING_LAYER", "workqueue")
os.environ.setdefault("OMP_WAIT_POLICY", "passive")
