"""``detachwave compare``: sources put in one frame (substrate along +x, time from an origin) and
analysed alike, checked on synthetic kymographs whose fronts are known."""
import json

import numpy as np
import pandas as pd
import pytest
from analysis_helpers import CAMERA_DT, CAMERA_DX, SPEEDS, fronts_of

from detachwave.analysis import compare as cmp
from detachwave.analysis import synthetic as syn
from detachwave.cli import main
from detachwave.errors import UserInputError

PERIOD, SPEED, V = 1.0e-3, 30.0, 3.0
SHIFT = 2.5e-3                       # s: the second source starts this much later


def scene_pair(tmp_path):
    """The same stick-slip cycles twice: once with the substrate along +x (a simulation's
    convention) from t = 0, once mirrored (substrate along -x, as a recording's sample frame)
    and recorded SHIFT later. Written as kymograph-schema files; returns their paths and truths."""
    paths, truths = [], []
    for name, velocity, start in (("sim", V, 0.0), ("rec", -V, SHIFT)):
        scene = syn.wave_cycles(n_cycles=4, period=PERIOD, sliding_velocity=velocity, forward_speed=SPEED,
                                t_first=start, delay=0.2e-3)
        times = start + syn.frame_times(4 * PERIOD, CAMERA_DT)
        ds, truth = syn.kymograph(scene, times, dx=CAMERA_DX, speeds=SPEEDS, seed=2)
        path = tmp_path / f"{name}.nc"
        ds.to_netcdf(path, engine="h5netcdf")
        paths.append(path)
        truths.append(truth)
    return paths, truths


def test_mirrored_and_shifted_sources_land_on_each_other(tmp_path):
    paths, _ = scene_pair(tmp_path)
    sim, rec = cmp.compare(paths, align="contact")
    assert not sim.mirrored and rec.mirrored
    assert sim.origin == pytest.approx(0.0, abs=1e-12) and rec.origin == pytest.approx(SHIFT, abs=1e-12)
    assert float(rec.ds.attrs["sliding_velocity"]) == pytest.approx(V)        # +x in both now
    a, b = fronts_of(sim.fronts, "forward"), fronts_of(rec.fronts, "forward")
    assert len(a) == len(b) == 4
    # in the common frame each forward front of one is the other's: same start (one frame, two
    # pixels) and the same fitted path x(t)
    for fa, fb in zip(a.sort_values("t_start").itertuples(), b.sort_values("t_start").itertuples()):
        assert fb.t_start == pytest.approx(fa.t_start, abs=1.5 * CAMERA_DT)
        assert fb.x_start == pytest.approx(fa.x_start, abs=2 * CAMERA_DX)
        t = np.linspace(max(fa.t_start, fb.t_start), min(fa.t_end, fb.t_end), 9)
        xa = np.polyval(np.array(fa.fit_coefficients.split(), float), t - fa.t_start)
        xb = np.polyval(np.array(fb.fit_coefficients.split(), float), t - fb.t_start)
        np.testing.assert_allclose(xb, xa, atol=2 * CAMERA_DX)
        assert np.sign(fa.x_end - fa.x_start) == -1                    # against the substrate (+x)
    # both analysed alike: the truth's speed and the cycle's frequency in both rows
    rows = cmp.table([sim, rec])
    np.testing.assert_allclose(rows["forward_median_speed_m_s"], SPEED, rtol=0.05)
    np.testing.assert_allclose(rows["forward_median_over_c_R"], SPEED / SPEEDS[0], rtol=0.05)
    np.testing.assert_allclose(rows["crossing_frequency_Hz"], 1 / PERIOD, rtol=0.02)


def test_frame_mirrors_the_fit_and_moves_the_time_attributes():
    ds = syn.kymograph(syn.wave_cycles(n_cycles=1, period=PERIOD, sliding_velocity=V, forward_speed=SPEED),
                       syn.frame_times(PERIOD, CAMERA_DT), dx=CAMERA_DX, sliding_start_time=1e-4)[0]
    fronts = pd.DataFrame({"t_start": [2e-4], "t_end": [4e-4], "x_start": [1e-3], "x_end": [-2e-3],
                           "fit_coefficients": ["5.0 -15.0 0.001"]})
    ds.attrs["wall_time"] = 12.5                       # a duration (s): stays
    out, moved = cmp.frame(ds, fronts, origin=1e-4, mirror=True)
    assert out.attrs["sliding_start_time"] == pytest.approx(0.0, abs=1e-15)
    assert out.attrs["wall_time"] == 12.5
    assert out.attrs["sliding_velocity"] == pytest.approx(-V)
    assert np.all(np.diff(out["x"].values) > 0) and out["x"].values[0] == pytest.approx(-ds["x"].values[-1])
    assert moved["t_start"][0] == pytest.approx(1e-4) and moved["x_end"][0] == pytest.approx(2e-3)
    tau = np.linspace(0, 2e-4, 5)
    np.testing.assert_allclose(np.polyval(np.array(moved["fit_coefficients"][0].split(), float), tau),
                               -np.polyval([5.0, -15.0, 0.001], tau), rtol=1e-12)
    np.testing.assert_allclose(out["contact"].values, ds["contact"].values[:, ::-1])


