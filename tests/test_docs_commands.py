"""The newcomer pages' commands, run as a user would: docs/own-video.md and docs/cluster.md.

A fenced block preceded by ``<!-- doctest: run [slow] [creates=A,B] -->`` is run (``bash``
blocks with ``bash -euo pipefail``, ``python`` blocks with this Python, ``console`` blocks line by
line from their ``$ `` prompts) in a scratch folder, with a time bound; it must exit 0 and leave
the files named by ``creates``. ``<!-- doctest: file=NAME -->`` writes the block to NAME there
first (the pages' TOML files). The pages name placeholder inputs (``my_recording.cine``,
``my_stack.tif``, ...); the tests put a synthetic recording with a known front, or a real Phantom
file, under those names. Checks against the known truth follow the runs.
"""
from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
REAL_CINE = ROOT.parent / "shared" / "data" / "cine" / "cine_legacy.cine"   # Phantom v7.3, 97 x 128 x 128
BLOCK_TIMEOUT = 300                   # s, per block (a cold numba cache compiles for minutes)

MARKER = re.compile(r"^<!--\s*doctest:(?P<opts>.*?)-->\s*$")
FENCE = re.compile(r"^```(?P<lang>\w*)\s*$")


@dataclass(eq=False)
class Block:
    page: str
    line: int                          # 1-based line of the opening fence
    lang: str
    text: str
    run: bool = False
    slow: bool = False
    file: str | None = None
    creates: list[str] = field(default_factory=list)

    def __repr__(self) -> str:
        return f"{self.page}:{self.line} ({self.lang})"


def blocks(page: str) -> list[Block]:
    """The marked fenced blocks of docs/``page`` in page order."""
    lines = (DOCS / page).read_text().splitlines()
    out, i = [], 0
    while i < len(lines):
        m = MARKER.match(lines[i].strip())
        if m and i + 1 < len(lines) and FENCE.match(lines[i + 1]):
            opts = m.group("opts").split()
            lang = FENCE.match(lines[i + 1]).group("lang")
            j = i + 2
            while not lines[j].startswith("```"):
                j += 1
            block = Block(page, i + 2, lang, "\n".join(lines[i + 2:j]) + "\n")
            for opt in opts:
                if opt == "run":
                    block.run = True
                elif opt == "slow":
                    block.slow = True
                elif opt.startswith("creates="):
                    block.creates = [p for p in opt[len("creates="):].split(",") if p]
                elif opt.startswith("file="):
                    block.file = opt[len("file="):]
                else:
                    raise AssertionError(f"{page}:{i + 1}: unknown doctest option {opt!r}")
            out.append(block)
            i = j
        i += 1
    return out


def console_commands(text: str) -> str:
    """The commands of a console block (``$ `` lines and their ``\\`` continuations) as a script."""
    commands, current = [], None
    for line in text.splitlines():
        if current is not None:
            current.append(line)
        elif line.startswith("$ "):
            current = [line[2:]]
        if current is not None and not line.rstrip().endswith("\\"):
            commands.append("\n".join(current))
            current = None
    return "\n".join(commands) + "\n"


def environment() -> dict:
    env = dict(os.environ)
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    env["MPLBACKEND"] = "Agg"
    return env


def run_block(block: Block, cwd: Path, timeout: float = BLOCK_TIMEOUT) -> subprocess.CompletedProcess:
    """Run one block in ``cwd``; assert exit 0 and its ``creates`` files; return the process."""
    if block.lang == "python":
        argv = [sys.executable, "-c", block.text]
    elif block.lang in ("bash", "sh", "console"):
        script = console_commands(block.text) if block.lang == "console" else block.text
        argv = ["bash", "-euo", "pipefail", "-c", script]
    else:
        raise AssertionError(f"{block!r}: cannot run a {block.lang!r} block")
    start = time.perf_counter()
    proc = subprocess.run(argv, cwd=cwd, env=environment(), capture_output=True, text=True, timeout=timeout)
    took = time.perf_counter() - start
    assert proc.returncode == 0, (f"{block!r} exited with {proc.returncode} after {took:.1f} s\n"
                                  f"--- block\n{block.text}--- stdout\n{proc.stdout[-3000:]}\n"
                                  f"--- stderr\n{proc.stderr[-3000:]}")
    missing = [p for p in block.creates if not (cwd / p).exists()]
    assert not missing, f"{block!r} did not write {missing}\n--- stdout\n{proc.stdout[-2000:]}"
    print(f"{block!r}: {took:.1f} s")
    return proc


