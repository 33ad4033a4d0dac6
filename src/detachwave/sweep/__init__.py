"""Sweeps over config keys on dask (a LocalCluster or a cluster), collected into one table, with
scaling fits and a report that checks the paper's claims (docs/sweeps.md)::

    from detachwave.sweep import load_spec, run_sweep, collect
    outcome = run_sweep(load_spec("paper_E_sweep.toml"), "runs/E")   # resumable
    table = collect("runs/E")                                          # sweep.csv / sweep.nc
"""
from __future__ import annotations

_EXPORTS = {"load_spec": "plan", "build_plan": "plan", "run_sweep": "dask_runner",
            "collect": "collect", "bootstrap_power_law": "scaling", "sweep_fits": "study",
            "check_claims": "claims"}


def __getattr__(name):  # lazy: importing the package does not import dask or matplotlib
    if name in _EXPORTS:
        import importlib
        return getattr(importlib.import_module(f"detachwave.sweep.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module 'detachwave.sweep' has no attribute {name!r}")


__all__ = list(_EXPORTS)
