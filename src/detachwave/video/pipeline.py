"""A TIR video in, kymographs in the simulation's schema out (and the fronts, through the analysis).

Two passes over the frames keep memory bounded (one frame at a time): pass 1 segments every frame
and tracks the contact patch; the centre line and the sample's motion follow from the track;
pass 2 samples each frame along the line, in the lab frame (camera and glass at rest) and in the
sample frame (x from the moving patch centre). The sample-frame kymograph is the one analysed, so
front speeds are relative to the sample, as in a simulation (whose holder is at rest).

Kymograph schema (the same as a simulation's): coords ``time`` (s) and ``x`` (m, uniform),
``contact(time, x)`` the normalised brightness 0..1 (bright = contact), ``contact_area(time)``
(m^2); attribute ``sliding_velocity`` is the signed velocity of the substrate along +x in the
kymograph's frame: 0 in the lab frame, minus the sample's velocity in the sample frame.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import pandas as pd
import xarray as xr

from detachwave._version import __version__
from detachwave.errors import UserInputError
from detachwave.video import contact_map as cm
from detachwave.video import following as fo
from detachwave.video.calibration import Calibration, resolve_calibration
from detachwave.video.readers import VideoReader, check_range, open_video

N_SAMPLE_FRAMES = 48
Progress = Callable[[str, int, int], None]


@dataclass(frozen=True)
class VideoResult:
    """What :func:`process_video` returns.

    Attributes
    ----------
    kymograph, kymograph_lab : xarray.Dataset
        Sample-frame and lab-frame kymographs (module docstring).
    track : pandas.DataFrame
        The patch per frame (patch_track.csv columns).
    summary : dict
        Calibration, line, sample velocity, normalisation (summary.json).
    """

    kymograph: xr.Dataset
    kymograph_lab: xr.Dataset
    track: pd.DataFrame
    summary: dict


def material_attrs(youngs_modulus=None, density=None, poisson_ratio=None, bulk_to_shear_ratio=None) -> dict:
    """Wave-speed attributes (m/s) of the elastomer, or {} when no material is given.

    E (Pa) and rho (kg/m^3) are both needed; nu or K/mu at most one (default K/mu = 20).
    """
    if youngs_modulus is None and density is None and poisson_ratio is None and bulk_to_shear_ratio is None:
        return {}
    if youngs_modulus is None or density is None:
        missing = "--youngs-modulus" if youngs_modulus is None else "--density"
        raise UserInputError(f"the wave speeds need both the Young's modulus and the density; give {missing} "
                             "(e.g. --youngs-modulus 1.1e6 --density 1150)")
    if poisson_ratio is not None and bulk_to_shear_ratio is not None:
        raise UserInputError("give either --poisson-ratio or --bulk-to-shear-ratio, not both")
    if youngs_modulus <= 0 or density <= 0 or (poisson_ratio is not None and not -1 < poisson_ratio < 0.5):
        raise UserInputError("the material needs E > 0 Pa, rho > 0 kg/m^3 and -1 < nu < 0.5")
    from detachwave.material.neo_hookean import NeoHookean
    ratio = 20.0 if poisson_ratio is None and bulk_to_shear_ratio is None else bulk_to_shear_ratio
    mat = NeoHookean.from_inputs(youngs_modulus, density, poisson_ratio=poisson_ratio, bulk_to_shear_ratio=ratio)
    speeds = mat.wave_speeds()
    return {"shear_wave_speed": speeds.shear, "longitudinal_wave_speed": speeds.longitudinal,
            "rayleigh_wave_speed": speeds.rayleigh, "youngs_modulus": float(youngs_modulus),
            "poisson_ratio": mat.poisson_ratio, "bulk_to_shear_ratio": mat.bulk_to_shear_ratio,
            "density": float(density)}


def parse_range(text: str | tuple | None, n_frames: int, flag: str = "--frames") -> tuple[int, int]:
    """``"START:STOP"`` (either may be empty) -> a checked (start, stop) within ``n_frames``."""
    if text is None:
        return 0, n_frames
    if isinstance(text, tuple):
        return check_range(text[0], text[1], n_frames)
    try:
        a, b = str(text).split(":")
        return check_range(int(a) if a.strip() else 0, int(b) if b.strip() else None, n_frames)
    except ValueError:
        raise UserInputError(f"{flag} {text!r}: write START:STOP (0-based frame indices), e.g. {flag} 0:500") from None


def parse_background(text: str | int | None, n_frames: int):
    """``--background N`` (one frame) or ``START:STOP`` (median of frames) -> int, tuple or None."""
    if text is None or isinstance(text, int):
        return text
    if ":" in str(text):
        return parse_range(text, n_frames, "--background")
    try:
        return int(text)
    except ValueError:
        raise UserInputError(f"--background {text!r}: give a frame index N or a range START:STOP") from None


def _read_some(reader: VideoReader, wanted: np.ndarray) -> np.ndarray:
    """Frames ``wanted`` (sorted indices) stacked, shape (k, rows, cols); movies decode in order."""
    if reader.metadata.format != "movie":
        return np.stack([reader.read_frame(int(i)) for i in wanted])
    keep = set(int(i) for i in wanted)
    return np.stack([f for i, f in reader.iter_frames(int(wanted[0]), int(wanted[-1]) + 1) if i in keep])


def _track_patches(reader, norm: cm.ContactNormaliser, start: int, stop: int, progress) -> list[cm.Patch]:
    patches = []
    for i, frame in reader.iter_frames(start, stop):
        patches.append(cm.measure_patch(norm(frame), norm.threshold))
        if progress:
            progress("segmenting", i - start + 1, stop - start)
    return patches


def _track_along_line(reader, norm, line, half_width, start, stop, progress) -> np.ndarray:
    """Patch centre along ``line`` (px) per frame, from :func:`following.edge_midpoints`."""
    s = np.arange(0.0, np.floor(line.length) + 1.0)
    offsets = np.arange(-np.ceil(half_width), np.ceil(half_width) + 1.0)
    centres = np.empty(stop - start)
    for i, frame in reader.iter_frames(start, stop):
        b = norm(frame)
        centres[i - start] = fo.edge_midpoints(fo.sample_grid(b, line, s, offsets), s, norm.threshold)
        if progress:
            progress("following", i - start + 1, stop - start)
    return centres


def _sample_passes(reader, norm, line, s_fit, x_sample, x_lab, band, start, stop, progress):
    offsets = fo.band_offsets(band)
    lab = np.empty((stop - start, x_lab.size), np.float32)
    sample = np.empty((stop - start, x_sample.size), np.float32)
    for i, frame in reader.iter_frames(start, stop):
        b = norm(frame)
        lab[i - start] = fo.sample_along(b, line, x_lab, offsets)
        sample[i - start] = fo.sample_along(b, line, s_fit[i - start] + x_sample, offsets)
        if progress:
            progress("kymograph", i - start + 1, stop - start)
    return lab, sample


def kymograph_dataset(times, x, contact, area, *, frame: str, sliding_velocity: float, attrs: dict) -> xr.Dataset:
    """A kymograph-schema dataset. ``times`` (T,) s, ``x`` (X,) m, ``contact`` (T, X), ``area`` (T,) m^2."""
    where = "from the sample's (fitted) patch centre" if frame == "sample" else "in the lab (glass) frame"
    ds = xr.Dataset(
        {"contact": (("time", "x"), np.clip(contact, 0, 1).astype(np.float64),
                     {"units": "1", "long_name": "contact (normalised TIR brightness, bright = contact)"}),
         "contact_area": (("time",), area, {"units": "m^2", "long_name": "area of the largest contact patch"})},
        coords={"time": ("time", np.asarray(times, float), {"units": "s", "long_name": "time"}),
                "x": ("x", np.asarray(x, float), {"units": "m", "long_name": f"position along the centre line {where}"})})
    ds.attrs.update(attrs)
    ds.attrs.update(frame=frame, sliding_velocity=float(sliding_velocity))
    return ds


def _track_table(patches, indices, cal: Calibration, s_env, s_fit) -> pd.DataFrame:
    px = cal.pixel_size
    get = lambda name: np.array([getattr(p, name) for p in patches], float)  # noqa: E731
    return pd.DataFrame({
        "frame": indices, "time_s": cal.times, "area_px": get("area"), "area_m2": get("area") * px * px,
        "centroid_x_px": get("centroid_c"), "centroid_y_px": get("centroid_r"),
        "envelope_x_px": get("envelope_c"), "envelope_y_px": get("envelope_r"),
        "position_along_line_m": s_env * px, "fitted_position_m": s_fit * px,
        "n_components": get("n_components").astype(int)})


def _normaliser(reader, start, stop, background, threshold) -> cm.ContactNormaliser:
    bg = cm.background_frame(reader, parse_background(background, len(reader)))
    wanted = np.unique(np.linspace(start, stop - 1, min(N_SAMPLE_FRAMES, stop - start)).round().astype(int))
    return cm.build_normaliser(_read_some(reader, wanted), bg, threshold)


def process_video(path, *, fps=None, pixel_size=None, line: str | None = None, frames=None, background=None,
                  threshold: float | None = None, material: dict | None = None, band_width: int = 3,
                  half_window: float | None = None, progress: Progress | None = None) -> VideoResult:
    """Read a TIR video and build its kymographs (see the module docstring).

    Parameters
    ----------
    fps, pixel_size : str or float, optional
        Calibration when the file lacks it (``"100kHz"``, ``"0.2mm"``; numbers in frames/s and m).
    line : str, optional
        ``"x0,y0,x1,y1"`` in pixels; default: along the patch's motion through its median centre.
    frames, background : str, optional
        ``"START:STOP"`` frame range; background frame ``N`` or range ``START:STOP``.
    threshold : float, optional
        Contact threshold on the normalised brightness (default Otsu).
    material : dict, optional
        Keywords of :func:`material_attrs` (E, rho, nu or K/mu) for the wave-speed attributes.
    band_width : int
        Pixels averaged across the line. ``half_window``: sample-frame half length (px), default
        1.5 patch radii + 5 px.
    """
    with open_video(path) as reader:
        meta = reader.metadata
        start, stop = parse_range(frames, len(reader))
        indices = np.arange(start, stop)
        cal = resolve_calibration(meta, indices, fps, pixel_size)
        attrs = material_attrs(**(material or {}))
        norm = _normaliser(reader, start, stop, background, threshold)
        patches = _track_patches(reader, norm, start, stop, progress)
        env_r = np.array([p.envelope_r for p in patches])
        env_c = np.array([p.envelope_c for p in patches])
        centre = fo.parse_line(line, meta.frame_shape) or fo.auto_line(cal.times, env_r, env_c, meta.frame_shape)
        radius = np.sqrt(np.nanmax([p.envelope_area for p in patches]) / np.pi)
        s_env = _track_along_line(reader, norm, centre, radius + 3.0, start, stop, progress)
        slope, intercept = fo.robust_line_fit(cal.times, s_env)
        s_fit = intercept + slope * cal.times
        x_sample = fo.sample_window(centre, s_fit, half_window or 1.5 * radius + 5.0)
        x_lab = np.arange(0.0, np.floor(centre.length) + 1.0)
        lab, sample = _sample_passes(reader, norm, centre, s_fit, x_sample, x_lab, band_width, start, stop, progress)
    px, v_sample = cal.pixel_size, slope * cal.pixel_size
    area = np.array([p.area for p in patches]) * px * px
    common = dict(attrs, source="video", video_file=str(meta.path), video_format=meta.format,
                  pixel_size=px, frame_interval=cal.frame_interval, sample_velocity=v_sample,
                  detachwave_version=__version__, contact_threshold=norm.threshold,
                  centre_line_xy_px=np.array(centre.end_points_xy()))
    s0 = s_fit[0]
    kymo = kymograph_dataset(cal.times, x_sample * px, sample, area, frame="sample",
                             sliding_velocity=-v_sample, attrs=common)
    kymo_lab = kymograph_dataset(cal.times, (x_lab - s0) * px, lab, area, frame="lab",
                                 sliding_velocity=0.0, attrs=common)
    track = _track_table(patches, indices, cal, s_env, s_fit)
    summary = _summary(meta, cal, centre, norm, track, slope, (start, stop), attrs)
    return VideoResult(kymo, kymo_lab, track, summary)


def _summary(meta, cal, centre, norm, track, slope, frame_range, attrs) -> dict:
    px = cal.pixel_size
    resid = track["position_along_line_m"] - track["fitted_position_m"]
    perp_r = track["envelope_y_px"].to_numpy() * centre.direction[1] - track["envelope_x_px"].to_numpy() * centre.direction[0]
    v_perp, _ = fo.robust_line_fit(cal.times, perp_r)
    return {
        "file": meta.path, "format": meta.format, "frames": list(frame_range), "n_frames": int(len(track)),
        "frame_shape_px": list(meta.frame_shape), "real_bits": meta.real_bits,
        "black_level": meta.black_level, "white_level": meta.white_level,
        "calibration": {"frame_interval_s": cal.frame_interval, "frame_rate_hz": 1.0 / cal.frame_interval,
                        "recording_rate_hz": meta.frame_rate, "time_source": cal.time_source,
                        "pixel_size_m": px, "pixel_source": cal.pixel_source},
        "centre_line": {"x0_y0_x1_y1_px": centre.end_points_xy(), "source": centre.source},
        "sample_velocity_m_s": slope * px, "sample_velocity_px_per_frame": slope * cal.frame_interval,
        "sample_velocity_method": "Theil-Sen fit of the patch centre (median edge midpoint) along the centre line",
        "perpendicular_velocity_m_s": v_perp * px,
        "track_residual_rms_m": float(np.sqrt(np.nanmean(resid ** 2))),
        "frames_without_patch": int(np.isnan(track["area_px"].where(track["area_px"] > 0)).sum()),
        "normalisation": {"dark_counts": norm.dark, "bright_counts": norm.bright,
                          "background": norm.background is not None,
                          "threshold": norm.threshold, "threshold_method": norm.threshold_method},
        "material": attrs, "metadata": {k: v for k, v in meta.extra.items() if k != "description"},
    }
