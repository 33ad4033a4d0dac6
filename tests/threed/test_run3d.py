"""A 3D run through the run loop: contract variables, contact maps across checkpoints (the
recorder closes and reopens its file there), and resume after a kill-like stop."""
import numpy as np

import detachwave as dw
from detachwave.run.demo import demo_base_3d

SMALL = ["geometry.element_size_contact=6e-4", "geometry.element_size_far=2e-3",
         "loading.indentation_time=4e-4", "loading.hold_time=2e-4", "loading.sliding_time=3e-4",
         "output.frame_interval=4e-6", "output.contact_map_interval=5e-5",
         "output.checkpoint_interval=1e-9"]            # a checkpoint (file closed and reopened) every frame


def test_3d_run_writes_the_contract_and_contact_maps(tmp_path):
    config = dw.load_config(base=demo_base_3d(True), overrides=SMALL)
    ds = dw.simulate(config, tmp_path / "r", progress=False, analyze=False)
    assert ds.attrs["termination"] == "completed" and ds.attrs["dimension"] == 3
    for name in ("contact", "gap", "contact_area", "tracked_uz", "scratch_contact", "ETOTAL", "node_normal_force"):
        assert name in ds.variables, name
    assert ds["contact_area"].attrs["units"] == "m2" and ds["normal_force"].attrs["units"] == "N"
    # maps every 50 us over 0 .. 1.0 ms (the last may fall on the end): 20 or 21
    assert ds.sizes["map_time"] in (20, 21)
    assert np.all(np.diff(ds.contact_map_time.values) > 0)
    assert float(ds.contact_map.isel(map_time=-1).max()) == 1.0     # in contact at the end
    assert abs(float(ds.ETOTAL[-1])) < 0.01 * float(ds.ALLWK[-1])


def test_3d_target_normal_force(tmp_path):
    """The secant iteration on the depth works in 3D too (force in N). On the 9 mm cap: the
    full hemisphere (20 mm tall) is far from static after SMALL's 0.6 ms of indentation and hold."""
    overrides = [o for o in SMALL if "checkpoint" not in o] + ["loading.normal_force=5.0", "loading.sliding_velocity=0",
                                                               "geometry.kind='hemisphere_cap'"]
    ds = dw.simulate(dw.load_config(base=demo_base_3d(True), overrides=overrides), tmp_path / "r",
                     progress=False, analyze=False)
    assert abs(ds.attrs["normal_force_reached"] - 5.0) <= 0.05
