"""Output folders: the one rule every command that writes a folder follows.

* A missing folder is created (with its missing parents) and stamped with a marker file
  (:data:`MARKER`) that says detachwave writes it.
* An existing empty folder is used (and stamped).
* A non-empty folder is refused, unless
  - ``overwrite`` (the ``--overwrite`` flag): it is replaced, but only if detachwave wrote it (it
    holds the marker, or the files of a run, video, sweep or report folder written before the
    marker existed, :data:`LEGACY`). A folder detachwave did not write is never deleted;
  - ``resume`` (``run --resume``, sweeps): it is reused as it is, if detachwave wrote it;
  - ``add`` (``analyze``, which writes next to the result file): new files go in beside the
    others; the caller refuses to replace files of its own unless ``--overwrite``.
* When the command fails, the folders it created are removed again if they are still empty
  (the marker aside): nothing else is ever deleted, so a run that went unstable keeps its frames.

Commands use :func:`output_folder` (a context manager); :func:`prepare` is its first half
(``detachwave.simulate`` calls it through ``run.procedure.prepare_folder``).
"""
from __future__ import annotations

import json
import shutil
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Iterator

from detachwave.errors import UserInputError

MARKER = ".detachwave"

# Folders written before the marker existed: a folder holding all the files of one set is one
# that detachwave wrote (a run, a video run, a sweep, a report).
LEGACY = (
    frozenset({"result.nc", "config.toml"}),
    frozenset({"checkpoint.npz", "config.toml"}),
    frozenset({"checkpoint.pkl", "config.toml"}),
    frozenset({"kymograph.nc", "kymograph_lab.nc"}),
    frozenset({"sweep.json", "plan.csv"}),
    frozenset({"report.md", "claims.json"}),
)


def contents(path: Path) -> list[str]:
    """The names in folder ``path``, the marker left out (sorted)."""
    return sorted(p.name for p in Path(path).iterdir() if p.name != MARKER)


def written_by_detachwave(path: Path) -> bool:
    """True if folder ``path`` holds the marker or the files of a folder detachwave writes."""
    path = Path(path)
    if (path / MARKER).is_file():
        return True
    names = set(contents(path))
    return any(signature <= names for signature in LEGACY)


def _stamp(path: Path, command: str) -> bool:
    """Write the marker into ``path`` unless it is there; True if written."""
    marker = path / MARKER
    if marker.exists():
        return False
    from detachwave._version import __version__
    marker.write_text(json.dumps({"written_by": "detachwave", "command": command,
                                  "version": __version__,
                                  "created": datetime.now(timezone.utc).isoformat(timespec="seconds")})
                      + "\n")
    return True


def _listing(names: list[str], n: int = 4) -> str:
    shown = ", ".join(names[:n])
    return shown + (f", ... ({len(names)} entries)" if len(names) > n else "")


@dataclass
class Prepared:
    """What :func:`prepare` did: the folders it created (outermost first; ``[path]`` when it
    replaced the folder) and the folder it only stamped with the marker (an existing empty one)."""
    path: Path
    created: list[Path] = field(default_factory=list)
    stamped: Path | None = None


def prepare(path, *, overwrite: bool = False, resume: bool = False, add: bool = False,
            parents: bool = True, command: str = "detachwave", hint: str = "") -> Prepared:
    """Make ``path`` ready for a command's output under the rule of this module.

    Returns what it did (:class:`Prepared`), which :func:`undo_if_empty` undoes after a failure.
    With ``parents=False`` nothing is created when the parent folder is missing (the caller's own
    check then reports it). ``hint`` ends the message that refuses a non-empty folder (e.g.
    ", or --resume to continue its run"). Raises :class:`UserInputError` when the folder may not be used.
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise UserInputError(f"output '{path}' is a file, not a folder; give a folder with -o DIR")
    if not path.exists():
        if not parents and not path.parent.is_dir():
            return Prepared(path)
        created = [p for p in reversed((path, *path.parents)) if not p.exists()]
        path.mkdir(parents=True, exist_ok=True)
        _stamp(path, command)
        return Prepared(path, created)
    names = contents(path)
    if not names:
        return Prepared(path, stamped=path if _stamp(path, command) else None)
    ours = written_by_detachwave(path)
    if add:
        return Prepared(path)
    if resume:
        if not ours:
            raise UserInputError(
                f"output folder '{path}' is not one that detachwave wrote (it holds {_listing(names)}); "
                "there is nothing of detachwave's to continue there: choose another folder with -o DIR")
        return Prepared(path)
    if overwrite:
        if not ours:
            raise UserInputError(
                f"output folder '{path}' is not empty and detachwave did not write it (it holds "
                f"{_listing(names)}); detachwave replaces (--overwrite) only folders that it wrote, "
                f"marked by a '{MARKER}' file, so nothing was deleted: choose another folder with "
                "-o DIR, or empty this one yourself")
        shutil.rmtree(path)
        path.mkdir()
        _stamp(path, command)
        return Prepared(path, [path])
    raise UserInputError(
        f"output folder '{path}' exists and is not empty (it holds {_listing(names)}); choose another "
        "folder with -o DIR" + (", pass --overwrite to replace it" + hint if ours else
                                 " (detachwave did not write this one, so it never replaces it)"))


def undo_if_empty(prepared: Prepared) -> list[Path]:
    """After a failure: remove the folders :func:`prepare` created that hold nothing but the
    marker (innermost first), and the marker it put into an existing empty folder; returns the
    folders removed. Nothing else is ever deleted."""
    if prepared.stamped is not None and prepared.stamped.is_dir() and not contents(prepared.stamped):
        (prepared.stamped / MARKER).unlink(missing_ok=True)
    removed = []
    for folder in reversed(prepared.created):
        if not folder.is_dir() or contents(folder):
            break                       # something in it: keep it, and its parents
        (folder / MARKER).unlink(missing_ok=True)
        try:
            folder.rmdir()
        except OSError:                 # appeared meanwhile (another process): keep it
            break
        removed.append(folder)
    return removed


def _succeeded(err: BaseException) -> bool:
    """True for the exceptions that end a command successfully (typer/click Exit(0), sys.exit(0))."""
    if isinstance(err, SystemExit):
        return err.code in (0, None)
    return getattr(err, "exit_code", None) == 0


@contextmanager
def output_folder(path, *, overwrite: bool = False, resume: bool = False, add: bool = False,
                  parents: bool = True, command: str = "detachwave", hint: str = "") -> Iterator[Path]:
    """``with output_folder(out, overwrite=...) as out:`` :func:`prepare` the folder, run the body,
    and if the body fails remove the folders created here while they are still empty."""
    path = Path(path)
    prepared = prepare(path, overwrite=overwrite, resume=resume, add=add, parents=parents,
                       command=command, hint=hint)
    try:
        yield path
    except BaseException as err:
        if not _succeeded(err):
            undo_if_empty(prepared)
        raise
