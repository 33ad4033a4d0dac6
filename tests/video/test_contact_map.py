"""Otsu, normalisation and the contact patch on images with known answers."""
import numpy as np
import pytest

from detachwave.errors import UserInputError
from detachwave.video import contact_map as cm


def disk(shape, centre, radius):
    r, c = np.mgrid[:shape[0], :shape[1]]
    return np.clip(0.5 + radius - np.hypot(r - centre[0], c - centre[1]), 0, 1)


def test_otsu_splits_two_populations(rng):
    values = np.r_[rng.normal(100, 5, 5000), rng.normal(300, 5, 2000)]
    assert 150 < cm.otsu_threshold(values) < 250


def test_normaliser_maps_dark_and_contact_to_0_and_1(rng):
    frames = 200 + 2000 * disk((40, 60), (20, 30), 10)[None] + rng.normal(0, 10, (3, 40, 60))
    norm = cm.build_normaliser(frames)
    b = norm(frames[0])
    assert b[20, 30] == pytest.approx(1, abs=0.05) and b[0, 0] == pytest.approx(0, abs=0.05)
    assert norm.threshold_method == "otsu" and 0.2 < norm.threshold < 0.8
    assert cm.build_normaliser(frames, threshold=0.4).threshold == 0.4
    with pytest.raises(UserInputError, match="--threshold"):
        cm.build_normaliser(frames, threshold=1.5)
    with pytest.raises(UserInputError, match="contrast"):
        cm.build_normaliser(np.full((2, 5, 5), 7.0))


def test_background_subtraction_removes_uneven_light(rng):
    light = np.linspace(100, 1500, 60)[None, :] * np.ones((40, 1))
    frames = light + 2000 * disk((40, 60), (20, 30), 8)[None]
    norm = cm.build_normaliser(frames, background=light)
    mask = norm(frames[0]) > norm.threshold
    assert mask.sum() == pytest.approx(np.pi * 64, rel=0.05)


def test_patch_centroid_and_envelope_ignore_a_detached_band():
    image = disk((60, 80), (30.25, 40.4), 15)
    image[:, 36:40] = 0.0                                  # a detached band across the patch
    patch = cm.measure_patch(image, 0.5)
    assert patch.n_components == 2
    assert patch.envelope_r == pytest.approx(30.25, abs=0.05)
    assert patch.envelope_c == pytest.approx(40.4, abs=0.3)
    empty = cm.measure_patch(np.zeros((5, 5)), 0.5)
    assert empty.area == 0 and np.isnan(empty.centroid_r)
