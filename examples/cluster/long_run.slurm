#!/bin/bash
# One long detachwave run as a SLURM job that continues itself from its checkpoints (docs/cluster.md).
#
#   sbatch long_run.slurm CONFIG RUN_DIR [--set section.key=value ...]
#
# e.g. sbatch long_run.slurm my_case.toml runs/my_case --set loading.sliding_time=0.05
#
# The run writes checkpoint.npz into RUN_DIR every output.checkpoint_interval seconds of wall time
# (300 by default). Ten minutes before the walltime SLURM sends USR1 to this script (--signal); the
# script stops the run and requeues the job, which starts again with `detachwave run --resume` and
# continues from the last checkpoint (bit for bit the run an uninterrupted job would give; what ran
# after that checkpoint is computed again). The same script, resubmitted by hand, does the same:
#   a new RUN_DIR                     -> the run starts (--resume on a new folder starts it)
#   a checkpoint in RUN_DIR           -> --resume
#   a result.nc but no checkpoint     -> killed before its first checkpoint: started again (--overwrite)
#   a completed result.nc             -> nothing to do (the analysis is redone if it is missing)
#   a run that went unstable          -> stops with exit code 1 (fix the config; a new RUN_DIR)
# Give the same CONFIG and --set values every time: a checkpoint of another config is refused.
# Without requeueing on your cluster, chain jobs instead:
#   sbatch --dependency=afterany:<previous job id> long_run.slurm CONFIG RUN_DIR ...
#
# Outside SLURM, `bash long_run.slurm CONFIG RUN_DIR` runs the same steps in the foreground.
#
#SBATCH --job-name=detachwave-run
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --mem=4G
#SBATCH --time=24:00:00
#SBATCH --requeue
#SBATCH --signal=B:USR1@600
#SBATCH --open-mode=append
#SBATCH --output=detachwave-run-%j.out

set -euo pipefail

usage="usage: sbatch long_run.slurm CONFIG RUN_DIR [--set section.key=value ...]"
config=${1:?$usage}
run_dir=${2:?$usage}
shift 2

# the environment detachwave is installed in: export DETACHWAVE_VENV=/path/to/venv before sbatch
# (sbatch passes the environment on), or activate it in ~/.bashrc
if [ -n "${DETACHWAVE_VENV:-}" ]; then
    # shellcheck disable=SC1091
    . "$DETACHWAVE_VENV/bin/activate"
fi
# solver.threads = 0 (automatic) runs on one thread; with --set solver.threads=N ask for
# --cpus-per-task=N. One OpenMP/BLAS thread: numba's pool is sized by solver.threads.
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1

# what RUN_DIR holds: new, checkpoint, completed, unstable or restart
state=$(python - "$run_dir" <<'EOF'
import sys
from pathlib import Path

run = Path(sys.argv[1])
termination = ""
if (run / "result.nc").is_file():
    try:
        import h5py
        with h5py.File(run / "result.nc", "r") as f:
            value = f.attrs.get("termination", "")
            termination = value.decode() if isinstance(value, bytes) else str(value)
    except Exception:       # killed before its first checkpoint: the file may be unreadable
        termination = ""
if termination == "completed" and not (run / "checkpoint.npz").exists():
    print("completed")
elif termination.startswith("unstable"):
    print("unstable")
elif (run / "checkpoint.npz").exists():
    print("checkpoint")
elif (run / "result.nc").exists():
    print("restart")
else:
    print("new")
EOF
)
echo "$(date -u +%FT%TZ) job ${SLURM_JOB_ID:-(no SLURM)} on $(hostname): $run_dir is $state"

case $state in
    completed)
        if [ ! -f "$run_dir/fronts.csv" ]; then
            detachwave analyze "$run_dir/result.nc" --overwrite
        fi
        exit 0 ;;
    unstable)
        echo "the run in $run_dir went unstable; see its termination attribute and fix the config" >&2
        exit 1 ;;
    restart) mode=--overwrite ;;
    *) mode=--resume ;;
esac

# in the background, so that the USR1 trap runs while the run goes on
detachwave run "$config" -o "$run_dir" "$mode" "$@" &
pid=$!

walltime_near() {
    echo "$(date -u +%FT%TZ) walltime near: stopping the run (it continues from its last checkpoint)"
    kill -TERM "$pid" 2>/dev/null || true
    wait "$pid" 2>/dev/null || true
    if [ -n "${SLURM_JOB_ID:-}" ]; then
        scontrol requeue "$SLURM_JOB_ID"
    else
        echo "not a SLURM job: run this script again to continue"
    fi
    exit 0
}
trap walltime_near USR1

rc=0
wait "$pid" || rc=$?
echo "$(date -u +%FT%TZ) detachwave run exited with code $rc"
exit "$rc"
