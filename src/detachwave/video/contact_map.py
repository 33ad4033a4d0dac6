"""From TIR frames to contact maps: background, normalisation, segmentation, the contact patch.

Total internal reflection: glass in real contact with the elastomer is bright, the rest dark.

1. **Background** (optional): a frame without contact (``background=N``) or the median of frames
   ``START:STOP`` before contact is subtracted pixel by pixel (uneven illumination, dust).
2. **Normalisation**: brightness ``b = (I - dark) / (bright - dark)``, where ``dark`` and
   ``bright`` are the medians of the pixels below and above Otsu's threshold over frames sampled
   through the video, so the non-contact is ~0 and the typical contact ~1; ``b`` is clipped to 0..1.
3. **Segmentation**: contact where ``b > threshold``, Otsu's threshold of the normalised histogram
   by default (a stated method), or the user's ``--threshold`` (0..1, normalised units).
4. **Patch**: the largest connected component (scipy.ndimage, 8-connected) gives the patch's area
   and centroid; its *envelope*, the convex hull of all components at least 5 % of its size
   (weighted by the brightness near its outline, for sub-pixel accuracy), gives a centre that a
   detached band inside the patch does not move (used to follow the sample).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.spatial import ConvexHull, QhullError

from detachwave.errors import UserInputError

EIGHT_CONNECTED = np.ones((3, 3), dtype=bool)
SIGNIFICANT_FRACTION = 0.05


def otsu_threshold(values: np.ndarray, bins: int = 256) -> float:
    """Otsu's threshold of ``values`` (any shape): maximises the between-class variance.

    Returns the threshold in the units of ``values`` (a bin edge; the middle of the plateau when
    an empty gap separates the classes). With a single distinct value the value itself is returned.
    """
    v = np.asarray(values, dtype=np.float64).ravel()
    v = v[np.isfinite(v)]
    lo, hi = (float(v.min()), float(v.max())) if v.size else (0.0, 0.0)
    if hi <= lo:
        return lo
    counts, edges = np.histogram(v, bins=bins, range=(lo, hi))
    centres = 0.5 * (edges[:-1] + edges[1:])
    w0 = np.cumsum(counts)[:-1].astype(float)
    w1 = v.size - w0
    m0 = np.cumsum(counts * centres)[:-1]
    mu0 = m0 / np.maximum(w0, 1)
    mu1 = (np.sum(counts * centres) - m0) / np.maximum(w1, 1)
    between = w0 * w1 * (mu0 - mu1) ** 2
    best = np.flatnonzero(between >= between.max() * (1 - 1e-9))      # a plateau across an empty gap
    return float(0.5 * (edges[1:][best[0]] + edges[1:][best[-1]]))


@dataclass(frozen=True)
class ContactNormaliser:
    """Maps frames of counts to brightness 0..1 (contact ~1); see the module docstring.

    Attributes
    ----------
    background : ndarray or None
        Shape (rows, cols), counts subtracted from each frame; None for no background.
    dark, bright : float
        Levels (counts, after background) mapped to 0 and 1.
    threshold : float
        Contact threshold on the normalised brightness.
    threshold_method : str
        ``otsu`` or ``user``.
    """

    background: np.ndarray | None
    dark: float
    bright: float
    threshold: float
    threshold_method: str

    def corrected(self, frame: np.ndarray) -> np.ndarray:
        """Counts minus the background, float32, shape (rows, cols)."""
        frame = np.asarray(frame, dtype=np.float32)
        return frame - self.background if self.background is not None else frame

    def __call__(self, frame: np.ndarray) -> np.ndarray:
        """Normalised brightness 0..1, float32, shape (rows, cols)."""
        b = (self.corrected(frame) - np.float32(self.dark)) / np.float32(self.bright - self.dark)
        return np.clip(b, 0.0, 1.0)


def background_frame(reader, spec: int | tuple[int, int] | None) -> np.ndarray | None:
    """The background (counts, float32 (rows, cols)): frame ``N``, the median of ``START:STOP``, or None."""
    if spec is None:
        return None
    start, stop = (spec, spec + 1) if isinstance(spec, (int, np.integer)) else spec
    if not 0 <= start < stop <= len(reader):
        raise UserInputError(f"--background {spec}: the file has frames 0..{len(reader) - 1}; give a "
                             "frame (or START:STOP range) taken before contact")
    stack = np.stack([f for _, f in reader.iter_frames(start, stop)]).astype(np.float32)
    return np.median(stack, axis=0)


def build_normaliser(sample_frames: np.ndarray, background: np.ndarray | None = None,
                     threshold: float | None = None) -> ContactNormaliser:
    """Normaliser from frames sampled through the video (shape (k, rows, cols), counts)."""
    corrected = np.asarray(sample_frames, dtype=np.float32)
    if background is not None:
        corrected = corrected - background
    split = otsu_threshold(corrected)
    low, high = corrected[corrected <= split], corrected[corrected > split]
    if low.size == 0 or high.size == 0 or np.median(high) <= np.median(low):
        raise UserInputError("the frames show no contrast between contact and non-contact (uniform "
                             "images); check the file, the --frames range and the --background frame")
    dark, bright = float(np.median(low)), float(np.median(high))
    if threshold is None:
        norm = np.clip((corrected - dark) / (bright - dark), 0.0, 1.0)
        return ContactNormaliser(background, dark, bright, otsu_threshold(norm), "otsu")
    if not 0.0 < threshold < 1.0:
        raise UserInputError(f"--threshold {threshold}: the contact threshold is on the normalised "
                             "brightness and must lie strictly between 0 and 1 (e.g. 0.5)")
    return ContactNormaliser(background, dark, bright, float(threshold), "user")


@dataclass(frozen=True)
class Patch:
    """The contact patch of one frame (pixel units; rows ``r``, columns ``c``; NaN when none).

    Attributes
    ----------
    area : float
        Pixels of the largest connected component.
    centroid_r, centroid_c : float
        Its brightness-weighted centroid.
    envelope_r, envelope_c, envelope_area : float
        Centre and (weighted) area of the envelope of the significant components (see :func:`envelope`).
    n_components : int
        Connected components of the contact mask.
    """

    area: float
    centroid_r: float
    centroid_c: float
    envelope_r: float
    envelope_c: float
    envelope_area: float
    n_components: int


def hull_mask(mask: np.ndarray) -> np.ndarray:
    """Pixels (rows, cols) whose centres lie in the convex hull of the pixel squares of ``mask``."""
    edge = mask & ~ndimage.binary_erosion(mask)
    rc = np.argwhere(edge).astype(float)
    corners = (rc[:, None, :] + np.array([[-.5, -.5], [-.5, .5], [.5, -.5], [.5, .5]])).reshape(-1, 2)
    try:
        hull = ConvexHull(corners)
    except (QhullError, ValueError):
        return mask.copy()
    from matplotlib.path import Path
    (r0, c0), (r1, c1) = rc.min(axis=0).astype(int), rc.max(axis=0).astype(int)
    rr, cc = np.mgrid[r0:r1 + 1, c0:c1 + 1]
    inside = Path(corners[hull.vertices]).contains_points(np.c_[rr.ravel(), cc.ravel()], radius=1e-9)
    out = np.zeros_like(mask)
    out[r0:r1 + 1, c0:c1 + 1] = inside.reshape(rr.shape)
    return out | mask


def envelope(mask: np.ndarray, brightness: np.ndarray, rim: int = 2) -> tuple[float, float, float]:
    """Area (px) and centre (r, c) of the patch envelope: the convex hull of ``mask`` weighted 1,
    plus the ``brightness`` of the ``rim`` pixels just outside it (the partly covered pixels, for
    sub-pixel accuracy). A detached band inside the patch does not move the centre."""
    hull = hull_mask(mask)
    rim_mask = ndimage.binary_dilation(hull, iterations=rim) & ~hull
    weight = np.where(hull, 1.0, np.where(rim_mask, brightness, 0.0))
    total = weight.sum()
    if total <= 0:
        return 0.0, np.nan, np.nan
    r, c = ndimage.center_of_mass(weight)
    return float(total), float(r), float(c)


def measure_patch(brightness: np.ndarray, threshold: float) -> Patch:
    """The contact :class:`Patch` of one normalised frame (shape (rows, cols), 0..1)."""
    labels, n = ndimage.label(brightness > threshold, structure=EIGHT_CONNECTED)
    if n == 0:
        return Patch(0.0, np.nan, np.nan, np.nan, np.nan, 0.0, 0)
    sizes = np.bincount(labels.ravel())[1:]
    big = int(np.argmax(sizes)) + 1
    r, c = ndimage.center_of_mass(brightness, labels, big)
    keep = np.flatnonzero(sizes >= SIGNIFICANT_FRACTION * sizes.max()) + 1
    env_area, env_r, env_c = envelope(np.isin(labels, keep), brightness)
    return Patch(float(sizes[big - 1]), float(r), float(c), env_r, env_c, env_area, int(n))
