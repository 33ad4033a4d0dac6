"""Checkpoints: the full state of a run, written atomically into its folder, so that
``--resume`` continues it and gives the same result as an uninterrupted run.

The file is data, not code: ``checkpoint.npz`` (NumPy arrays and strings only, read with
``allow_pickle=False``), with

* ``schema_version`` (:data:`SCHEMA_VERSION`; the layout below),
* ``config_hash``: SHA-256 of the resolved config the run started with (its
  :func:`~detachwave.config.load.identity_text`: the TOML without keys at an inert value),
* ``numerics_hash``: the hash of the kernel sources and the numba version that also names the
  numba cache folder (:func:`detachwave.kernels.source_hash`): a resumed run continues bit-identical
  only with the same compiled numerics,
* ``integrator/<name>``: the integrator's state arrays (``state_arrays()``),
* the run loop's bookkeeping: frames written, the plain values of :data:`SCALARS` (``run/<name>``;
  those that are None listed in ``none_fields``) and the lists of :data:`SEQUENCES` (``seq/<name>``,
  one row per entry), the snapshots (``snapshot_names``, ``snapshot/<name>/time``, ``snapshot/<name>/f_n``),
  the recent normal forces (``recent_time``, ``recent_f_n``) and the field-output entries.

A checkpoint whose schema, config or numerics differ is refused with a UserInputError that says
which; so is a ``checkpoint.pkl`` of earlier versions (a Python pickle: loading it could run
arbitrary code, so it is never opened).

Beside it, ``result.checkpoint.nc`` (:data:`RESULT_COPY`) is a copy of result.nc taken just after
the recorder closed and reopened it, and the resume starts from that copy. result.nc itself cannot
be trusted after a kill: the appends after the checkpoint reuse the file space of the version the
checkpoint described, so a kill in the middle of one leaves chunks that no longer decompress (seen
as ``OSError: Can't synchronously write data (filter returned failure during read)`` on resume).
The copy costs the size of result.nc on disk while the run goes, and is removed with the checkpoint.
"""
from __future__ import annotations

import os
import shutil
import zipfile
from pathlib import Path

import numpy as np

from detachwave.config.load import config_digests, identity_text
from detachwave.errors import UserInputError

NAME = "checkpoint.npz"
RESULT_COPY = "result.checkpoint.nc"
LEGACY_NAME = "checkpoint.pkl"
SCHEMA_VERSION = 1


def config_hash(config) -> str:
    return config_digests(config)[0]


def config_hashes(config) -> tuple[str, str]:
    """:func:`config_hash`, and the hash of the whole TOML that checkpoints of versions before the
    identity hold (they resume as this config)."""
    return config_digests(config)


def numerics_hash() -> str:
    from detachwave.kernels import source_hash
    return source_hash()


#: the run loop's plain values (numbers, bools, None) and lists of number tuples that are saved
#: when the Run has them (the set changes as the run loop grows; a missing one is not saved)
SCALARS = ("frame_index", "e_scale", "wall", "next_field", "sc_active")
SEQUENCES = ("sc_events",)


def _copy_atomic(source: Path, target: Path) -> None:
    tmp = target.with_name(target.name + ".tmp")
    shutil.copyfile(source, tmp)
    with open(tmp, "rb+") as f:
        os.fsync(f.fileno())
    os.replace(tmp, target)