def run_page(page: str, cwd: Path, *, slow: bool | None = False, select=None) -> dict:
    """Write the page's file blocks, then run its run blocks (``slow``: only the slow ones, only
    the others with False, all with None; ``select(block)``: a further filter). Returns
    {block: process}."""
    done = {}
    for block in blocks(page):
        if block.file:
            (cwd / block.file).write_text(block.text)
        if not block.run or (slow is not None and block.slow != slow) or (select and not select(block)):
            continue
        done[block] = run_block(block, cwd)
    assert done, f"no block of {page} was run"
    return done


def test_pages_are_marked_up():
    """Both pages have runnable blocks, every one with a language the runner knows, and no
    page names the shared folder beside the repository."""
    for page in ("own-video.md", "cluster.md"):
        found = [b for b in blocks(page) if b.run]
        assert len(found) >= 4, page
        assert all(b.lang in ("bash", "python", "console") for b in found), page
        assert os.pardir + "/shared" not in (DOCS / page).read_text()
    assert console_commands("$ a \\\n  --b\nout\n$ c\n") == "a \\\n  --b\nc\n"


# --------------------------------------------------------------------------- your own video

PIXEL, RATE = 2e-4, 100_000.0                      # m, frames/s: the paper's camera
SAMPLE_VELOCITY, FRONT_SPEED = 3.0, 25.0          # m/s: the synthetic truth
N_BACKGROUND = 5                                   # frames before contact (the page's --background 0:5)


def synthetic_recording(folder: Path) -> None:
    """my_recording.cine (packed 12 bit), my_stack.tif (ImageJ), my_recording.avi and my_frames/:
    5 frames without contact, then a 6 mm patch moving at 3 m/s along +column through row 32 of a
    64 x 128 px image, crossed by one forward front at 25 m/s relative to the sample."""
    from detachwave.video import synthetic as sy
    from detachwave.video.writers import write_video

    camera = sy.Camera(frame_shape=(64, 128), pixel_size=PIXEL, frame_rate=RATE, seed=3)
    front = sy.DetachmentFront(t_start=1.5e-4, x_start=-6e-3, x_end=6e-3, velocity=FRONT_SPEED,
                               open_time=1.2e-4)
    history = sy.ContactHistory(patch_radius=6e-3, sample_velocity=SAMPLE_VELOCITY,
                                start=(0.010, 32 * PIXEL), fronts=(front,))
    n = int((1.5e-4 + 12e-3 / FRONT_SPEED + 1.2e-4) * RATE) + 30
    rng = np.random.default_rng(7)
    dark = np.stack([sy.expose(np.zeros(camera.frame_shape), camera, rng) for _ in range(N_BACKGROUND)])
    frames = np.concatenate([dark, sy.render_frames(history, camera, n)])
    for kind, name in (("cine-p12", "my_recording.cine"), ("tiff-imagej", "my_stack.tif"),
                       ("avi", "my_recording.avi"), ("png-folder", "my_frames")):
        write_video(folder / name, frames, kind=kind, frame_rate=RATE, pixel_size=PIXEL, white=camera.white)


def tiny_case(folder: Path, sliding_time: float = 6e-4, checkpoint_interval: float = 300.0) -> Path:
    """my_case.toml: the demo on a coarse mesh and short times (seconds of solver time)."""
    path = folder / "my_case.toml"
    path.write_text("[geometry]\nelement_size_contact = 4e-4\nelement_size_far = 1e-3\n\n"
                    f"[loading]\nindentation_time = 4e-4\nhold_time = 2e-4\nsliding_time = {sliding_time}\n\n"
                    f"[output]\nframe_interval = 2e-6\ncheckpoint_interval = {checkpoint_interval}\n")
    return path


