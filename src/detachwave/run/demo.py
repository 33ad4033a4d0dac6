"""The embedded demos, as config dicts. 2D: the paper's case (R = 20 mm, E = 1.1 MPa, rho = 1150
kg/m^3, K/mu = 20) sliding at 3 m/s after a 1 mm indentation, inside the detachment-wave regime
of the regime map (docs/regime-map.md). 3D: the full hemisphere of the same radius and material
(configs/paper_3d.toml). The quick variants are coarser, shorter runs for CI."""
from __future__ import annotations

DEMO = {}          # the defaults file is the paper's 2D case; the demo adds nothing to it

QUICK = {
    "geometry": {"element_size_contact": 2.0e-4},
    "loading": {"indentation_time": 1.0e-3, "hold_time": 0.8e-3, "sliding_time": 2.5e-3},
}

DEMO_3D = {
    "geometry": {"kind": "hemisphere", "radius": 0.020,
                 "element_size_contact": 2.0e-4, "element_size_far": 1.0e-3, "fine_zone_width": 0.0108},
    "output": {"frame_interval": 2.0e-6, "kymograph_spacing": 2.0e-4},
}
QUICK_3D = {
    "geometry": {**DEMO_3D["geometry"], "element_size_contact": 4.0e-4, "element_size_far": 1.5e-3,
                 "fine_zone_width": 0.0108},
    "loading": QUICK["loading"],
    "output": {"frame_interval": 4.0e-6, "kymograph_spacing": 4.0e-4},
}


def demo_base(quick: bool = False, three_d: bool = False) -> dict:
    """Config dict of ``detachwave demo [--3d] [--quick]``."""
    if three_d:
        return QUICK_3D if quick else DEMO_3D
    return QUICK if quick else DEMO


def demo_base_3d(quick: bool = False) -> dict:
    """Config dict of ``detachwave demo --3d [--quick]``."""
    return demo_base(quick, three_d=True)


# the pendulum pass (docs/pendulum.md): the configs shipped in detachwave/configs, coarser when quick
PENDULUM_QUICK = {"geometry": {"element_size_contact": 2.0e-4}, "output": {"frame_interval": 4.0e-6}}
PENDULUM_QUICK_3D = {"geometry": {"element_size_contact": 4.0e-4, "element_size_far": 1.5e-3},
                     "output": {"frame_interval": 4.0e-6, "kymograph_spacing": 4.0e-4}}


def pendulum_config_path(three_d: bool = False):
    """The shipped config of ``detachwave demo --pendulum [--3d]`` (package data)."""
    from importlib import resources
    return resources.files("detachwave.configs") / ("pendulum_3d.toml" if three_d else "pendulum.toml")


def pendulum_demo_base(quick: bool = False, three_d: bool = False) -> dict:
    """Config dict of ``detachwave demo --pendulum [--3d] [--quick]``: the shipped config's tables,
    with the quick mesh when ``quick``."""
    from detachwave.config.load import tomllib
    base = tomllib.loads(pendulum_config_path(three_d).read_text())
    if quick:
        for section, values in (PENDULUM_QUICK_3D if three_d else PENDULUM_QUICK).items():
            base.setdefault(section, {}).update(values)
    return base
