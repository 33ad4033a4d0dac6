"""detachwave: detachment waves in elastomer frictional sliding, simulated and measured.

The short path::

    import detachwave as dw
    config = dw.load_config("my_case.toml", overrides=["loading.sliding_velocity=3.0"])
    result = dw.simulate(config, "runs/my_case")
    analysis = dw.analyze(result)
"""
from __future__ import annotations

from detachwave._version import __version__


def __getattr__(name):  # lazy: keep `import detachwave` light (no numba compile at import)
    if name in ("load_config", "default_config"):
        from detachwave.config import load
        return getattr(load, name)
    if name == "simulate":
        from detachwave.run.procedure import simulate
        return simulate
    if name == "open_result":
        from detachwave.run.recorder import open_result
        return open_result
    if name == "analyze":
        from detachwave.analysis import analyze
        return analyze
    raise AttributeError(f"module 'detachwave' has no attribute {name!r}")


__all__ = ["__version__", "load_config", "default_config", "simulate", "open_result", "analyze"]
