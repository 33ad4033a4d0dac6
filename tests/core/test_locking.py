"""Rung 7: no volumetric locking at K/mu = 1000 (nu = 0.4995)."""
from __future__ import annotations

import pytest

from test_contact import hertz_indentation


@pytest.mark.slow
def test_hertz_half_width_at_K_over_mu_1000():
    """Hertz b = sqrt(4 P' R / (pi E*)), E* = E / (1 - nu^2) with nu = 0.4995, within 3 % (the
    same budget as at K/mu = 20: linear Hertz O(b/R), finite body). A locking element would be
    far stiffer in the near-incompressible contact zone, so P' at a given indentation would rise
    and the pressure profile would lose its Hertz shape: b from the surface gap (which knows only
    the shape) would not match b from the load."""
    h = 2e-4
    P, b_h, b_gap, x_last = hertz_indentation(h, ("material.bulk_to_shear_ratio=1000",))
    assert b_gap == pytest.approx(b_h, rel=0.03)
    assert abs(x_last - b_h) < 0.5 * h
    P20, *_ = hertz_indentation(h)
    # same indentation depth: at most a few % stiffer (E* grows 1/(1 - nu^2): 0.7754 -> 0.7502, +3.4 %)
    assert P / P20 == pytest.approx(1.0, abs=0.1)
