"""``detachwave sound RESULT.nc -o squeak.wav``: the squeak of a run as a calibrated WAV, its
sidecar JSON and two figures; and the demo's sound step (``detachwave demo --sound``)."""
from __future__ import annotations

import os
from pathlib import Path
from typing import Optional

import typer

from detachwave.errors import UserInputError
from detachwave.plot.save import check_format, figure_path, format_option

# the sound demo: the quick demo's coarse mesh sliding 50 ms (frames every 2 us: 500 kHz, well
# above the 48 kHz output; the kymograph on the mesh's 0.2 mm), about a minute on one core
SOUND_DEMO = {
    "geometry": {"element_size_contact": 2.0e-4},
    "loading": {"indentation_time": 1.0e-3, "hold_time": 0.8e-3, "sliding_time": 50.0e-3},
    "output": {"frame_interval": 2.0e-6, "kymograph_spacing": 2.0e-4},
}
DEMO_WAV = "squeak.wav"
DEMO_REPEAT = 2.0       # s, the demo's second WAV: the steady part repeated to this duration


def output_paths(wav: Path, figures: bool, fmt: str) -> list[Path]:
    """The files ``sound`` writes for ``wav``: the WAV, its JSON, and the two figures."""
    paths = [wav, wav.with_suffix(".json")]
    if figures:
        stem = wav.with_suffix("")
        paths += [figure_path(stem.with_name(stem.name + "_spectrum"), fmt),
                  figure_path(stem.with_name(stem.name + "_spectrogram"), fmt)]
    return paths


def _can_write(folder: Path) -> bool:
    """Whether a file can be created in ``folder`` (a probe: root passes os.access everywhere)."""
    import tempfile
    try:
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".detachwave-sound-"):
            return True
    except OSError:
        return False


def check_output(wav: Path, overwrite: bool, figures: bool, fmt: str) -> list[Path]:
    """Refuse an output that is not a .wav file name, lies in a folder that cannot be written,
    or would replace files without ``overwrite``; returns the paths to write."""
    wav = Path(wav)
    if wav.suffix.lower() != ".wav":
        raise UserInputError(f"-o {wav}: the output must be a WAV file name ending in .wav (e.g. -o squeak.wav); "
                             "its calibration goes beside it as the same name with .json.")
    if wav.is_dir():
        raise UserInputError(f"-o {wav}: is a folder; give a file name ending in .wav")
    parent = wav.parent if str(wav.parent) else Path(".")
    existing = next((p for p in (parent, *parent.parents) if p.exists()), Path("."))
    if not existing.is_dir() or not os.access(existing, os.W_OK | os.X_OK) or not _can_write(existing):
        raise UserInputError(f"-o {wav}: the folder '{existing}' cannot be written (no write permission, or "
                             "not a folder); choose an output in a folder you can write.")
    paths = output_paths(wav, figures, fmt)
    there = [p for p in paths if p.exists()]
    if there and not overwrite:
        raise UserInputError(f"-o {wav}: {', '.join(str(p) for p in there)} exist(s); pass --overwrite to replace "
                             "them, or choose another name with -o.")
    return paths


def print_summary(sound, paths) -> None:
    a = sound.analysis
    typer.echo(f"dominant frequency: {a.dominant_frequency:.1f} Hz (bin {a.dominant_bin:.1f} Hz, "
               f"resolution {a.resolution:.3g} Hz)")
    if sound.crossing_frequency:
        typer.echo(f"forward fronts crossing x = 0 (analysis): {sound.crossing_frequency:.1f} Hz")
    typer.echo(f"sound pressure level: {a.spl_db:.1f} dB, {a.spl_a_db:.1f} dB(A) re 20 uPa "
               f"(p_rms {a.p_rms:.4g} Pa) at {sound.metadata['listener']['distance_m']:g} m; window "
               f"{sound.metadata['analysis_window_s'][0] * 1e3:.3f}-{sound.metadata['analysis_window_s'][1] * 1e3:.3f} ms "
               f"({sound.metadata['analysis_window_rule']})")
    if sound.repeated:
        rep = sound.metadata["repeat"]
        typer.echo(f"REPEATED: the steady part repeated to {rep['duration_s']:g} s ({rep['copies']} copies, "
                   f"{rep['crossfade_s'] * 1e3:.3g} ms crossfades)")
    typer.echo(f"calibration: pressure (Pa) = sample * {sound.metadata.get('wav', {}).get('pascal_per_count', float('nan')):.6g}"
               f" (in {paths[1].name if len(paths) > 1 else 'the WAV INFO chunk'})")
    typer.echo("wrote " + ", ".join(str(p) for p in paths))


