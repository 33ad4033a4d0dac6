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


# the preset of the tiny plan: the [set] of tests/sweep/conftest.py's tiny sweeps (its mesh and
# times, about a second per run) goes in where {tiny_set} stands
TINY_PRESET = """\
name = "tiny"
description = "test plan"

{tiny_set}
[reference]
study = "E"
"material.youngs_modulus" = 1.0e6
"loading.sliding_velocity" = 2.0

[studies.E]
[studies.E.axes]
"material.youngs_modulus" = [1.0e6, 2.0e6]
"loading.sliding_velocity" = [2.0, 4.0]

[studies.rho]
[studies.rho.axes]
"material.density" = [1150.0, 2300.0]

[studies.3d]
skip = true
[studies.3d.axes]
"material.youngs_modulus" = [1.0e6]
"""


def write_tiny_preset(folder: Path) -> str:
    """The tiny preset's text (``TINY_PRESET``), with the [set] block of the tiny sweeps."""
    sweep = write_spec(folder, '"material.density" = [1150.0]', name="probe.toml").read_text()
    return TINY_PRESET.replace("{tiny_set}", sweep[sweep.index("[set]"):sweep.index("[axes]")].strip())


@pytest.fixture(scope="session")
def tiny_preset():
    """:func:`write_tiny_preset` as a fixture: ``tiny_preset(folder)`` is the preset's text."""
    return write_tiny_preset