def rayleigh_and_shear_speed(youngs_modulus: float, density: float, k_over_mu: float) -> tuple[float, float]:
    """c_R and c_s (m/s) of an isotropic solid from the Rayleigh equation (plane strain c_p):
    (2 - xi^2)^2 = 4 sqrt(1 - xi^2) sqrt(1 - xi^2 c_s^2 / c_p^2), xi = c_R / c_s."""
    from scipy.optimize import brentq
    nu = (3 * k_over_mu - 2) / (2 * (3 * k_over_mu + 1))
    mu = youngs_modulus / (2 * (1 + nu))
    c_s, c_p = np.sqrt(mu / density), np.sqrt((k_over_mu + 4 / 3) * mu / density)
    f = lambda xi: (2 - xi ** 2) ** 2 - 4 * np.sqrt(1 - xi ** 2) * np.sqrt(1 - xi ** 2 * (c_s / c_p) ** 2)  # noqa: E731
    return brentq(f, 0.5, 0.9999) * c_s, c_s


def _summary(folder: Path) -> dict:
    return json.loads((folder / "summary.json").read_text())


def _forward(folder: Path) -> pd.DataFrame:
    fronts = pd.read_csv(folder / "fronts.csv")
    return fronts[fronts["kind"] == "forward"]


def test_own_video_page_on_a_synthetic_recording(tmp_path):
    """The page's commands on a recording with a known sample velocity and front speed, in every
    format; each run recovers the truth (velocity within 1 %, front speed within 2 %: the fit of
    a front crossing 48 frames at 2.5 px/frame, blur and shot noise included, as tests/video)."""
    synthetic_recording(tmp_path)
    run_page("own-video.md", tmp_path)
    for run in ("my_run", "my_run_tuned", "my_tiff_run", "my_avi_run", "my_folder_run"):
        summary = _summary(tmp_path / run)
        assert summary["sample_velocity_m_s"] == pytest.approx(SAMPLE_VELOCITY, rel=0.01), run
        forward = _forward(tmp_path / run)
        assert len(forward) == 1, run
        assert forward["speed_mean"].iloc[0] == pytest.approx(FRONT_SPEED, rel=0.02), run
    tuned = _summary(tmp_path / "my_run_tuned")
    assert tuned["frames"] == [N_BACKGROUND, _summary(tmp_path / "my_run")["n_frames"]]
    assert tuned["normalisation"]["background"] and tuned["normalisation"]["threshold_method"] == "user"
    assert tuned["centre_line"]["source"] == "user"
    c_r, c_s = rayleigh_and_shear_speed(1.1e6, 1150.0, 20.0)
    assert c_s < FRONT_SPEED                      # 18.0 m/s: the front is intersonic
    assert _forward(tmp_path / "my_run_tuned")["regime"].iloc[0] == "intersonic"
    assert _forward(tmp_path / "my_run_tuned")["ratio_to_rayleigh"].iloc[0] == pytest.approx(
        FRONT_SPEED / c_r, rel=0.02)
    tiff = _summary(tmp_path / "my_tiff_run")["calibration"]
    assert (tiff["time_source"], tiff["pixel_source"]) == ("metadata", "metadata")
    assert tiff["pixel_size_m"] == pytest.approx(PIXEL, rel=1e-6)
    assert _summary(tmp_path / "my_avi_run")["calibration"]["time_source"] == "user"


def test_own_video_page_on_a_real_cine(tmp_path):
    """The page's .cine commands on a real Phantom file (no TIR scene: the checks are the file's
    own header, 97 frames of 128 x 128 px with timestamps)."""
    if not REAL_CINE.is_file():
        pytest.skip(f"{REAL_CINE.name} is absent (the shared camera test data are not installed)")
    synthetic_recording(tmp_path)                 # the other formats stay synthetic ...
    (tmp_path / "my_recording.cine").unlink()
    os.symlink(REAL_CINE, tmp_path / "my_recording.cine")   # ... the cine is the real file
    run_page("own-video.md", tmp_path, select=lambda b: "my_recording.cine" in b.text)
    summary = _summary(tmp_path / "my_run")
    assert summary["n_frames"] == 97 and summary["frame_shape_px"] == [128, 128]
    assert summary["calibration"]["time_source"] == "timestamps"
    assert _summary(tmp_path / "my_run_tuned")["n_frames"] == 92