def write_sound(sound, wav: Path, figures: bool, fmt: str) -> list[Path]:
    paths = sound.write(wav)
    if figures:
        from detachwave.sound.figures import write_figures
        paths += write_figures(sound, wav.with_suffix(""), fmt)
    return paths


def sound_command(
    result: Path = typer.Argument(..., help="A run's result file (result.nc)."),
    out: Optional[Path] = typer.Option(None, "-o", "--out", help="WAV file to write (default: squeak.wav beside "
                                       "the result); its calibration and metadata go to the same name .json."),
    distance: float = typer.Option(1.0, "--distance", help="Listener distance r from the contact (m)."),
    angle: float = typer.Option(0.0, "--angle", help="Listener angle from the contact normal towards the "
                                "sliding direction +x (degrees, 0-180)."),
    azimuth: float = typer.Option(0.0, "--azimuth", help="3D: azimuth of the listener from +x towards +y (degrees)."),
    c0: float = typer.Option(343.0, "--c0", help="Speed of sound (m/s; 343: air at 20 C)."),
    depth: Optional[float] = typer.Option(None, "--depth", help="2D: depth (m) the per-unit-depth forces are "
                                          "multiplied by (default: the contact length at the start of sliding)."),
    repeat_to: Optional[float] = typer.Option(None, "--repeat-to", help="Render the run's steady part repeated "
                                              "with crossfades to this duration (s); marked REPEATED in the files."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace the WAV, its JSON and figures."),
    no_figures: bool = typer.Option(False, "--no-figures", help="Write only the WAV and its JSON."),
    figure_format: str = format_option(),
) -> None:
    """The squeak of a run: the far-field dipole sound of its contact force as a 48 kHz WAV."""
    from detachwave.sound.render import render
    fmt = check_format(figure_format)
    wav = Path(out) if out is not None else Path(result).parent / DEMO_WAV
    check_output(wav, overwrite, not no_figures, fmt)
    sound = render(result, distance=distance, angle_deg=angle, azimuth_deg=azimuth, c0=c0, depth=depth,
                   repeat_to=repeat_to)
    wav.parent.mkdir(parents=True, exist_ok=True)
    paths = write_sound(sound, wav, not no_figures, fmt)
    print_summary(sound, paths)


def sound_demo_base(quick: bool = False, three_d: bool = False) -> dict:
    """The config dict of ``detachwave demo --sound`` (:data:`SOUND_DEMO`; ``quick``: 10 ms of
    sliding instead of 50). 2D only: UserInputError with ``three_d``."""
    import copy
    if three_d:
        raise UserInputError("demo --sound --3d: the sound demo is the 2D half-disk only (50 ms of sliding in 3D "
                             "takes hours); run 'detachwave sound RESULT.nc' on a 3D run's result instead.")
    base = copy.deepcopy(SOUND_DEMO)
    if quick:
        base["loading"]["sliding_time"] = 10.0e-3
    return base


def demo_sound(ds, out: Path, figure_format: str = "png") -> list[Path]:
    """After the sound demo's run: ``squeak.wav`` (the whole run) and ``squeak_repeated.wav`` (the
    steady part repeated to 2 s), their JSON and figures, in the run folder ``out``."""
    from detachwave.sound.render import render
    import json
    fmt = check_format(figure_format)
    side = Path(out) / "summary.json"
    summary = json.loads(side.read_text()) if side.is_file() else None   # the run's analysis
    paths = []
    for name, repeat in ((DEMO_WAV, None), ("squeak_repeated.wav", DEMO_REPEAT)):
        sound = render(ds, repeat_to=repeat, source=str(Path(out) / "result.nc"), summary=summary)
        written = write_sound(sound, Path(out) / name, True, fmt)
        print_summary(sound, written)
        paths += written
    return paths


def register(app: typer.Typer) -> None:
    """Add ``sound`` to the detachwave CLI."""
    app.command("sound")(sound_command)
