"""Synthetic TIR videos with a known truth, and simulations rendered as TIR videos.

**Known contact history** (:class:`ContactHistory`): a circular contact patch of radius ``R`` moves
across the camera at the sample velocity; detachment fronts (:class:`DetachmentFront`) cross it at
known speeds (relative to the sample), each leaving a detached band behind it that reattaches
``open_time`` later (so both edges of the band move at the front's speed). The contact fraction of
each pixel is area-weighted (box filter: exact for fronts perpendicular to the pixel rows, an
edge-distance estimate along the patch outline), then the camera (:class:`Camera`) applies

    I / white = background + (contact_level - background) * (contact (*) Gaussian(blur_sigma_px))

shot noise (Poisson photo-electrons, ``full_well`` at white), and quantisation to ``bits`` bits.

**Simulations** (:func:`render_gap_video`): a result's ``gap(time, x)`` (m) is seen through the
evanescent field of total internal reflection, intensity ``~ exp(-gap / depth)`` with penetration
depth ``depth`` (default 100 nm, typical of visible light at glass/air TIR near the critical angle);
the 2D section is drawn as a band as wide as the largest contact length, in the glass frame
(the sample moves at minus the substrate velocity) so that it looks like the experiment.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from detachwave.video.writers import write_video

DEFAULT_PENETRATION_DEPTH = 100e-9


@dataclass(frozen=True)
class DetachmentFront:
    """A detachment front in the sample frame (x along the sliding direction from the patch centre).

    t_start (s), x_start and x_end (m): where it starts and where it leaves the patch; velocity
    (m/s, signed, relative to the sample); open_time (s): how long the surface stays detached.
    """

    t_start: float
    x_start: float
    x_end: float
    velocity: float
    open_time: float = 2e-4

    def band(self, t: float) -> tuple[float, float] | None:
        """Detached interval (lo, hi) in m at time ``t`` (s), or None."""
        lead = self.x_start + self.velocity * (t - self.t_start)
        trail = lead - self.velocity * self.open_time
        lo_path, hi_path = sorted((self.x_start, self.x_end))
        lead, trail = np.clip([lead, trail], lo_path, hi_path)
        lo, hi = min(lead, trail), max(lead, trail)
        return (lo, hi) if hi > lo else None


@dataclass(frozen=True)
class ContactHistory:
    """A moving contact patch and the fronts that cross it.

    patch_radius (m); sample_velocity (m/s, along +column of the image); start (x, y) of the patch
    centre at t = 0 in m from pixel (0, 0) (x along columns, y along rows); fronts.
    """

    patch_radius: float = 5e-3
    sample_velocity: float = 2.0
    start: tuple[float, float] = (0.02, 0.0064)
    fronts: tuple[DetachmentFront, ...] = ()


@dataclass(frozen=True)
class Camera:
    """A TIR high-speed camera (defaults: the paper's Phantom v2511 at 100 kfps, 0.2 mm/px, 12 bit)."""

    frame_shape: tuple[int, int] = (256, 320)
    pixel_size: float = 2e-4
    frame_rate: float = 100_000.0
    bits: int = 12
    blur_sigma_px: float = 0.7
    full_well: float = 4000.0
    background: float = 0.08
    contact_level: float = 0.8
    seed: int = 0

    @property
    def white(self) -> int:
        return 2 ** self.bits - 1


def _pixel_grid(camera: Camera) -> tuple[np.ndarray, np.ndarray]:
    rows, cols = camera.frame_shape
    return (np.arange(cols) * camera.pixel_size)[None, :], (np.arange(rows) * camera.pixel_size)[:, None]


def _box_cover(lo: float, hi: float, centre: np.ndarray, h: float) -> np.ndarray:
    """Fraction of each pixel [centre - h/2, centre + h/2] covered by [lo, hi]."""
    return np.clip((np.minimum(hi, centre + h / 2) - np.maximum(lo, centre - h / 2)) / h, 0.0, 1.0)


def contact_field(history: ContactHistory, camera: Camera, t: float) -> np.ndarray:
    """Contact fraction 0..1 of each pixel at time ``t`` (s), shape ``camera.frame_shape``."""
    X, Y = _pixel_grid(camera)
    h = camera.pixel_size
    a = X - (history.start[0] + history.sample_velocity * t)          # along the sliding direction
    b = Y - history.start[1]
    r = np.sqrt(a * a + b * b)
    contact = np.clip(0.5 + (history.patch_radius - r) / h, 0.0, 1.0)
    detached = np.zeros_like(a)
    for front in history.fronts:
        band = front.band(t)
        if band is not None:
            detached = np.maximum(detached, _box_cover(band[0], band[1], a, h))
    return contact * (1.0 - detached)


def expose(contact: np.ndarray, camera: Camera, rng: np.random.Generator) -> np.ndarray:
    """Contact fraction (rows, cols) -> camera counts (uint16): blur, shot noise, quantisation."""
    blurred = ndimage.gaussian_filter(contact, camera.blur_sigma_px) if camera.blur_sigma_px > 0 else contact
    level = camera.background + (camera.contact_level - camera.background) * blurred
    electrons = rng.poisson(np.clip(level, 0, None) * camera.full_well) if camera.full_well else level
    counts = np.round(np.asarray(electrons, float) / (camera.full_well or 1.0) * camera.white)
    return np.clip(counts, 0, camera.white).astype(np.uint16)


def render_frames(history: ContactHistory, camera: Camera, n_frames: int) -> np.ndarray:
    """Frames of the history at ``camera.frame_rate``, shape (n_frames, rows, cols), uint16 counts."""
    rng = np.random.default_rng(camera.seed)
    return np.stack([expose(contact_field(history, camera, k / camera.frame_rate), camera, rng)
                     for k in range(n_frames)])


def render_video(path, history: ContactHistory, camera: Camera, n_frames: int, kind: str):
    """Render the history and write it as ``kind`` (see :data:`detachwave.video.writers.WRITERS`)."""
    frames = render_frames(history, camera, n_frames)
    return write_video(path, frames, kind=kind, frame_rate=camera.frame_rate,
                       pixel_size=camera.pixel_size, white=camera.white)


@dataclass(frozen=True)
class GapRendering:
    """How :func:`render_gap_video` draws a 2D result: depth (m), frame (``glass`` or ``sample``)."""

    depth: float = DEFAULT_PENETRATION_DEPTH
    frame: str = "glass"
    camera: Camera = field(default_factory=lambda: Camera(frame_shape=(64, 256)))


def glass_travel(ds):
    """``s(t)`` (m): how far the glass has moved along +x under the sample since the result's first
    frame, the shift from the result's (sample) frame to the glass's. A two-step run slides at
    the constant ``sliding_velocity`` (``V (t - t_0)``, as before the pendulum existed); a pendulum
    pass (``loading_mode = "pendulum"``) at the arm's own speed, so its ``substrate_displacement(time)``
    (the glass's travel relative to the sample) is followed, from the arc's lowest point
    (``pendulum_bottom_time``): the camera looks where the sample passes lowest, as in the
    experiment, and the patch crosses the field of view from one side to the other."""
    t_sim = np.asarray(ds["time"], float)
    if ds.attrs.get("loading_mode") == "pendulum" and "substrate_displacement" in ds:
        s = np.asarray(ds["substrate_displacement"], float)
        bottom = float(ds.attrs.get("pendulum_bottom_time", t_sim[0]))
        s0 = float(np.interp(bottom, t_sim, s))
        return lambda t: float(np.interp(t, t_sim, s) - s0)
    v = float(ds.attrs.get("sliding_velocity", 0.0))
    return lambda t: v * (t - t_sim[0])


def gap_frames(ds, rendering: GapRendering = GapRendering()) -> np.ndarray:
    """Camera frames (n, rows, cols) of a result's ``gap(time, x)``; see the module docstring."""
    cam = rendering.camera
    t_sim, x_sim = np.asarray(ds["time"], float), np.asarray(ds["x"], float)
    gap = np.asarray(ds["gap"].transpose("time", "x"), float)
    gap = np.where(np.isnan(gap), 1.0, gap)   # no surface there (a pass's grid beyond the body): 1 m, dark
    times = np.arange(t_sim[0], t_sim[-1] + 1e-15, 1.0 / cam.frame_rate)
    travel = glass_travel(ds) if rendering.frame == "glass" else (lambda t: 0.0)
    rows, cols = cam.frame_shape
    x_cam = (np.arange(cols) - cols / 2) * cam.pixel_size
    touching = gap <= 0
    frames = touching.any(axis=1)            # frames with contact (a pendulum pass has none at first)
    xs = np.where(touching[frames], x_sim, np.nan)
    width = float(np.max(np.nanmax(xs, axis=1) - np.nanmin(xs, axis=1))) if frames.any() \
        else 10 * cam.pixel_size
    band = _box_cover(-width / 2, width / 2, (np.arange(rows) - rows / 2)[:, None] * cam.pixel_size, cam.pixel_size)
    rng = np.random.default_rng(cam.seed)
    out = []
    for t in times:
        k = int(np.clip(np.searchsorted(t_sim, t) - 1, 0, t_sim.size - 2))
        w = np.clip((t - t_sim[k]) / (t_sim[k + 1] - t_sim[k]), 0, 1)
        g = (1 - w) * gap[k] + w * gap[k + 1]
        profile = np.interp(x_cam + travel(t), x_sim, np.exp(-np.clip(g, 0, None) / rendering.depth),
                            left=0.0, right=0.0)
        out.append(expose(band * profile[None, :], cam, rng))
    return np.stack(out)


def render_gap_video(result, path, kind: str = "cine-u16", rendering: GapRendering = GapRendering()):
    """Render a result (``xarray.Dataset`` or path to result.nc) with ``gap(time, x)`` as a video file."""
    import xarray as xr
    ds = xr.open_dataset(result) if not isinstance(result, xr.Dataset) else result
    cam = rendering.camera
    return write_video(path, gap_frames(ds, rendering), kind=kind, frame_rate=cam.frame_rate,
                       pixel_size=cam.pixel_size, white=cam.white)
