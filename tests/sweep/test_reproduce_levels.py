"""``detachwave reproduce --levels``: the refined presets, the comparison tables against numbers
worked by hand, and the tiny plan at two mesh levels end to end (folders, page, resume, refusals)."""
from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from detachwave.cli import main
from detachwave.errors import UserInputError
from detachwave.sweep import reproduce as rp
from detachwave.sweep import reproduce_levels as L
from detachwave.sweep import store


def _sizes(preset):
    return {s.name: L.study_sizes(s) for s in preset.studies}


def test_refine_divides_each_studys_own_contact_size():
    paper = rp.load_preset("paper")
    base = _sizes(paper)
    assert base["E"] == (1e-4, 1e-3) and base["3d"] == (2e-4, 1e-3)      # the default, the 3d study's own
    for level, ratio in ((1, 2.0), (2, 2.0), (1, 1.5)):
        refined = _sizes(L.refine(paper, level, ratio))
        for name, (h, far) in base.items():
            assert refined[name][0] == pytest.approx(h / ratio ** level, rel=1e-11)
            assert refined[name][1] == far                                 # far size kept
    assert L.refine(paper, 0, 2.0) is paper
    one, two = L.refine(paper, 1, 2.0), L.refine(paper, 2, 2.0)
    assert len({paper.digest, one.digest, two.digest}) == 3                 # a level folder is tied to its level
    points = rp.plans(one)
    assert {p.config.geometry.element_size_contact for p in points["E"]} == {5e-5}
    assert {p.config.geometry.element_size_contact for p in points["3d"]} == {1e-4}


def test_refine_raises_the_far_size_to_the_contact_size_and_refuses_a_size_axis(tmp_path, tiny_preset):
    text = tiny_preset(tmp_path)
    coarse = tmp_path / "coarse.toml"          # far (1 mm) below twice the contact size (2 mm)
    coarse.write_text(text.replace('"geometry.element_size_contact" = 5e-4', '"geometry.element_size_contact" = 2e-3'))
    refined = _sizes(L.refine(rp.load_preset(coarse), 1, 2.0))
    assert refined["E"] == (1e-3, 1e-3)
    axis = tmp_path / "axis.toml"
    axis.write_text(text.replace('"material.density" = [1150.0, 2300.0]',
                                 '"geometry.element_size_contact" = [5e-4, 2.5e-4]'))
    with pytest.raises(UserInputError, match="sweeps as an axis"):
        L.refine(rp.load_preset(axis), 1, 2.0)


def test_select_studies_keeps_the_presets_order_and_refuses_unknown_names():
    paper = rp.load_preset("paper")
    assert [s.name for s in L.select_studies(paper, ["rho", "E"]).studies] == ["E", "rho"]
    assert L.select_studies(paper, None) is paper
    assert L.select_studies(paper, ["E"]).digest != paper.digest
    with pytest.raises(UserInputError, match="zz is not a study of preset 'paper'"):
        L.select_studies(paper, ["E", "zz"])


def test_only_keeps_a_slice_of_the_points():
    paper = rp.load_preset("paper")
    at3 = L.restrict(L.select_studies(paper, ["E", "rho", "3d"]), ["loading.sliding_velocity=3"])
    assert [s.name for s in at3.studies] == ["E", "rho", "3d"]              # rho and 3d fix V = 3 m/s
    plans, full = rp.plans(at3), rp.plans(paper)
    assert {p.config.loading.sliding_velocity for p in plans["E"]} == {3.0} and len(plans["E"]) == 6
    same = {p.id: p.config_hash for p in full["E"]}                         # the same runs as the full study's
    assert all(same[p.id] == p.config_hash for p in plans["E"])
    dense = L.restrict(paper, ["material.density=[2300.0, 4600]"])
    assert [s.name for s in dense.studies] == ["rho"]                       # E and 3d keep the default 1150
    assert sorted(p.config.material.density for p in rp.plans(dense)["rho"]) == [2300.0, 4600.0]
    assert dense.digest != paper.digest
    with pytest.raises(UserInputError, match="none of which is"):
        L.restrict(paper, ["loading.sliding_velocity=5"])
    with pytest.raises(UserInputError, match="not a config key"):
        L.restrict(paper, ["loading.sliding_velocty=3"])
    with pytest.raises(UserInputError, match="no study of preset"):
        L.restrict(L.select_studies(paper, ["E"]), ["material.density=2300"])


def test_holds_compares_the_two_finest_verdicts():
    assert L.holds(["not reproduced", "reproduced", "reproduced"]) == "yes: reproduced at both"
    assert L.holds(["reproduced", "partly"]) == "no: reproduced -> partly"
    assert L.holds(["partly"]).startswith("-")
    assert L.holds(["not tested", "not tested"]) == "- (not tested)"
    assert L.holds(["not tested", "partly"]) == "no: not tested -> partly"


