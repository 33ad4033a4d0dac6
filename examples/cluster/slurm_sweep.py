"""Run a detachwave sweep on a SLURM cluster through dask-jobqueue (docs/cluster.md).

Start it on the login node, in tmux or screen (it holds the dask scheduler, so it must live as long
as the sweep), from a folder on the file system the compute nodes share::

    python slurm_sweep.py paper_E_sweep.toml -o runs/E --jobs 4 --cores 8 --memory 16GB \\
        --walltime 04:00:00 --queue compute --account my_project

Each SLURM job runs ``--cores`` single-threaded dask workers (one run each); the script scales the
cluster to ``--jobs`` jobs (``--adapt``: between 0 and ``--jobs``, as the queue of points needs),
runs the sweep on it with :func:`detachwave.sweep.dask_runner.run_sweep` (the engine of
``detachwave sweep``: resumable, one folder per point, ``sweep.csv`` at the end) and stops the jobs.
Rerun the same command to resume: completed points are skipped, points that were in flight continue
from their checkpoints.

* ``--print-job-script``: print the job script SLURM would get and stop (nothing is submitted).
* ``--local N``: the same sweep on a dask ``LocalCluster`` of N workers (try it out on a laptop).
* ``--tls-ca ca.pem --tls-cert node.pem --tls-key node.key``: the scheduler, workers and this
  client talk TLS (certificates signed by your own CA, on the shared file system, readable by you
  only); see "A cluster safely" in docs/sweeps.md.
* ``--worker-lifetime 3h50m``: workers retire this long after they start (a few minutes before the
  walltime), so SLURM does not kill them in the middle of a run; a point in flight is rescheduled
  and continues from its checkpoint on another worker.

The workers run the Python of this process (``sys.executable``): install detachwave in an
environment the nodes see (``--venv`` adds its ``activate`` to the job script otherwise).
"""
from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

THREAD_ENV = "export NUMBA_NUM_THREADS=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1"


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("spec", help="sweep file (TOML), or the name of a packaged sweep (paper_E_sweep.toml)")
    p.add_argument("-o", "--out", required=True, type=Path, help="sweep folder (on the shared file system)")
    p.add_argument("--jobs", type=int, default=2, help="SLURM jobs (default 2)")
    p.add_argument("--adapt", action="store_true", help="scale between 0 and --jobs jobs as needed")
    p.add_argument("--cores", type=int, default=8, help="workers (= cores) per job (default 8)")
    p.add_argument("--memory", default="16GB", help="memory per job (default 16GB; `detachwave sweep "
                   "--dry-run` prints what the largest run needs per worker)")
    p.add_argument("--walltime", default="04:00:00", help="walltime per job, HH:MM:SS (default 04:00:00)")
    p.add_argument("--queue", help="SLURM partition (-p)")
    p.add_argument("--account", help="SLURM account (-A)")
    p.add_argument("--sbatch", action="append", default=[], metavar="DIRECTIVE",
                   help="extra #SBATCH directive, e.g. --sbatch=--qos=long (repeatable)")
    p.add_argument("--venv", type=Path, help="virtual environment to activate in the jobs")
    p.add_argument("--worker-lifetime", help="retire workers after this long, e.g. 3h50m")
    p.add_argument("--log-directory", default="dask-logs", help="job logs (default dask-logs)")
    p.add_argument("--local-directory", default="$TMPDIR",
                   help="worker scratch space on the node (default $TMPDIR)")
    p.add_argument("--tls-ca", type=Path, help="TLS: the CA certificate (PEM)")
    p.add_argument("--tls-cert", type=Path, help="TLS: the certificate of scheduler, workers and client")
    p.add_argument("--tls-key", type=Path, help="TLS: its private key")
    p.add_argument("--print-job-script", action="store_true", help="print the job script and stop")
    p.add_argument("--local", type=int, metavar="N", help="run on a LocalCluster of N workers instead")
    p.add_argument("--retry-failed", action="store_true", help="rerun the points that failed before")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = p.parse_args(argv)
    tls = [args.tls_ca, args.tls_cert, args.tls_key]
    if any(tls) and not all(tls):
        p.error("TLS needs all of --tls-ca, --tls-cert and --tls-key")
    for path in filter(None, tls):
        if not path.is_file():
            p.error(f"{path}: no such file")
    return args


