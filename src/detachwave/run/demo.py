"""The embedded demo: the paper's 2D case (R = 20 mm, E = 1.1 MPa, rho = 1150 kg/m^3, K/mu = 20)
sliding at 3 m/s after a 1 mm indentation, inside the detachment-wave regime of the regime map
(docs/regime-map.md). The quick variant is a coarser, shorter run for CI."""
from __future__ import annotations

DEMO = {}          # the defaults file is the paper's 2D case; the demo adds nothing to it

QUICK = {
    "geometry": {"element_size_contact": 2.0e-4},
    "loading": {"indentation_time": 1.0e-3, "hold_time": 0.8e-3, "sliding_time": 2.5e-3},
}


def demo_base(quick: bool = False) -> dict:
    return QUICK if quick else DEMO
