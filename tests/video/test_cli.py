"""``detachwave video`` and ``detachwave hertz`` through the console entry point (exit codes)."""
import json

import numpy as np
import pandas as pd
import pytest

from video_helpers import camera, frames_for, history, real_cine
from detachwave.cli import main
from detachwave.video import synthetic as sy
from detachwave.video.cine_writer import write_cine


@pytest.fixture(scope="module")
def video(tmp_path_factory):
    path = tmp_path_factory.mktemp("cli") / "v.cine"
    return sy.render_video(path, history(17.1), camera(), frames_for(17.1), "cine-p12")


def test_video_writes_the_run_folder(tmp_path, video):
    out = tmp_path / "run"
    code = main(["video", str(video), "-o", str(out), "--pixel-size", "0.2mm", "--youngs-modulus", "1.1e6",
                 "--density", "1150", "--poisson-ratio", "0.49"])
    assert code == 0
    for name in ("kymograph.nc", "kymograph.png", "fronts.csv", "patch_track.csv", "summary.json"):
        assert (out / name).is_file(), name
    summary = json.loads((out / "summary.json").read_text())
    assert summary["sample_velocity_m_s"] == pytest.approx(3.0, rel=0.01)
    fronts = pd.read_csv(out / "fronts.csv")
    assert (fronts["kind"] == "forward").sum() == 1
    assert fronts.loc[fronts["kind"] == "forward", "speed_mean"].iloc[0] == pytest.approx(17.1, rel=0.02)
    # a second run into the same folder is refused, unless --overwrite
    assert main(["video", str(video), "-o", str(out), "--pixel-size", "0.2mm"]) == 2
    assert main(["video", str(video), "-o", str(out), "--pixel-size", "0.2mm", "--overwrite"]) == 0


@pytest.mark.parametrize("args", [
    [],                                             # no pixel size in a cine
    ["--pixel-size", "0.2"],                        # no unit
    ["--pixel-size", "0.2mm", "--fps", "30kHz"],    # contradicts the file
    ["--pixel-size", "0.2mm", "--frames", "5:9999"],
    ["--pixel-size", "0.2mm", "--line", "1,2,3"],
    ["--pixel-size", "0.2mm", "--youngs-modulus", "1e6"],     # no density
])
def test_user_errors_exit_2(tmp_path, video, args, capsys):
    assert main(["video", str(video), "-o", str(tmp_path / "o")] + args) == 2
    assert "error:" in capsys.readouterr().err


def test_bad_files_exit_2(tmp_path, capsys):
    good = write_cine(tmp_path / "g.cine", np.zeros((3, 8, 8), np.uint16) + 5, packing="u16")
    data = good.read_bytes()
    (tmp_path / "cut.cine").write_bytes(data[:-20])
    (tmp_path / "junk.cine").write_bytes(b"CI" + bytes(100))
    (tmp_path / "text.mp4").write_text("hello")
    (tmp_path / "file.xyz").write_text("hello")
    for name in ("cut.cine", "junk.cine", "text.mp4", "file.xyz", "absent.cine"):
        assert main(["video", str(tmp_path / name), "-o", str(tmp_path / f"o_{name}"), "--pixel-size", "0.2mm",
                     "--fps", "100kHz"]) == 2, name
        assert "error:" in capsys.readouterr().err


def test_real_cine_through_the_cli(tmp_path):
    path = real_cine("cine_781.cine")
    assert main(["video", str(path), "-o", str(tmp_path / "r"), "--pixel-size", "0.2mm"]) == 0
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert summary["calibration"]["time_source"] == "timestamps"
    assert summary["calibration"]["frame_rate_hz"] == pytest.approx(9000, rel=2e-3)


def test_hertz_command(tmp_path, capsys):
    force = np.linspace(0.1, 2, 10)
    a = np.cbrt(3 * force * 0.02 / (4 * 1.5e6))
    pd.DataFrame({"normal_force_N": force, "contact_radius_m": a}).to_csv(tmp_path / "h.csv", index=False)
    assert main(["hertz", str(tmp_path / "h.csv"), "--radius", "0.02", "--poisson-ratio", "0.5",
                 "--json", str(tmp_path / "h.json")]) == 0
    assert json.loads((tmp_path / "h.json").read_text())["contact_modulus"] == pytest.approx(1.5e6, rel=1e-6)
    assert "E* = 1.5e+06" in capsys.readouterr().out
    assert main(["hertz", str(tmp_path / "missing.csv"), "--radius", "0.02"]) == 2
    assert main(["hertz", str(tmp_path / "h.csv"), "--radius", "-1"]) == 2


def test_hertz_json_is_never_replaced_silently(tmp_path):
    force = np.linspace(0.1, 2, 10)
    a = np.cbrt(3 * force * 0.02 / (4 * 1.5e6))
    pd.DataFrame({"normal_force_N": force, "contact_radius_m": a}).to_csv(tmp_path / "h.csv", index=False)
    target = tmp_path / "h.json"
    target.write_text("my notes")
    args = ["hertz", str(tmp_path / "h.csv"), "--radius", "0.02", "--json", str(target)]
    assert main(args) == 2 and target.read_text() == "my notes"
    assert main(args + ["--overwrite"]) == 0
    assert json.loads(target.read_text())["contact_modulus"] == pytest.approx(1.5e6, rel=1e-6)
    assert main(["hertz", str(tmp_path / "h.csv"), "--radius", "0.02",
                 "--json", str(tmp_path / "absent" / "h.json")]) == 2           # no such folder
    assert main(["hertz", str(tmp_path / "h.csv"), "--radius", "0.02", "--json", str(tmp_path)]) == 2


def test_the_video_kymograph_png_is_the_two_frame_figure(tmp_path, video, monkeypatch):
    """The analysis writes its figures into the video folder too; its one-panel kymograph figure
    must not replace (nor be replaced by) the lab- and sample-frame figure of the same name: no
    figure of the folder is written twice."""
    from matplotlib.image import imread

    from detachwave.plot import save
    written, save_figure = [], save.save_figure

    def recording(fig, stem, *args, **kwargs):
        path = save_figure(fig, stem, *args, **kwargs)
        written.append(path.name)
        return path
    monkeypatch.setattr(save, "save_figure", recording)
    out = tmp_path / "run"
    assert main(["video", str(video), "-o", str(out), "--pixel-size", "0.2mm"]) == 0
    assert "front_speeds.png" in written and "kymograph.png" in written     # the analysis's and the video's
    assert len(written) == len(set(written)), written
    rows, cols = imread(out / "kymograph.png").shape[:2]
    assert cols / rows > 2.0                                     # two panels side by side (one: 7 x 5)