def _numbers(verdicts, exponents):
    claims = [{"claim": c, "paper": f"claim {c}", "measured": f"m{c}", "interval_95": "-", "verdict": v}
              for c, v in verdicts.items()]
    rows = [{"study": "E", "x": "E", "V (m/s)": v, "quantity": q, "exponent": b, "ci_low": lo,
             "ci_high": hi, "method": m} for v, q, b, lo, hi, m in exponents]
    return {"claims": claims, "exponents": rows, "master_curve": {}}


def test_claims_and_exponents_under_refinement_against_hand_numbers():
    coarse = _numbers({"1": "not reproduced", "5a": "reproduced"},
                      [(3.0, "forward_speed", 0.50, 0.40, 0.60, "bootstrap"),
                       (8.0, "forward_speed", 0.15, 0.10, 0.20, "bootstrap"),
                       (3.0, "c_R", 0.5, 0.5, 0.5, "exact")])
    fine = _numbers({"1": "not reproduced", "5a": "partly"},
                    [(3.0, "forward_speed", 0.58, 0.55, 0.70, "bootstrap"),
                     (8.0, "forward_speed", 0.35, 0.30, 0.40, "bootstrap"),
                     (3.0, "c_R", 0.5, 0.5, 0.5, "exact")])
    claims = L.claims_under_refinement([coarse, fine]).set_index("claim")
    assert claims.loc["1", "holds under refinement"] == "yes: not reproduced at both"
    assert claims.loc["5a", "holds under refinement"] == "no: reproduced -> partly"
    assert claims.loc["5a", "level 0: verdict"] == "reproduced" and claims.loc["5a", "level 1: measured"] == "m5a"
    ex = L.exponents_under_refinement([coarse, fine]).set_index("V (m/s)")
    assert list(ex["quantity"]) == ["forward_speed", "forward_speed"]     # the exact c_R rows are left out
    assert ex.loc[3.0, "change (two finest)"] == pytest.approx(0.08)
    assert ex.loc[8.0, "change (two finest)"] == pytest.approx(0.20)
    assert ex.loc[3.0, "intervals overlap"] == "yes" and ex.loc[8.0, "intervals overlap"] == "no"
    assert ex.loc[8.0, "level 1: 95 %"] == "[0.3, 0.4]"


def test_runs_under_refinement_match_by_axis_values(tmp_path):
    # level b lists its runs in another order and one of them failed
    levels = {"a": ([1e6, 2e6, 3e6], [10.0, 20.0, 30.0], ["done"] * 3),
              "b": ([3e6, 2e6, 1e6], [33.0, 18.0, 10.5], ["done", "done", "failed"])}
    for level, (moduli, speeds, status) in levels.items():
        study = tmp_path / level / "E"
        study.mkdir(parents=True)
        store.write_json_atomic(study / "sweep.json", {"axes": {"material.youngs_modulus": [1e6, 2e6, 3e6]}})
        pd.DataFrame({"material.youngs_modulus": moduli, "status": status, "forward_speed_median": speeds,
                      "front_frequency": [1000.0, 2000.0, 3000.0],
                      "tangential_force_mean": [5.0, 6.0, 7.0],
                      "normal_force_mean": [10.0, 10.0, 10.0]}).to_csv(study / "sweep.csv", index=False)
    pairs = L.runs_under_refinement(tmp_path / "a", tmp_path / "b", "E").set_index("material.youngs_modulus")
    assert sorted(pairs.index) == [2e6, 3e6]                     # 1e6 failed at level b: left out
    assert pairs.loc[3e6, "forward_speed_median change"] == pytest.approx((33.0 - 30.0) / 30.0)
    assert pairs.loc[2e6, "forward_speed_median change"] == pytest.approx((18.0 - 20.0) / 20.0)
    assert pairs.loc[3e6, "front_frequency change"] == pytest.approx((1000.0 - 3000.0) / 3000.0)
    assert pairs.loc[3e6, "friction_ratio coarse"] == pytest.approx(0.7)
    assert pairs.loc[3e6, "friction_ratio fine"] == pytest.approx(0.5)
    fig = L.refinement_figure(pairs.reset_index(), 1e-4, 5e-5)
    assert [ax.get_xlabel() for ax in fig.axes] == ["$v_f$ at h = 0.1 mm (m/s)", "$f$ at h = 0.1 mm (Hz)",
                                                     "$F_t / F_n$ at h = 0.1 mm"]
    assert [ax.get_ylabel() for ax in fig.axes] == ["$v_f$ at h = 0.05 mm (m/s)", "$f$ at h = 0.05 mm (Hz)",
                                                     "$F_t / F_n$ at h = 0.05 mm"]
    assert [ax.get_xscale() for ax in fig.axes] == ["log", "log", "linear"]
    fig.canvas.draw()                                # nothing clipped, no tick labels on top of each other
    renderer = fig.canvas.get_renderer()
    W, H = fig.bbox.width, fig.bbox.height
    for ax in fig.axes:
        b = ax.get_tightbbox(renderer)
        assert b.x0 >= -1 and b.y0 >= -1 and b.x1 <= W + 1 and b.y1 <= H + 1
        for ticks in (ax.get_xticklabels(which="both"), ax.get_yticklabels(which="both")):
            shown = sorted((t.get_window_extent(renderer) for t in ticks if t.get_visible() and t.get_text()),
                           key=lambda e: (e.x0, e.y0))
            for a, c in zip(shown, shown[1:]):
                assert not a.overlaps(c), (ax.get_title(), a, c)