def security(args):
    """``(cluster security, client security)``, or ``(None, None)`` without TLS."""
    if not args.tls_ca:
        return None, None
    from distributed.security import Security
    ca, cert, key = (str(p.resolve()) for p in (args.tls_ca, args.tls_cert, args.tls_key))
    cluster = Security(tls_ca_file=ca, tls_scheduler_cert=cert, tls_scheduler_key=key,
                       tls_worker_cert=cert, tls_worker_key=key, tls_client_cert=cert, tls_client_key=key,
                       require_encryption=True)
    # the same client credentials `detachwave sweep --tls-ca --tls-cert --tls-key` builds
    from detachwave.sweep.dask_runner import tls_security
    return cluster, tls_security(ca, cert, key)


def slurm_cluster(args, sec=None):
    """The SLURMCluster (its scheduler starts here; no job is submitted until it is scaled)."""
    from dask_jobqueue import SLURMCluster
    prologue = []
    if args.venv:
        prologue.append(f"source {shlex.quote(str(args.venv.resolve()))}/bin/activate")
    prologue.append(THREAD_ENV)             # one numba/OpenMP/BLAS thread per worker process
    worker_args = []
    if args.worker_lifetime:
        worker_args += ["--lifetime", args.worker_lifetime, "--lifetime-stagger", "2m"]
    kwargs = dict(cores=args.cores, processes=args.cores, memory=args.memory, walltime=args.walltime,
                  queue=args.queue, account=args.account, job_name="detachwave-sweep",
                  job_script_prologue=prologue, job_extra_directives=list(args.sbatch),
                  worker_extra_args=worker_args, log_directory=args.log_directory,
                  local_directory=args.local_directory)
    if sec is not None:
        kwargs.update(protocol="tls://", security=sec)
    return SLURMCluster(**kwargs)


def local_cluster(args, sec=None):
    from distributed import LocalCluster

    from detachwave.sweep.worker import THREAD_ENV as env
    kwargs = dict(n_workers=args.local, threads_per_worker=1, processes=True, env=dict(env),
                  dashboard_address=None)
    if sec is not None:
        kwargs.update(protocol="tls://", security=sec, host="127.0.0.1")
    return LocalCluster(**kwargs)


def main(argv=None) -> int:
    args = parse_args(argv)
    from detachwave.errors import UserInputError
    from detachwave.outdir import output_folder
    from detachwave.sweep.dask_runner import run_sweep
    from detachwave.sweep.plan import load_spec

    cluster_sec, client_sec = security(args)
    if args.print_job_script:
        with slurm_cluster(args, cluster_sec) as cluster:
            print(cluster.job_script())
        return 0
    try:
        spec = load_spec(args.spec)                       # every point checked before a job starts
        with output_folder(args.out, resume=True, command="sweep"), \
                (local_cluster(args, cluster_sec) if args.local else slurm_cluster(args, cluster_sec)) as cluster:
            if not args.local:
                if args.adapt:
                    cluster.adapt(minimum_jobs=0, maximum_jobs=args.jobs)
                else:
                    cluster.scale(jobs=args.jobs)
            print(f"dask scheduler at {cluster.scheduler_address}", flush=True)
            outcome = run_sweep(spec, args.out, scheduler=cluster.scheduler_address, security=client_sec,
                                retry_failed=args.retry_failed, progress=not args.no_progress)
    except UserInputError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(f"sweep '{outcome.out_dir}': {outcome.total} points, {outcome.done} run now, "
          f"{outcome.skipped} skipped, {outcome.failed} failed; table {outcome.out_dir / 'sweep.csv'}")
    return 1 if outcome.failed else 0


if __name__ == "__main__":
    sys.exit(main())
