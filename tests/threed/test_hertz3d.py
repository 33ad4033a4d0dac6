"""Contact rung: quasi-static indentation of the hemisphere, contact radius against Hertz
a = (3 F R / (4 E*))^(1/3) within 3 % at small load (slow: ~250k hexes, ~10^4 steps)."""
from __future__ import annotations

import numpy as np
import pytest

from detachwave.config.load import load_config
from detachwave.run.frames import FrameSampler
from detachwave.run.setup import build


@pytest.mark.slow
def test_hertz_contact_radius():
    cfg = load_config(base={
        "geometry": {"kind": "hemisphere_cap", "element_size_contact": 1.5e-4, "element_size_far": 1.0e-3,
                     "fine_zone_width": 0.0108},
        "loading": {"indentation_depth": 0.3e-3, "indentation_time": 2e-3, "hold_time": 2e-3,
                    "sliding_velocity": 0.0},
        # the raw contact status: the gap tolerance (near-contact counts as contact, for the
        # kymographs) inflates the area by ~13 % at this mesh and is not Hertz's contact
        "output": {"frame_interval": 1e-5, "contact_tolerance": 0.0},
    })
    setup = build(cfg)
    sample = FrameSampler(setup)
    setup.integrator.advance_to(setup.schedule.end)
    s = sample()
    a = np.sqrt(s["contact_area"] / np.pi)
    mat = setup.model.material
    hertz = (3 * s["normal_force"] * cfg.geometry.radius / (4 * mat.plane_strain_modulus)) ** (1 / 3)
    assert abs(a / hertz - 1) < 0.03
