"""output.contact_gap, the absolute contact measure (issue 14), and brightness(time, x).

Independent truths: a node at a known height counts as contact exactly when the height is below
the absolute gap, whatever the element size; brightness is exp(-h / d) of the known heights (to
round-off); the default gap is the TIR evanescent depth lambda / (4 pi sqrt(n1^2 sin^2 theta -
n2^2)) of the documented values; and contact_gap / contact_tolerance are alternatives (both: a
UserInputError; the older contact_tolerance alone still works).

The state is synthetic: a 2D block (kind = "block", depth 0) whose bottom nodes are lifted to
chosen heights, sampled by :class:`~detachwave.run.frames.FrameSampler` as a run does at a frame.
"""
import numpy as np
import pytest

import detachwave as dw
from detachwave.config.schema import TIR_DEPTH
from detachwave.errors import UserInputError
from detachwave.run.frames import FrameSampler
from detachwave.run.setup import build

D = 1.0e-7                                    # m, the default contact gap and evanescent depth


def block_setup(h: float, *extra: str):
    """A 4 mm x 2 mm 2D block of element size h, kymograph on the nodes (spacing h)."""
    config = dw.load_config(overrides=[
        "geometry.kind='block'", "geometry.width=4e-3", "geometry.height=2e-3",
        f"geometry.element_size_contact={h}", f"geometry.element_size_far={h}",
        f"output.kymograph_spacing={h}", *extra])
    return build(config)


def lift(setup, heights_of_x, status_of_x):
    """Bottom nodes at heights heights_of_x(x) (m), status status_of_x(x); the rest at rest."""
    ig, X = setup.integrator, setup.mesh.nodes
    x = X[setup.bottom, 0]
    ig.u[:] = 0.0
    ig.u[setup.bottom, 1] = heights_of_x(x)
    ig.status[:] = status_of_x(x)


def heights(x):
    """Open nodes: 0.5 d for x < 0 (hovering, below the gap), 3 d from x = 1 mm on, 0 (stick) between
    (the limits lie between nodes at both element sizes used)."""
    return np.where(x < -1e-5, 0.5 * D, np.where(x > 0.99e-3, 3.0 * D, 0.0))


def status(x):
    return np.where((x > -1e-5) & (x < 0.99e-3), 1, 0)


def test_default_gap_is_the_tir_evanescent_depth():
    """d = lambda / (4 pi sqrt(n1^2 sin^2 theta - n2^2)), lambda = 500 nm, n1 = 1.52 (glass),
    n2 = 1 (the air gap), theta = 45 deg: 101.0 nm; the default is that, rounded to 100 nm."""
    lam, n1, n2, theta = 500e-9, 1.52, 1.0, np.radians(45.0)
    d = lam / (4 * np.pi * np.sqrt(n1 ** 2 * np.sin(theta) ** 2 - n2 ** 2))
    assert d == pytest.approx(101.0e-9, rel=1e-3)
    out = dw.load_config().output
    assert out.contact_gap == TIR_DEPTH == out.evanescent_depth
    assert out.contact_gap == pytest.approx(d, rel=0.02)
    assert out.contact_tolerance is None
    assert out.contact_threshold(1e-4) == out.contact_threshold(2.5e-5) == out.contact_gap


@pytest.mark.parametrize("h", [2e-4, 5e-5])
def test_a_node_counts_by_its_absolute_gap_at_every_mesh(h):
    """The hovering nodes (0.5 d) count, those at 3 d do not, at both element sizes; the contact
    length is then that of the segments whose two ends count, x in [-2, 1 - h] mm, and half the
    segment across to the first 3 d node: 3 mm - 2 h + |(h, 0.5 d)| + |(h, 3 d)| / 2."""
    setup = block_setup(h)
    lift(setup, heights, status)
    sampler = FrameSampler(setup)
    assert sampler.tol == D
    record = sampler()
    grid = setup.grid
    on = grid < 0.99e-3
    assert on.sum() == round(3e-3 / h) and (~on).sum() == round(1e-3 / h) + 1
    assert np.allclose(sampler.contact[on], 1.0, rtol=0, atol=1e-12)
    assert np.allclose(sampler.contact[~on], 0.0, rtol=0, atol=1e-12)
    expected = 3e-3 - 2 * h + np.hypot(h, 0.5 * D) + 0.5 * np.hypot(h, 3 * D)
    assert record["contact_length"] == pytest.approx(expected, rel=1e-12)
    # the tracked node (x = 0) sticks; its raw status is kept
    assert record["tracked_status"] == 1.0


