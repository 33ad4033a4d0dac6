"""Checkpoints: the full state of a run, written atomically into its folder, so that
``--resume`` continues it and gives the same result as an uninterrupted run."""
from __future__ import annotations

import os
import pickle
from pathlib import Path

from detachwave.config.load import to_toml
from detachwave.errors import UserInputError

NAME = "checkpoint.pkl"


def save(run) -> None:
    state = dict(integrator={k: v.copy() for k, v in run.setup.integrator.state_arrays().items()},
                 frame_index=run.frame_index, n_frames=run.recorder.n_written, snapshots=run.snapshots,
                 e_scale=run.e_scale, wall=run.wall, recent=list(run.recent), fold_time=run.fold_time,
                 fold_x=run.fold_x, field_entries=list(run.fields.entries) if run.fields else [],
                 next_field=getattr(run, "next_field", 0.0))
    path = run.out_dir / NAME
    tmp = path.with_suffix(".tmp")
    with open(tmp, "wb") as f:
        pickle.dump(state, f, protocol=pickle.HIGHEST_PROTOCOL)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def load(out_dir: Path):
    path = Path(out_dir) / NAME
    if not path.exists():
        return None
    with open(path, "rb") as f:
        return pickle.load(f)


def check_config(out_dir: Path, config) -> None:
    stored = (Path(out_dir) / "config.toml").read_text()
    if stored != to_toml(config):
        raise UserInputError(f"--resume: the config differs from the one the run in '{out_dir}' started with "
                             "(config.toml there); resume with the same config and overrides")


def remove(out_dir: Path) -> None:
    (Path(out_dir) / NAME).unlink(missing_ok=True)
