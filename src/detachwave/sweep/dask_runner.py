"""Run a sweep's points on dask.distributed: a LocalCluster sized to the machine (processes, one
thread each, one numba thread each) or an existing cluster (``scheduler=ADDRESS``).

Results are recorded as they come (``as_completed``). A point is skipped when its folder holds
DONE.json for the same config, rerun when it holds no marker (half-written), and rerun when it
holds FAILED.json only with ``retry_failed``. A dying worker (``KilledWorker``) or a lost task is
recorded by the client as FAILED.json and the sweep goes on.
"""
from __future__ import annotations

import contextlib
import logging
import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path

from detachwave.errors import UserInputError
from detachwave.sweep import store
from detachwave.sweep.plan import Point, SweepSpec, build_plan, plan_table, spec_summary
from detachwave.sweep.progress import SweepProgress
from detachwave.sweep.worker import THREAD_ENV, run_point


@dataclass
class SweepOutcome:
    """Counts of a sweep call and the folder it wrote. ``failed`` counts every failed point of
    the plan (earlier ones included); ``failed_ids`` lists those that failed in this call."""

    out_dir: Path
    total: int
    skipped: int = 0
    done: int = 0
    failed: int = 0
    failed_ids: list[str] = field(default_factory=list)


def default_workers() -> int:
    """Worker processes for a LocalCluster: the CPUs this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:
        return max(1, os.cpu_count() or 1)


def tls_security(ca: str | Path | None = None, cert: str | Path | None = None, key: str | Path | None = None):
    """``distributed.security.Security`` for a client that talks TLS to a ``tls://`` scheduler:
    ``ca`` (the certificate authority that signed the scheduler's and workers' certificates),
    ``cert`` and ``key`` (this client's certificate and private key; one PEM file may hold both).
    None when no file is given (dask's own config, ``distributed.comm.tls.*``, then applies)."""
    if ca is None and cert is None and key is None:
        return None
    from distributed.security import Security

    for flag, path in (("--tls-ca", ca), ("--tls-cert", cert), ("--tls-key", key)):
        if path is not None and not Path(path).is_file():
            raise UserInputError(f"{flag} {path}: no such file; give the PEM file of the certificate "
                                 "authority (--tls-ca), this client's certificate (--tls-cert) and its key (--tls-key)")
    if ca is None or cert is None:
        raise UserInputError("TLS needs --tls-ca (the authority that signed the scheduler's certificate) and "
                             "--tls-cert (this client's certificate; --tls-key if the key is in its own file)")
    return Security(tls_ca_file=str(ca), tls_client_cert=str(cert),
                    tls_client_key=str(key) if key is not None else None, require_encryption=True)


@contextlib.contextmanager
def dask_client(scheduler: str | None = None, workers: int | None = None, security=None):
    """A ``distributed.Client``: connected to ``scheduler`` if given (with ``security``, a
    ``distributed.security.Security``, for a ``tls://`` address), else to a new LocalCluster
    of ``workers`` processes with one thread (and one numba/OpenMP thread) each."""
    from distributed import Client, LocalCluster

    if scheduler:
        if workers:
            raise UserInputError("--workers sizes a local cluster; with --scheduler the cluster "
                                 "is sized where it was started (e.g. SLURMCluster.scale)")
        try:
            if security is not None and not scheduler.startswith("tls://"):
                raise UserInputError(f"--scheduler {scheduler}: the --tls-* options need a tls:// address "
                                     "(the scheduler started with TLS prints one)")
            client = Client(scheduler, timeout="20s", **({"security": security} if security else {}))
        except (TypeError, ValueError) as err:       # tls:// without certificates
            raise UserInputError(f"--scheduler {scheduler}: cannot connect ({err}); a tls:// scheduler needs "
                                 "--tls-ca, --tls-cert and --tls-key (or dask's distributed.comm.tls config, "
                                 "see docs/sweeps.md)") from None
        except (OSError, TimeoutError) as err:
            raise UserInputError(f"--scheduler {scheduler}: cannot connect ({err}); give the "
                                 "address the scheduler printed, e.g. tcp://10.0.0.5:8786") from None
        with client:
            yield client
        return
    if workers is not None and workers < 1:
        raise UserInputError(f"--workers {workers}: give at least 1 worker")
    n = workers or default_workers()
    # no dashboard; the scheduler's small HTTP server (health, metrics) on a free port, not 8787
    with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, env=dict(THREAD_ENV),
                      dashboard_address=None, scheduler_kwargs={"dashboard_address": ":0"},
                      silence_logs=logging.ERROR) as cluster, \
            Client(cluster) as client:
        yield client


def prepare(spec: SweepSpec, out_dir: Path) -> list[Point]:
    """Resolve the plan and write DIR/plan.csv, DIR/sweep.toml and DIR/sweep.json first."""
    points = build_plan(spec)
    out_dir.mkdir(parents=True, exist_ok=True)
    _check_stale(points, out_dir)
    plan_table(spec, points).to_csv(out_dir / store.PLAN, index=False, float_format="%.10g")
    shutil.copyfile(spec.source, out_dir / "sweep.toml")
    store.write_json_atomic(out_dir / "sweep.json", spec_summary(spec))
    return points


def _check_stale(points: list[Point], out_dir: Path) -> None:
    """A completed point whose config changed since it ran would mix two studies: refuse."""
    stale = []
    for p in points:
        record = store.read_json(store.point_dir(out_dir, p.id) / store.DONE)
        if record and record.get("config_hash") not in p.config_hashes:
            stale.append(p.id)
    if stale:
        raise UserInputError(f"'{out_dir}': {len(stale)} completed point(s) ({', '.join(stale[:3])}"
                             f"{', ...' if len(stale) > 3 else ''}) were run with another config "
                             "(the base or [set] changed); write this sweep to a new -o DIR, or "
                             "delete those point folders to rerun them")


def to_run(points: list[Point], out_dir: Path, retry_failed: bool) -> tuple[list[Point], dict]:
    """The points that need a run, and the count of the others by state."""
    todo, kept = [], {"done": 0, "failed": 0}
    for p in points:
        state = store.point_state(store.point_dir(out_dir, p.id))
        if state == "done" or (state == "failed" and not retry_failed):
            kept[state] += 1
        else:
            todo.append(p)
    return todo, kept


def _submit(client, points: list[Point], out_dir: Path, figure_format: str = "png") -> dict:
    import uuid

    tag = uuid.uuid4().hex[:6]
    futures = {}
    for p in points:
        folder = str(store.point_dir(out_dir, p.id).resolve())
        future = client.submit(run_point, folder, p.config_toml, p.id, p.config_hash,
                               figure_format, key=f"detachwave-point-{p.id}-{tag}", pure=False)
        futures[future] = p
    return futures


def _result(future, point: Point, out_dir: Path) -> dict:
    """The worker's marker record, or a FAILED.json written here if the task itself failed."""
    try:
        return future.result()
    except Exception as err:  # noqa: BLE001  (KilledWorker, CancelledError, lost connection ...)
        record = {"config_hash": point.config_hash,
                  **store.failure_record(point.id, err, "client")}
        store.mark_failed(store.point_dir(out_dir, point.id), record)
        return record


def execute(client, points: list[Point], out_dir: Path, outcome: SweepOutcome,
            progress: SweepProgress, figure_format: str = "png") -> None:
    """Submit ``points`` and record each as it completes (cancelled on interrupt)."""
    from distributed import as_completed

    futures = _submit(client, points, out_dir, figure_format)
    try:
        for future in as_completed(futures):
            record = _result(future, futures[future], out_dir)
            if record.get("status") == "done":
                outcome.done += 1
            else:
                outcome.failed += 1
                outcome.failed_ids.append(futures[future].id)
            progress.advance(record, _slots(client))
    finally:
        client.cancel([f for f in futures if not f.done()])


def _slots(client) -> int:
    try:
        return sum(client.nthreads().values())
    except Exception:  # noqa: BLE001  (only for the progress display)
        return 1


def run_sweep(spec: SweepSpec, out_dir: str | Path, *, scheduler: str | None = None,
              workers: int | None = None, retry_failed: bool = False,
              progress: bool = True, figure_format: str = "png", security=None) -> SweepOutcome:
    """Run every point of ``spec`` that is not complete into ``out_dir`` (analysis figures as
    ``figure_format``: png, pdf or svg); then collect.

    Returns the counts; the table is ``out_dir/sweep.csv`` (:func:`~detachwave.sweep.collect.collect`).
    """
    from detachwave.sweep.collect import collect

    if scheduler and workers:
        raise UserInputError("--workers sizes a local cluster; with --scheduler the cluster "
                             "is sized where it was started (e.g. SLURMCluster.scale)")
    out_dir = Path(out_dir)
    points = prepare(spec, out_dir)
    todo, kept = to_run(points, out_dir, retry_failed)
    outcome = SweepOutcome(out_dir, len(points), skipped=kept["done"] + kept["failed"],
                           failed=kept["failed"])
    if todo:
        with dask_client(scheduler, workers, security) as client, \
                SweepProgress(len(todo), kept, enabled=progress) as bar:
            bar.start(_slots(client))
            execute(client, todo, out_dir, outcome, bar, figure_format)
    collect(out_dir)
    return outcome
