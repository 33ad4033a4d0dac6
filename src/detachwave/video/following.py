"""Following the sample: the centre line, the patch track along it, and sampling along the line.

Pixel coordinates are (row r, column c); a user's line ``x0,y0,x1,y1`` is in image pixels with
``x`` the column and ``y`` the row, and +x of the kymograph runs from (x0, y0) to (x1, y1). The
automatic line runs through the median patch centre along the direction the patch moves (so +x is
the sample's sliding direction); a patch that does not move gets a horizontal line (+x = +column).

The sample moves 10-80 um per frame (0.05-0.4 px at 0.2 mm/px): its position along the line is a
Theil-Sen (median-slope) straight-line fit of the patch envelope's centre against time, robust to
the frames in which detachment fronts reshape the patch. The sample-frame kymograph samples the
frame at ``s_fit(t) + x``, so ``x`` is measured from the (fitted) patch centre.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage, stats

from detachwave.errors import UserInputError


@dataclass(frozen=True)
class CentreLine:
    """A straight line across the image, in pixels.

    Attributes
    ----------
    origin : ndarray, shape (2,)
        (r, c) of the point at arc length s = 0, on the image border (or the user's first point).
    direction : ndarray, shape (2,)
        Unit vector (dr, dc) of +x.
    length : float
        Arc length (px) of the part inside the image.
    source : str
        ``auto`` or ``user``.
    """

    origin: np.ndarray
    direction: np.ndarray
    length: float
    source: str

    @property
    def normal(self) -> np.ndarray:
        """Unit vector perpendicular to the line, shape (2,)."""
        return np.array([-self.direction[1], self.direction[0]])

    def points(self, s: np.ndarray) -> np.ndarray:
        """(r, c) of arc lengths ``s`` (px), shape s.shape + (2,)."""
        return self.origin + np.asarray(s, dtype=float)[..., None] * self.direction

    def project(self, r: np.ndarray, c: np.ndarray) -> np.ndarray:
        """Arc length (px) of the foot of each point (r, c) on the line."""
        return (np.asarray(r) - self.origin[0]) * self.direction[0] + (np.asarray(c) - self.origin[1]) * self.direction[1]

    def end_points_xy(self) -> list[float]:
        """``[x0, y0, x1, y1]`` (column, row) of the part inside the image."""
        end = self.points(self.length)
        return [float(self.origin[1]), float(self.origin[0]), float(end[1]), float(end[0])]


def _inside(point: np.ndarray, direction: np.ndarray, shape: tuple[int, int]) -> tuple[float, float]:
    """Arc-length interval (s_lo, s_hi) of ``point + s direction`` inside the pixel centres of ``shape``."""
    lo, hi = -np.inf, np.inf
    for axis, size in enumerate(shape):
        p, d = point[axis], direction[axis]
        if abs(d) < 1e-12:
            if not 0 <= p <= size - 1:
                return 0.0, -1.0
            continue
        a, b = (0 - p) / d, (size - 1 - p) / d
        lo, hi = max(lo, min(a, b)), min(hi, max(a, b))
    return lo, hi


def line_through(point: np.ndarray, direction: np.ndarray, shape, source: str) -> CentreLine:
    """The :class:`CentreLine` through ``point`` (r, c) along ``direction``, clipped to the image."""
    direction = np.asarray(direction, float) / np.linalg.norm(direction)
    lo, hi = _inside(np.asarray(point, float), direction, shape)
    if hi - lo < 2:
        raise UserInputError(f"the centre line through (x={point[1]:.1f}, y={point[0]:.1f}) px misses the "
                             f"{shape[1]}x{shape[0]} px image; give --line x0,y0,x1,y1 inside it")
    return CentreLine(np.asarray(point, float) + lo * direction, direction, float(hi - lo), source)


def parse_line(text: str | None, shape: tuple[int, int]) -> CentreLine | None:
    """``"x0,y0,x1,y1"`` (pixels; x = column, y = row) -> the line through both points, or None."""
    if text is None:
        return None
    try:
        x0, y0, x1, y1 = (float(v) for v in str(text).split(","))
    except ValueError:
        raise UserInputError(f"--line {text!r}: give four numbers x0,y0,x1,y1 in pixels "
                             "(x = column, y = row), e.g. --line 0,128,319,128") from None
    if (x0, y0) == (x1, y1):
        raise UserInputError(f"--line {text!r}: the two points coincide; give two distinct points")
    return line_through(np.array([y0, x0]), np.array([y1 - y0, x1 - x0]), shape, "user")


def robust_line_fit(t: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Theil-Sen ``y = slope t + intercept`` over the finite samples; (0, median) with < 3 of them."""
    good = np.isfinite(t) & np.isfinite(y)
    if good.sum() < 3:
        return 0.0, float(np.nanmedian(y)) if good.any() else 0.0
    slope, intercept, _, _ = stats.theilslopes(y[good], t[good])
    return float(slope), float(intercept)


def auto_line(times: np.ndarray, r: np.ndarray, c: np.ndarray, shape) -> CentreLine:
    """Line through the median patch centre along its motion (horizontal when it barely moves)."""
    if not np.isfinite(r).any():
        raise UserInputError("no contact patch was found in any frame; check the --frames range, "
                             "--background and --threshold (contact must be bright)")
    vr, _ = robust_line_fit(times, r)
    vc, _ = robust_line_fit(times, c)
    travel = np.hypot(vr, vc) * (np.nanmax(times) - np.nanmin(times))
    direction = np.array([vr, vc]) if travel > 0.5 else np.array([0.0, 1.0])
    return line_through(np.array([np.nanmedian(r), np.nanmedian(c)]), direction, shape, "auto")


def band_offsets(width: int) -> np.ndarray:
    """Perpendicular offsets (px) averaged across a band ``width`` pixels wide (odd: centred)."""
    if width < 1:
        raise UserInputError(f"band width {width}: give a positive number of pixels")
    return np.arange(width, dtype=float) - 0.5 * (width - 1)


def sample_along(image: np.ndarray, line: CentreLine, s: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Bilinear samples of ``image`` (rows, cols) at arc lengths ``s`` (px, shape (k,)), averaged
    over the perpendicular ``offsets`` (px); returns shape (k,)."""
    return sample_grid(image, line, s, offsets).mean(axis=0)


def edge_midpoints(profiles: np.ndarray, s: np.ndarray, threshold: float, min_span: float = 0.3) -> float:
    """Robust centre (px along the line) of a patch from its profiles parallel to the line.

    ``profiles`` (rows k, samples at arc lengths ``s``) is the normalised brightness on lines
    parallel to the centre line. On each, the first and last crossings of ``threshold`` (linearly
    interpolated: sub-pixel) give the patch's trailing and leading edges; the centre is the median
    over the profiles whose span is at least ``min_span`` of the longest, so a detached band
    inside the patch, or one touching the outline on a minority of the profiles, does not move
    it. NaN when no profile has contact.
    """
    above = profiles > threshold
    has = above.any(axis=1)
    if not has.any():
        return np.nan
    p, above = profiles[has], above[has]
    first = np.argmax(above, axis=1)
    last = above.shape[1] - 1 - np.argmax(above[:, ::-1], axis=1)
    rows = np.arange(p.shape[0])

    def crossing(inside, outside):
        b_in, b_out = p[rows, inside], p[rows, outside]
        frac = np.clip((threshold - b_out) / np.where(b_in != b_out, b_in - b_out, 1.0), 0, 1)
        return s[outside] + frac * (s[inside] - s[outside])

    lo = crossing(first, np.maximum(first - 1, 0))
    hi = crossing(last, np.minimum(last + 1, s.size - 1))
    span = hi - lo
    keep = span >= min_span * span.max()
    return float(np.median(0.5 * (lo + hi)[keep]))


def sample_grid(image: np.ndarray, line: CentreLine, s: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Bilinear samples of ``image`` on lines parallel to ``line``: shape (offsets.size, s.size)."""
    pts = line.points(s)[None, :, :] + offsets[:, None, None] * line.normal
    values = ndimage.map_coordinates(image, [pts[..., 0].ravel(), pts[..., 1].ravel()], order=1, mode="nearest")
    return values.reshape(offsets.size, s.size)


def sample_window(line: CentreLine, s_centre: np.ndarray, half_width: float) -> np.ndarray:
    """Integer offsets x (px) from the moving centre ``s_centre`` (shape (T,)) that stay inside the
    line for every frame, limited to ``|x| <= half_width``."""
    lo = max(-half_width, -float(np.min(s_centre)))
    hi = min(half_width, line.length - float(np.max(s_centre)))
    x = np.arange(np.ceil(lo), np.floor(hi) + 1.0)
    if x.size < 5:
        raise UserInputError("the contact patch leaves the field of view along the centre line; "
                             "choose a shorter --frames range or another --line")
    return x