def test_time_origins():
    ds = syn.kymograph(syn.wave_cycles(n_cycles=1, period=PERIOD, sliding_velocity=V, forward_speed=SPEED),
                       1e-3 + syn.frame_times(PERIOD, CAMERA_DT), dx=CAMERA_DX)[0]
    assert cmp.time_origin(ds, "none") == 0.0
    assert cmp.time_origin(ds, "contact") == pytest.approx(1e-3)
    with pytest.raises(UserInputError, match="sliding_start_time"):
        cmp.time_origin(ds, "sliding")
    ds.attrs["sliding_start_time"] = 1.2e-3
    assert cmp.time_origin(ds, "sliding") == pytest.approx(1.2e-3)
    with pytest.raises(UserInputError, match="no frame has contact"):
        cmp.time_origin(ds.assign(contact=0 * ds["contact"]), "contact")
    with pytest.raises(UserInputError, match="--align"):
        cmp.time_origin(ds, "first")


def test_the_command_writes_its_files_and_refuses_bad_input(tmp_path, capsys):
    paths, _ = scene_pair(tmp_path)
    out = tmp_path / "cmp"
    assert main(["compare", *map(str, paths), "-o", str(out), "--labels", "model,camera"]) == 0
    assert {p.name for p in out.iterdir()} >= {"compare.png", "compare.csv", "compare.json"}
    rows = pd.read_csv(out / "compare.csv")
    assert list(rows["label"]) == ["model", "camera"] and list(rows["forward_fronts"]) == [4, 4]
    record = json.loads((out / "compare.json").read_text())
    assert record["align"] == "contact" and len(record["sources"]) == 2
    assert record["time_window_s"][1] == pytest.approx(4 * PERIOD, abs=2 * CAMERA_DT)
    capsys.readouterr()
    # nothing written is overwritten; each bad input is exit code 2 with its paragraph
    assert main(["compare", *map(str, paths), "-o", str(out)]) == 2
    assert main(["compare", *map(str, paths), "-o", str(out), "--overwrite"]) == 0
    bad = [([str(paths[0]), str(tmp_path / "missing.nc")], "no such file"),
           ([str(paths[0]), str(tmp_path)], "neither"),
           ([*map(str, paths), "--labels", "one"], "1 labels for 2 sources"),
           ([*map(str, paths), "--align", "first"], "choose one of"),
           ([*map(str, paths), "--x-range", "1e-3"], "X0:X1"),
           ([*map(str, paths), "--x-range", "2e-3:1e-3"], "larger than"),
           ([*map(str, paths), "--duration", "-1"], "must be > 0"),
           ([str(paths[0]), str(paths[0])], "given twice")]
    for k, (args, message) in enumerate(bad):
        capsys.readouterr()
        assert main(["compare", *args, "-o", str(tmp_path / f"bad{k}")]) == 2, args
        assert message in capsys.readouterr().err, args
        assert not (tmp_path / f"bad{k}").exists()


def test_the_figure_shares_its_axes_and_clips_nothing(tmp_path):
    """Panels on the same x and t limits (the window), one colour bar, and every axes, legend and
    title inside the figure (1 px), with long labels too."""
    from detachwave.plot.compare import compare_figure
    paths, _ = scene_pair(tmp_path)
    sources = cmp.compare(paths, labels=["a simulation with a rather long label, to be shortened", "camera"])
    x_window, t_window = cmp.common_window(sources)
    fig = compare_figure(sources, x_window, t_window)
    panels = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
    assert len(panels) == 2 and len(fig.axes) == 3
    for ax in panels:
        assert ax.get_xlim() == pytest.approx((1e3 * x_window[0], 1e3 * x_window[1]))
        assert ax.get_ylim() == pytest.approx((1e3 * t_window[0], 1e3 * t_window[1]))
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    W, H = fig.bbox.width, fig.bbox.height
    boxes = [ax.get_tightbbox(renderer) for ax in fig.axes] + [lg.get_window_extent(renderer) for lg in fig.legends]
    assert fig.legends and all(b.x0 >= -1 and b.y0 >= -1 and b.x1 <= W + 1 and b.y1 <= H + 1 for b in boxes)
    # the x window is where the sources touch, with a margin: not the whole kymograph
    extent = cmp.contact_extent(sources[0].ds)
    assert x_window[0] < extent[0] and x_window[1] > extent[1]
    assert x_window[1] - x_window[0] <= 1.5 * (extent[1] - extent[0]) + 1e-12