def save(run) -> None:
    """Write the state of ``run`` (a :class:`~detachwave.run.procedure.Run`) to its folder atomically,
    after a copy of its result file (:data:`RESULT_COPY`; the recorder has just been synced)."""
    _copy_atomic(Path(run.recorder.path), Path(run.out_dir) / RESULT_COPY)
    arrays = {"schema_version": np.array(SCHEMA_VERSION),
              "config_hash": np.array(config_hash(run.setup.config)),
              "numerics_hash": np.array(numerics_hash()),
              "n_frames": np.array(run.recorder.n_written, dtype=np.int64)}
    nones = []
    for name in SCALARS:
        if not hasattr(run, name):
            continue
        value = getattr(run, name)
        if value is None:
            nones.append(name)
        else:
            arrays[f"run/{name}"] = np.array(value.item() if isinstance(value, np.generic) else value)
    arrays["none_fields"] = np.array(nones, dtype=str)
    for name in SEQUENCES:
        if hasattr(run, name):
            rows = [tuple(float(v) for v in row) for row in getattr(run, name)]
            width = len(rows[0]) if rows else 0
            arrays[f"seq/{name}"] = np.array(rows, dtype=np.float64).reshape(len(rows), width)
    for name, value in run.setup.integrator.state_arrays().items():
        arrays[f"integrator/{name}"] = np.asarray(value)
    names = sorted(run.snapshots)
    arrays["snapshot_names"] = np.array(names, dtype=str)
    for name in names:
        t, f_n = run.snapshots[name]
        arrays[f"snapshot/{name}/time"] = np.array(float(t))
        arrays[f"snapshot/{name}/f_n"] = np.asarray(f_n)
    recent = list(run.recent)
    arrays["recent_time"] = np.array([float(t) for t, _ in recent], dtype=np.float64)
    arrays["recent_f_n"] = (np.stack([np.asarray(f) for _, f in recent]) if recent
                            else np.zeros((0, run.setup.integrator.f_n.size)))
    entries = list(run.fields.entries) if run.fields else []
    arrays["field_time"] = np.array([float(t) for t, _ in entries], dtype=np.float64)
    arrays["field_file"] = np.array([str(n) for _, n in entries], dtype=str)
    path = Path(run.out_dir) / NAME
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        np.savez(f, **arrays)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _refuse(path: Path, why: str) -> UserInputError:
    return UserInputError(f"--resume: the checkpoint '{path}' {why}; rerun without --resume "
                          "(with --overwrite to replace the run folder)")


def stored_config_hash(out_dir: Path) -> str | None:
    """The ``config_hash`` of the checkpoint in ``out_dir`` (that member alone is read), or None
    when there is none or it cannot be read. For a look at a run under way; :func:`load` checks
    a checkpoint fully before resuming it."""
    path = Path(out_dir) / NAME
    try:
        with np.load(path, allow_pickle=False) as data:
            return str(data["config_hash"])
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile):
        return None


def load(out_dir: Path, config=None) -> dict | None:
    """The state saved in ``out_dir`` as a dict (the keys :func:`save` writes, arrays and plain
    numbers), or None when there is no checkpoint. With ``config``, a checkpoint of another config
    (or of other numerics, or of another schema) is refused (UserInputError)."""
    out_dir = Path(out_dir)
    path = out_dir / NAME
    if not path.exists():
        legacy = out_dir / LEGACY_NAME
        if legacy.exists():
            raise UserInputError(
                f"--resume: '{legacy}' is a checkpoint of an earlier detachwave version, a Python pickle; it is "
                "not loaded, because unpickling a file can run arbitrary code (a run folder shared by someone "
                "else could carry any). Rerun the case without --resume (with --overwrite to replace the "
                "folder); this version writes checkpoints as data (checkpoint.npz)")
        return None
    try:
        _check_members(path)
        with np.load(path, allow_pickle=False) as data:
            state = {key: data[key] for key in data.files}
    except UserInputError:
        raise
    except (OSError, ValueError, EOFError, KeyError, MemoryError, zipfile.BadZipFile) as err:
        raise _refuse(path, f"cannot be read ({type(err).__name__}: {err}); it is damaged or not a "
                            "detachwave checkpoint") from None
    version = int(state["schema_version"]) if "schema_version" in state else None
    if version != SCHEMA_VERSION:
        raise _refuse(path, f"has schema version {version}, this detachwave reads version {SCHEMA_VERSION}")
    if config is not None and str(state["config_hash"]) not in config_hashes(config):
        raise _refuse(path, "was written for another config than this one (its config hash differs); resume "
                            "with the same config and overrides")
    if str(state["numerics_hash"]) != numerics_hash():
        raise _refuse(path, "was written by other numerics (the kernel sources or the numba version changed: "
                            "its numerics hash differs), so the resumed run would not continue bit-identical")
    unpacked = _unpack(state, path)
    copy = out_dir / RESULT_COPY
    if copy.exists():                     # the result file as it was at the checkpoint (module docstring)
        _copy_atomic(copy, out_dir / "result.nc")
    return unpacked