def test_bad_level_options_exit_2_before_anything_is_written(tmp_path, capsys):
    out = tmp_path / "out"
    for args, message in ((["--levels", "0"], "--levels 0"), (["--ratio", "1"], "--ratio 1.0"),
                          (["--studies", "E,zz"], "zz is not a study"), (["--studies", " , "], "--studies is empty")):
        assert main(["reproduce", "-o", str(out), "--preset", "paper", *args]) == 2
        assert message in capsys.readouterr().err
    assert not out.exists()


def test_dry_run_prints_every_level(tmp_path, capsys):
    assert main(["reproduce", "-o", str(tmp_path / "o"), "--preset", "paper", "--studies", "rho",
                 "--levels", "2", "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "preset 'paper'" in out and "preset 'paper, level 1'" in out
    assert "largest mesh 11,354 elements" in out and "largest mesh 29,512 elements" in out
    assert "study E" not in out and not (tmp_path / "o").exists()


@pytest.fixture(scope="module")
def two_levels(tmp_path_factory, tiny_preset):
    root = tmp_path_factory.mktemp("levels")
    preset = root / "tiny.toml"
    preset.write_text(tiny_preset(root))
    out = root / "out"
    args = ["reproduce", "-o", str(out), "--preset", str(preset), "--studies", "rho", "--levels", "2",
            "--workers", "2", "--no-progress"]
    return preset, out, args, main(args)


def test_two_levels_end_to_end(two_levels):
    _, out, _, rc = two_levels
    assert rc == 0
    for k, h in ((0, 5e-4), (1, 2.5e-4)):
        level = out / f"level{k}"
        assert (level / "reproduction.md").is_file() and not (level / "E").exists()
        table = pd.read_csv(level / "rho" / "sweep.csv")
        assert len(table) == 2 and (table["status"] == "done").all()
        assert np.allclose(table["geometry.element_size_contact"], h)
    numbers = json.loads((out / "reproduction.json").read_text())
    assert numbers["levels"] == 2 and numbers["sizes"] == [{"study": "rho", "level 0: h (mm)": 0.5,
                                                            "level 1: h (mm)": 0.25}]
    per_level = [json.loads((out / f"level{k}" / "reproduction.json").read_text()) for k in (0, 1)]
    for row in numbers["claims"]:                  # the verdicts are the level pages' own
        for k in (0, 1):
            mine = next(c for c in per_level[k]["claims"] if c["claim"] == row["claim"])
            assert row[f"level {k}: verdict"] == mine["verdict"]
        assert row["holds under refinement"] == L.holds([row["level 0: verdict"], row["level 1: verdict"]])
    assert len(numbers["runs"]) == 2                # every run matched with its coarser self
    assert {e["quantity"] for e in numbers["exponents"]} >= {"forward_speed"}
    page = (out / "reproduction.md").read_text()
    assert "# The reproduction study at 2 mesh levels" in page and "Claims under refinement" in page
    assert (out / "refinement" / "runs_under_refinement.png").is_file()
    assert "--levels 2 --ratio 2" in page


def test_two_levels_resume_and_refuse_other_levels(two_levels, capsys):
    preset, out, args, _ = two_levels
    markers = {p: p.read_text() for p in out.glob(f"level*/*/points/*/{store.DONE}")}
    assert len(markers) == 4
    capsys.readouterr()
    assert main(args) == 0
    assert capsys.readouterr().out.count("2 runs, 0 run now, 2 skipped") == 2
    assert {p: p.read_text() for p in out.glob(f"level*/*/points/*/{store.DONE}")} == markers
    assert main([*args[:-5], "--levels", "3", "--no-progress"]) == 2
    assert "at --levels 2 --ratio 2" in capsys.readouterr().err
    assert main([*args[:-5], "--no-progress"]) == 2                     # one level into a folder of two
    assert "at --levels 2" in capsys.readouterr().err
    assert not (out / "rho").exists()