def test_the_old_mesh_relative_tolerance_differs_by_mesh():
    """The older measure counts 3 d nodes at 0.2 mm (0.05 h = 10 um > 0.3 um) -- the reason for
    the absolute gap -- and gives the raw status at 0."""
    setup = block_setup(2e-4, "output.contact_tolerance=0.05")
    lift(setup, heights, status)
    sampler = FrameSampler(setup)
    assert sampler.tol == pytest.approx(0.05 * 2e-4, rel=1e-15)
    sampler()
    assert np.allclose(sampler.contact, 1.0, rtol=0, atol=1e-12)
    setup = block_setup(2e-4, "output.contact_gap=0")
    lift(setup, heights, status)
    sampler = FrameSampler(setup)
    sampler()
    assert sampler.tol == 0.0
    assert np.allclose(sampler.contact, status(setup.grid), rtol=0, atol=1e-12)     # the raw status


def test_brightness_is_exp_of_the_height():
    """brightness = exp(-h / d) to round-off at every grid point, h the surface's known height
    (here a smooth profile h(x) = 2 d (1 + sin(2 pi x / 4 mm)) of open nodes above the gap, and 0
    at the stuck nodes); = exp(-gap / d) where the gap is not zeroed by the contact measure."""
    h = 1e-4
    setup = block_setup(h, "output.evanescent_depth=2e-7")
    def profile(x):
        return np.where(np.abs(x) < 0.25e-3, 0.0, 2 * D * (1 + np.sin(2 * np.pi * x / 4e-3)) + 2 * D)
    lift(setup, profile, lambda x: np.where(np.abs(x) < 0.25e-3, 2, 0))
    sampler = FrameSampler(setup)
    sampler()
    grid = setup.grid
    inside = np.abs(grid) <= 2e-3 + 1e-12
    truth = np.exp(-profile(grid) / 2e-7)
    assert np.allclose(sampler.brightness[inside], truth[inside], rtol=1e-12, atol=0)
    assert np.allclose(sampler.brightness[inside], np.exp(-sampler.gap[inside] / 2e-7), rtol=1e-12, atol=0)
    assert np.all(sampler.brightness[~inside] == 0.0)
    # a hovering node (0.5 d, counted as contact, gap 0) is lit exp(-0.5 d / depth), not 1
    setup = block_setup(h)
    lift(setup, heights, status)
    sampler = FrameSampler(setup)
    sampler()
    k = int(np.argmin(np.abs(setup.grid + 1e-3)))
    assert sampler.gap[k] == 0.0 and sampler.contact[k] == 1.0
    assert sampler.brightness[k] == pytest.approx(np.exp(-0.5), rel=1e-12)


def test_both_measures_are_refused(tmp_path):
    path = tmp_path / "both.toml"
    path.write_text("[output]\ncontact_gap = 2e-7\ncontact_tolerance = 0.05\n")
    with pytest.raises(UserInputError, match="contact_gap.*contact_tolerance.*not both"):
        dw.load_config(path)


def test_an_old_config_with_contact_tolerance_still_loads(tmp_path):
    """contact_tolerance alone replaces the default contact_gap (its alternative), and the
    config written to the run folder (to_dict) loads back to the same."""
    from detachwave.config.load import build as build_config, to_dict
    path = tmp_path / "old.toml"
    path.write_text("[output]\ncontact_tolerance = 0.05\n")
    config = dw.load_config(path)
    assert config.output.contact_tolerance == 0.05 and config.output.contact_gap is None
    assert config.output.contact_threshold(1e-4) == pytest.approx(5e-6, rel=1e-15)
    assert build_config(to_dict(config)) == config
    # an override of the gap on top of the old file replaces its tolerance
    config = dw.load_config(path, overrides=["output.contact_gap=3e-7"])
    assert config.output.contact_tolerance is None and config.output.contact_threshold(1e-4) == 3e-7