@pytest.mark.slow
def test_own_video_page_comparison_with_a_simulation(tmp_path):
    """Section 6: a (tiny) simulation, the recording, `detachwave compare` of the two, the
    simulation filmed as a TIR video and measured by the same pipeline, compared with itself."""
    synthetic_recording(tmp_path)
    tiny_case(tmp_path)
    run_page("own-video.md", tmp_path, slow=True)
    rows = pd.read_csv(tmp_path / "my_comparison" / "compare.csv")
    assert list(rows["kind"]) == ["simulation", "recording"]
    assert list(rows["mirrored"]) == [False, True]          # the recording's glass runs along -x
    assert rows["forward_fronts"].iloc[1] == 1              # the synthetic recording's one front
    assert rows["forward_median_speed_m_s"].iloc[1] == pytest.approx(FRONT_SPEED, rel=0.02)
    # the filmed simulation starts at the start of sliding: 0.6 ms at 100 000 frames/s
    assert (tmp_path / "sliding_start_frame.txt").read_text().strip() == "60"
    filmed = _summary(tmp_path / "my_sim_video")
    assert filmed["frames"] == [60, 131] and filmed["n_frames"] == 71     # 0 .. 1.3 ms every 10 us
    assert list(pd.read_csv(tmp_path / "my_sim_video" / "fronts.csv").columns) == \
        list(pd.read_csv(tmp_path / "my_sim" / "fronts.csv").columns)      # the same analysis


# --------------------------------------------------------------------------- on a cluster

JOB_SCRIPT = ROOT / "examples" / "cluster" / "long_run.slurm"


def cluster_folder(tmp_path: Path) -> Path:
    """A scratch folder where the page's ``examples/cluster/...`` paths resolve."""
    os.symlink(ROOT / "examples", tmp_path / "examples")
    return tmp_path


def _done(table: pd.DataFrame) -> pd.DataFrame:
    return table[table["status"] == "done"].set_index("point").sort_index()


def test_cluster_page(tmp_path):
    """Sections 1-4 without SLURM: the tiny sweep on a local cluster, resumed; the dask-jobqueue
    script's job scripts (plain and TLS) built without submitting; the long-run job script run in
    the foreground, twice."""
    if shutil.which("openssl") is None:
        pytest.skip("openssl is not installed (the page's TLS recipe uses it)")
    pytest.importorskip("dask_jobqueue")
    cwd = cluster_folder(tmp_path)
    done = run_page("cluster.md", cwd)
    by_text = {b.text: p for b, p in done.items()}
    # the sweep: both points done, and the rerun skipped them
    sweep = next(p for t, p in by_text.items() if "runs/my_sweep --workers 2" in t)
    assert "2 points, 0 run now, 2 skipped" in " ".join(sweep.stdout.split())
    assert len(_done(pd.read_csv(cwd / "runs/my_sweep/sweep.csv"))) == 2
    # the SLURM job scripts: the requested resources and one thread per worker process
    job = (cwd / "slurm_job.sh").read_text()
    for piece in ("#SBATCH -p compute", "#SBATCH -A my_project", "#SBATCH --cpus-per-task=8",
                  "#SBATCH -t 04:00:00", "NUMBA_NUM_THREADS=1", "--nworkers 8", "--nthreads 1",
                  "--lifetime 3h50m", "tcp://"):
        assert piece in job, piece
    assert re.search(r"#SBATCH --mem=1[45]G", job)            # 16 GB = 14.9 GiB, as dask-jobqueue rounds
    tls = (cwd / "slurm_job_tls.sh").read_text()
    assert "tls://" in tls and "tcp://" not in tls
    for flag in ("--tls-ca-file", "--tls-cert", "--tls-key"):
        assert flag in tls, flag
    # the long run: completed, and the second job found nothing to do
    from detachwave.run.recorder import open_result
    with open_result(cwd / "runs/my_case/result.nc") as ds:
        assert ds.attrs["termination"] == "completed"
    assert not (cwd / "runs/my_case/checkpoint.npz").exists()
    long_run = next(p for t, p in by_text.items() if "long_run.slurm my_case.toml" in t)
    assert long_run.stdout.count("runs/my_case is new") == 1
    assert long_run.stdout.count("runs/my_case is completed") == 1


