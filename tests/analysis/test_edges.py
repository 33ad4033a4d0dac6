"""Per-frame edge detection: sub-sample accuracy, polarity, hysteresis, NaN, noise frames."""
import numpy as np
import pytest

from detachwave.analysis.edges import detect_edges


def pixel_step(edges, x, rising_first=True):
    """Pixel-averaged contact of the set between consecutive edges (exact fractions)."""
    dx = x[1] - x[0]
    lo, hi = x - dx / 2, x + dx / 2
    c = np.zeros_like(x)
    bounds = np.r_[x[0] - dx, edges, x[-1] + dx] if not rising_first else np.r_[edges, x[-1] + dx]
    for a, b in zip(bounds[::2], bounds[1::2]):
        c += np.clip(np.minimum(hi, b) - np.maximum(lo, a), 0, None) / dx
    return c


@pytest.mark.parametrize("offset", [0.0, 0.13, 0.5, 0.77, 0.99])
def test_area_estimate_is_exact_for_pixel_averaged_steps(offset):
    x = 1e-4 * np.arange(40)
    truth = [x[10] + offset * 1e-4, x[25] + 0.4e-4]   # rising then falling
    c = pixel_step(truth, x)[None, :]
    e = detect_edges(c, x)
    np.testing.assert_allclose(e.position, truth, atol=1e-12)
    assert list(e.polarity) == [1, -1]


def test_binary_profile_gives_midpoints_and_polarity():
    x = np.arange(10.0)
    c = (np.arange(10) >= 4).astype(float)[None, :]
    e = detect_edges(1.0 - c, x)
    assert e.position.tolist() == [3.5] and e.polarity.tolist() == [-1]


def test_hysteresis_ignores_small_noise_and_nan_breaks_only_its_edge():
    rng = np.random.default_rng(0)
    x = np.arange(100.0)
    c = np.where((x > 30) & (x < 70), 1.0, 0.0) + rng.normal(0, 0.05, (50, 100))
    c[:, 50] = np.nan        # a dead pixel inside the contact: no edge there
    c[3, 30:32] = np.nan     # a NaN across one edge: that edge is lost in that frame only
    e = detect_edges(c, x)
    counts = np.bincount(e.frame, minlength=50)
    assert counts[3] == 1 and np.all(np.delete(counts, 3) == 2)
    assert np.all(np.abs(e.position[e.polarity == 1] - 30.5) < 0.5)


def test_noise_frames_are_rejected():
    rng = np.random.default_rng(1)
    e = detect_edges(rng.random((20, 200)), np.arange(200.0))
    assert e.frame.size == 0 and e.noisy_frames.size == 20


def test_degenerate_shapes():
    assert detect_edges(np.zeros((0, 5)), np.arange(5.0)).frame.size == 0
    assert detect_edges(np.ones((3, 1)), np.arange(1.0)).frame.size == 0