def test_hertz_half_width_from_the_contact_measure():
    """The demo's full half-disk at its defaults (h = 0.1 mm, indentation 1 mm), frictionless, at
    the end of the hold: the contact measure's half-width, contact_length / 2, within 2 % of Hertz.

    Truths: Hertz's b = sqrt(4 P' R / (pi E*)) from the measured load P', and the half-width the
    absolute gap sees, b_d > b where the Hertz separation b^2/(2R) (r sqrt(r^2 - 1) - acosh r)
    equals contact_gap (+0.2 % here). Error budget: the node-wise measure is exact to within h/2
    at each edge (the segment across the edge counts half), 1.1 % of b = 4.5 mm, and linear
    (half-space) Hertz is itself off by ~1-2 % at this b/R = 0.23 (its b fitted to the gap of the
    first open node: -1.8 %). Measured: -1.7 % against b_d, -1.5 % against b (at h = 0.05 mm
    -1.2 % and -0.9 %: it converges). The older measure (gaps below 0.05 h) would add ~3 %.
    ~10 s."""
    from scipy.optimize import brentq
    from hertz_fit import hertz_gap, settled_load
    config = dw.load_config(overrides=["loading.sliding_velocity=0", "contact.static_friction=0",
                                       "contact.kinetic_friction=0", "output.frame_interval=1e-5"])
    assert config.output.contact_gap == TIR_DEPTH and config.geometry.element_size_contact == 1e-4
    setup = build(config)
    R, P = config.geometry.radius, settled_load(setup)
    b = np.sqrt(4 * P * R / (np.pi * setup.model.material.plane_strain_modulus))
    b_d = brentq(lambda x: hertz_gap(x, b, R) - config.output.contact_gap, b * (1 + 1e-12), 2 * b)
    assert 1.0 < b_d / b < 1.01
    half = 0.5 * FrameSampler(setup)()["contact_length"]
    assert half == pytest.approx(b_d, rel=0.02)
    assert half == pytest.approx(b, rel=0.02)


def test_result_nc_has_brightness_beside_the_kymograph(tmp_path):
    """A short coarse run of the full half-disk through the run loop: result.nc holds
    brightness(time, x) with the contract's CF attributes, = exp(-gap / d) (float32 round-off)
    where the surface is open above the gap (both nodes of the segment: there the gap is the
    height), near 1 where it is in contact, 0 outside the body; the contact measure is recorded as
    contact_gap_tolerance = contact_gap (m). The depth is set to 0.2 mm here (not the TIR 0.1 um)
    so that the coarse run's open gaps (> 10 um) are lit."""
    from detachwave import contract as C
    DEPTH = 2e-4
    cfg = dw.load_config(overrides=[
        "geometry.element_size_contact=5e-4", "geometry.element_size_far=2e-3", "geometry.fine_zone_width=0.006",
        "loading.indentation_time=4e-4", "loading.hold_time=2e-4", "loading.sliding_time=1e-4",
        "loading.indentation_depth=5e-4", "output.frame_interval=2e-5", "output.kymograph_spacing=2e-4",
        f"output.evanescent_depth={DEPTH}"])
    ds = dw.simulate(cfg, tmp_path / "r", progress=False, analyze=False)
    assert ds.attrs["termination"] == "completed"
    assert ds.brightness.dims == ("time", "x") and ds.brightness.dtype == np.float32
    for key, value in C.VARIABLES["brightness"].attrs(2).items():
        assert ds.brightness.attrs[key] == value
    assert ds.brightness.attrs["units"] == "1"
    assert float(ds.contact_gap_tolerance) == D and float(ds.evanescent_depth) == DEPTH
    gap, bright, contact = (ds[v].values.astype(float) for v in ("gap", "brightness", "contact"))
    open_ = np.isfinite(gap) & (gap > D) & (contact == 0.0)     # both ends of the segment open: gap = height
    assert open_.sum() > 100 and np.sum(bright[open_] > 0.1) > 20
    assert np.allclose(bright[open_], np.exp(-gap[open_] / DEPTH), rtol=1e-5, atol=1e-30)
    assert np.all(bright[np.isnan(gap)] == 0.0)
    touching = (contact == 1.0) & (gap == 0.0)
    assert touching.sum() > 10 and np.all(bright[touching] > np.exp(-D / DEPTH))
    assert np.all((bright >= 0) & (bright <= 1))