@pytest.mark.slow
def test_cluster_page_dask_clusters(tmp_path):
    """Section 1's hand-started cluster (`dask scheduler`, `dask worker`, `detachwave sweep
    --scheduler`) and section 2's script on a LocalCluster: the same deterministic runs."""
    cwd = cluster_folder(tmp_path)
    run_page("cluster.md", cwd, slow=True)
    by_hand = _done(pd.read_csv(cwd / "runs/my_sweep_dask/sweep.csv"))
    script = _done(pd.read_csv(cwd / "runs/my_sweep_local/sweep.csv"))
    assert len(by_hand) == 2 and list(by_hand.index) == list(script.index)
    for column in ("n_steps", "time_step", "normal_force_mean", "tangential_force_mean", "n_fronts"):
        np.testing.assert_array_equal(by_hand[column].to_numpy(), script[column].to_numpy(), err_msg=column)


def test_job_scripts_are_valid_bash():
    assert subprocess.run(["bash", "-n", str(JOB_SCRIPT)], capture_output=True).returncode == 0
    text = JOB_SCRIPT.read_text()
    directives = [line for line in text.splitlines() if line.startswith("#SBATCH")]
    assert "#SBATCH --requeue" in directives and "#SBATCH --signal=B:USR1@600" in directives
    # sbatch reads #SBATCH lines only before the first command
    first_command = next(i for i, line in enumerate(text.splitlines()[1:], 1)
                         if line.strip() and not line.startswith("#"))
    assert all(text.splitlines().index(d) < first_command for d in directives)
    if shutil.which("shellcheck"):
        proc = subprocess.run(["shellcheck", "-S", "warning", str(JOB_SCRIPT)], capture_output=True, text=True)
        assert proc.returncode == 0, proc.stdout


@pytest.mark.slow
def test_long_run_job_script_requeues_at_the_walltime_and_resumes(tmp_path):
    """USR1 (SLURM's walltime warning) mid-run: the script stops the run and calls
    `scontrol requeue JOBID`; the requeued job resumes from the checkpoint to the result of an
    uninterrupted run, bit for bit."""
    import detachwave as dw
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    (bin_dir / "scontrol").write_text(f'#!/bin/bash\necho "$@" >> {tmp_path / "scontrol.log"}\n')
    (bin_dir / "scontrol").chmod(0o755)
    tiny_case(tmp_path, sliding_time=1e-2, checkpoint_interval=0.3)
    env = environment()
    env.update(PATH=f"{bin_dir}{os.pathsep}{env['PATH']}", SLURM_JOB_ID="4242")
    argv = ["bash", str(JOB_SCRIPT), "my_case.toml", "runs/long"]
    job = subprocess.Popen(argv, cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                           text=True)
    checkpoint = tmp_path / "runs/long/checkpoint.npz"
    deadline = time.time() + BLOCK_TIMEOUT
    while not checkpoint.exists() and job.poll() is None and time.time() < deadline:
        time.sleep(0.05)
    assert job.poll() is None, "the run ended before the signal; lengthen it\n" + job.stdout.read()
    time.sleep(0.3)
    job.send_signal(signal.SIGUSR1)
    out, _ = job.communicate(timeout=60)
    assert job.returncode == 0, out
    assert "walltime near" in out
    assert (tmp_path / "scontrol.log").read_text() == "requeue 4242\n"
    assert checkpoint.exists()

    second = subprocess.run(argv, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=BLOCK_TIMEOUT)
    assert second.returncode == 0, second.stdout + second.stderr
    assert "runs/long is checkpoint" in second.stdout
    reference = dw.simulate(dw.load_config(tmp_path / "my_case.toml"), tmp_path / "reference",
                            progress=False, analyze=False)
    resumed = dw.open_result(tmp_path / "runs/long/result.nc")
    assert resumed.attrs["termination"] == "completed" and not checkpoint.exists()
    for name in ("time", "contact", "gap", "tangential_force", "ETOTAL"):
        np.testing.assert_array_equal(resumed[name].values, reference[name].values, err_msg=name)
