"""Tiny sweeps for the sweep machinery (about a second per point once numba's cache is warm)."""
from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

TINY_SET = textwrap.dedent("""\
    [set]
    "geometry.element_size_contact" = 5e-4
    "geometry.element_size_far" = 1e-3
    "loading.indentation_time" = 4e-4
    "loading.hold_time" = 2e-4
    "loading.sliding_time" = 3e-4
    "output.frame_interval" = 2e-6
    """)


def write_spec(folder: Path, axes: str, *, mode: str = "product", base: str = "demo",
               replicates: int = 1, extra_set: str = "", name: str = "sweep.toml") -> Path:
    """A sweep file with the tiny mesh and times in [set] and the given [axes] body."""
    path = Path(folder) / name
    path.write_text(f'base = "{base}"\nmode = "{mode}"\nreplicates = {replicates}\n'
                    f"{TINY_SET}{extra_set}\n[axes]\n{axes}\n")
    return path


@pytest.fixture
def spec_dir(tmp_path) -> Path:
    return tmp_path


@pytest.fixture(scope="session")
def make_spec():
    """:func:`write_spec` as a fixture."""
    return write_spec
