"""A run killed at any moment after a checkpoint resumes to the uninterrupted result, with the
default ``output.flush_frames`` (frames appended between checkpoints).

tests/run/test_resume.py kills 0.1 s after the first checkpoint with frames buffered until the
next one, a moment when nothing is being written. Here ``detachwave run`` is killed at staggered
delays, during appends and during the next checkpoints too, and resumed with ``--resume``. Before
checkpoints kept a copy of result.nc (run/checkpoint.RESULT_COPY), such resumes failed with
``OSError: Can't synchronously write data (filter returned failure during read)`` in 6 of 8 tries
by hand (SIGKILL or SIGTERM 0.3 s after the first checkpoint): a kill in the middle of an append
leaves chunks of result.nc that no longer decompress. The failure depends on where the kill lands,
so this test can pass without the fix; with it, no kill may break the resume.
"""
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import detachwave as dw
from detachwave.run import checkpoint

OVERRIDES = ["geometry.element_size_contact=4e-4", "geometry.element_size_far=1e-3",
             "loading.indentation_time=4e-4", "loading.hold_time=2e-4", "loading.sliding_time=1e-2",
             "output.frame_interval=2e-6", "output.checkpoint_interval=0.3"]     # flush_frames: the default


def _command(folder, *flags):
    sets = [arg for override in OVERRIDES for arg in ("--set", override)]
    program = os.path.join(os.path.dirname(sys.executable), "detachwave")
    return [program, "run", str(folder.parent / "case.toml"), "-o", str(folder), "--no-analysis", *sets, *flags]


@pytest.mark.slow
def test_kills_at_any_moment_resume_to_the_uninterrupted_result(tmp_path):
    (tmp_path / "case.toml").write_text("")
    reference = dw.simulate(dw.load_config(overrides=OVERRIDES), tmp_path / "reference", progress=False,
                            analyze=False)
    for trial, (delay, sig) in enumerate(((0.3, signal.SIGKILL), (0.3, signal.SIGTERM), (0.5, signal.SIGKILL),
                                          (0.2, signal.SIGTERM))):
        folder = tmp_path / f"killed{trial}"
        child = subprocess.Popen(_command(folder), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.time() + 300
        while not (folder / checkpoint.NAME).exists() and child.poll() is None and time.time() < deadline:
            time.sleep(0.02)
        time.sleep(delay)
        assert child.poll() is None, "the run finished before the kill; lengthen it"
        os.kill(child.pid, sig)
        child.wait()
        again = subprocess.run(_command(folder, "--resume"), capture_output=True, text=True, timeout=300)
        assert again.returncode == 0, f"kill {delay} s after the first checkpoint:\n{again.stderr[-3000:]}"
        resumed = dw.open_result(folder / "result.nc")
        assert resumed.attrs["termination"] == "completed", trial
        assert not (folder / checkpoint.NAME).exists() and not (folder / checkpoint.RESULT_COPY).exists()
        for name in ("time", "contact", "gap", "ETOTAL", "ALLWK", "tangential_force", "tracked_ux"):
            np.testing.assert_array_equal(resumed[name].values, reference[name].values,
                                          err_msg=f"{name}, kill {delay} s after the first checkpoint")
        resumed.close()
