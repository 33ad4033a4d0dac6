"""Fixtures of the 3D tests (the helpers are in threed_helpers.py)."""
from __future__ import annotations

import pytest

from detachwave.material import NeoHookean


@pytest.fixture(scope="session")
def material():
    return NeoHookean.from_inputs(1.1e6, 1150.0, bulk_to_shear_ratio=20.0)
