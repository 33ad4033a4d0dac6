"""What a dask worker does for one point: run it into its own folder and leave a marker.

:func:`run_point` never raises for a failing run: bad parameters, instability or any other
exception become ``FAILED.json`` (and its return value), so the sweep goes on. Only a dying worker
process escapes it; the client then records the failure (:mod:`detachwave.sweep.dask_runner`).
"""
from __future__ import annotations

import os
import socket
import time
from pathlib import Path

from detachwave.sweep import store

THREAD_ENV = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
              "OPENBLAS_NUM_THREADS": "1"}


def _simulate(config, folder: Path) -> None:
    """simulate() into ``folder``: resumed from a checkpoint left by an interrupted run of the
    same config, else from a clean folder. The analysis runs separately (:func:`_analyze`)."""
    from detachwave.errors import UserInputError
    from detachwave.run import checkpoint
    from detachwave.run.procedure import simulate

    if (folder / checkpoint.NAME).exists():
        try:
            simulate(config, folder, progress=False, resume=True, analyze=False).close()
            return
        except UserInputError:         # a checkpoint of another config: start afresh
            pass
    store.clean(folder)
    simulate(config, folder, progress=False, overwrite=True, analyze=False).close()


def _analyze(folder: Path, figure_format: str = "png") -> str | None:
    """fronts.csv, summary.json and the figures; returns the error text if the analysis fails
    (the simulation result is kept and the point still counts as done)."""
    from detachwave.analysis import analyze, write_outputs
    from detachwave.run.recorder import open_result

    try:
        with open_result(folder / "result.nc") as ds:
            write_outputs(analyze(ds), ds, folder, overwrite=True, figure_format=figure_format)
    except Exception as err:  # noqa: BLE001  (recorded, never fatal for the sweep)
        return f"{type(err).__name__}: {err}"
    return None


def run_point(folder: str, config_toml: str, point_id: str, config_hash: str,
              figure_format: str = "png") -> dict:
    """Run one point into ``folder`` and write DONE.json or FAILED.json there.

    Parameters
    ----------
    folder : str
        The point's run folder (absolute; on a cluster, on a file system the workers share).
    config_toml : str
        The resolved config (``to_toml``), rebuilt here into a frozen Config.
    point_id, config_hash : str
        Recorded in the marker; the hash lets a rerun check that the config is unchanged.
    figure_format : str
        Format of the analysis figures: png, pdf or svg.

    Returns
    -------
    dict
        The marker's content (``status`` 'done' or 'failed').
    """
    for key, value in THREAD_ENV.items():
        os.environ.setdefault(key, value)
    folder = Path(folder)
    start = time.perf_counter()
    base = {"point": point_id, "config_hash": config_hash, "host": socket.gethostname(),
            "pid": os.getpid()}
    try:
        from detachwave.config.load import load_config, tomllib
        config = load_config(base=tomllib.loads(config_toml))
        _simulate(config, folder)
    except Exception as err:  # noqa: BLE001  (UserInputError, SimulationUnstable, anything else)
        record = {**base, **store.failure_record(point_id, err, "worker"),
                  "run_time": time.perf_counter() - start}
        store.mark_failed(folder, record)
        return record
    analysis_error = _analyze(folder, figure_format)
    record = {**base, "status": "done", "analysis_error": analysis_error,
              "run_time": time.perf_counter() - start, "finished_at": store.now()}
    store.mark_done(folder, record)
    return record