def _check_members(path: Path) -> None:
    """Before NumPy allocates anything: every member of the .npz is an .npy whose header's shape x
    dtype fits in the member's stored size (a forged header could otherwise ask for any amount of
    memory), of a plain dtype (no objects), and all of them together fit in the file."""
    size = path.stat().st_size
    with zipfile.ZipFile(path) as z:
        for info in z.infolist():
            if info.compress_type != zipfile.ZIP_STORED or info.file_size > size:
                raise _refuse(path, f"has a member {info.filename!r} of {info.file_size} bytes that is compressed "
                                    f"or larger than the {size}-byte file; it is not a detachwave checkpoint")
            with z.open(info) as f:
                version = np.lib.format.read_magic(f)
                read = {(1, 0): np.lib.format.read_array_header_1_0,
                        (2, 0): np.lib.format.read_array_header_2_0}.get(version)
                if read is None:
                    raise ValueError(f"npy version {version}")
                shape, _, dtype = read(f)
            nbytes = int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
            if dtype.hasobject or nbytes > info.file_size:
                raise _refuse(path, f"has a member {info.filename!r} that announces {shape} x {dtype} "
                                    f"({nbytes} bytes) in {info.file_size} stored bytes; it is damaged or forged")


def _unpack(state: dict, path: Path) -> dict:
    try:
        out = dict(integrator={key.split("/", 1)[1]: value for key, value in state.items()
                               if key.startswith("integrator/")},
                   n_frames=int(state["n_frames"]),
                   snapshots={str(name): (float(state[f"snapshot/{name}/time"]), state[f"snapshot/{name}/f_n"])
                              for name in state["snapshot_names"]},
                   recent=[(float(t), f) for t, f in zip(state["recent_time"], state["recent_f_n"])],
                   field_entries=[(float(t), str(n)) for t, n in zip(state["field_time"], state["field_file"])])
        for key, value in state.items():
            if key.startswith("run/"):
                out[key[4:]] = value.item()
            elif key.startswith("seq/"):
                out[key[4:]] = [tuple(float(v) for v in row) for row in value]
        for name in state["none_fields"]:
            out[str(name)] = None
        for name in ("frame_index", "e_scale", "wall"):
            out[name]                      # noqa: B018  (required: KeyError below if absent)
        out.setdefault("next_field", 0.0)
        return out
    except (KeyError, ValueError, TypeError) as err:
        raise _refuse(path, f"is incomplete ({type(err).__name__}: {err})") from None


def check_state(path: Path, state: dict, integrator) -> None:
    """Refuse a checkpoint whose integrator arrays do not match this setup's shapes and dtypes."""
    current = integrator.state_arrays()
    for name, value in current.items():
        saved = state["integrator"].get(name)
        if saved is None:
            continue                      # load_state decides (e.g. sc_state of older runs)
        if saved.shape != np.shape(value) or saved.dtype != np.asarray(value).dtype:
            raise _refuse(path, f"holds integrator/{name} of shape {saved.shape} ({saved.dtype}), this setup's "
                                f"is {np.shape(value)} ({np.asarray(value).dtype})")


def check_config(out_dir: Path, config) -> None:
    stored = (Path(out_dir) / "config.toml").read_text()
    if identity_text(stored) != identity_text(config):
        raise UserInputError(f"--resume: the config differs from the one the run in '{out_dir}' started with "
                             "(config.toml there); resume with the same config and overrides")


def remove(out_dir: Path) -> None:
    (Path(out_dir) / NAME).unlink(missing_ok=True)
    (Path(out_dir) / RESULT_COPY).unlink(missing_ok=True)
