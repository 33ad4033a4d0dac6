"""The on-disk layout of a sweep and the state of each point.

::

    DIR/sweep.toml       copy of the sweep file       DIR/plan.csv    the resolved points
    DIR/sweep.json       axes, mode, base             DIR/sweep.csv, sweep.nc   collected table
    DIR/points/<id>/     one run folder per point (result.nc, config.toml, fronts.csv, ...)
                         + DONE.json (written atomically after the run) or FAILED.json

A point folder without a marker is half-written (its run was in flight when the sweep stopped):
it is cleaned and rerun, or resumed from its solver checkpoint when one is there.
"""
from __future__ import annotations

import json
import os
import shutil
import traceback
from datetime import datetime, timezone
from pathlib import Path

DONE = "DONE.json"
FAILED = "FAILED.json"
POINTS = "points"
PLAN = "plan.csv"
STATES = ("done", "failed", "partial", "new")


def require_sweep_folder(directory: str | Path, command: str = "detachwave report") -> Path:
    """``directory`` as a Path if it is a sweep folder (it holds plan.csv); else a UserInputError
    naming the folder, what is missing and how to make one."""
    from detachwave.errors import UserInputError

    path = Path(directory)
    if not path.is_dir():
        raise UserInputError(f"{command}: the sweep folder '{path}' does not exist; give the folder that "
                             "`detachwave sweep SWEEP.toml -o DIR` wrote")
    if not (path / PLAN).is_file():
        raise UserInputError(f"{command}: '{path}' is not a sweep folder (no {PLAN}); run "
                             f"`detachwave sweep SWEEP.toml -o {path}` first")
    return path


def point_dir(root: str | Path, point_id: str) -> Path:
    return Path(root) / POINTS / point_id


def write_json_atomic(path: Path, data: dict) -> None:
    """Write ``data`` to ``path`` through a temporary file and an atomic rename."""
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "w") as f:
        json.dump(data, f, indent=2, default=str)
        f.write("\n")
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def read_json(path: Path) -> dict | None:
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None


def point_state(folder: Path) -> str:
    """'done', 'failed', 'partial' (a folder without a marker) or 'new' (no folder)."""
    folder = Path(folder)
    if (folder / DONE).exists():
        return "done"
    if (folder / FAILED).exists():
        return "failed"
    return "partial" if folder.exists() else "new"


def clean(folder: Path) -> None:
    """Remove a point folder (a half-written or failed run) so that it can run afresh."""
    if Path(folder).exists():
        shutil.rmtree(folder)


def now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def failure_record(point_id: str, error: BaseException, where: str) -> dict:
    """The FAILED.json content for ``error`` (type, message, traceback, where it was caught)."""
    tb = "".join(traceback.format_exception(type(error), error, error.__traceback__))
    return {"point": point_id, "status": "failed", "error_type": type(error).__name__,
            "error": str(error) or repr(error), "traceback": tb[-4000:], "caught_in": where,
            "finished_at": now()}


def mark_failed(folder: Path, record: dict) -> None:
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / DONE).unlink(missing_ok=True)
    write_json_atomic(folder / FAILED, record)


def mark_done(folder: Path, record: dict) -> None:
    folder = Path(folder)
    (folder / FAILED).unlink(missing_ok=True)
    write_json_atomic(folder / DONE, record)


def marker(folder: Path) -> dict | None:
    """The DONE.json or FAILED.json content of a point folder (None without a marker)."""
    folder = Path(folder)
    return read_json(folder / DONE) or read_json(folder / FAILED)
