"""Sweeps over config keys on dask (a LocalCluster or a cluster), collected into one table, with
scaling fits and a report that checks the paper's claims (docs/sweeps.md)::

    from detachwave.sweep import load_spec, run_sweep, collect
    outcome = run_sweep(load_spec("paper_E_sweep.toml"), "runs/E")   # resumable
    table = collect("runs/E")                                          # sweep.csv / sweep.nc
"""
from __future__ import annotations

def __getattr__(name):  # lazy: importing the package does not import dask or matplotlib
    if name in ("load_spec", "build_plan"):
        from detachwave.sweep import plan
        return getattr(plan, name)
    if name == "run_sweep":
        from detachwave.sweep.dask_runner import run_sweep
        return run_sweep
    if name == "collect":
        from detachwave.sweep.collect import collect
        return collect
    if name == "bootstrap_power_law":
        from detachwave.sweep.scaling import bootstrap_power_law
        return bootstrap_power_law
    if name == "sweep_fits":
        from detachwave.sweep.study import sweep_fits
        return sweep_fits
    if name == "check_claims":
        from detachwave.sweep.claims import check_claims
        return check_claims
    raise AttributeError(f"module 'detachwave.sweep' has no attribute {name!r}")


__all__ = ["load_spec", "build_plan", "run_sweep", "collect", "bootstrap_power_law", "sweep_fits",
           "check_claims"]
