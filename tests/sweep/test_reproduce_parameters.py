"""The parameter studies of ``detachwave reproduce`` ("what the paper left unstated"): the zip
mode of a preset's study, the per-run answers against the claims' rules worked by hand, the
table and labels, the comparison under refinement, and a tiny parameter study at two mesh levels
end to end."""
from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from detachwave.cli import main
from detachwave.errors import UserInputError
from detachwave.sweep import reproduce as rp
from detachwave.sweep import reproduce_levels as L
from detachwave.sweep import reproduce_parameters as P

C_R, C_S, C_P = 17.0, 18.0, 83.0          # m/s, the wave speeds of the synthetic runs


def _run(point="p0", index=0, **values) -> dict:
    """One done run of a sweep table with the columns the claims' rules read."""
    row = {"point": point, "index": index, "status": "done", "rayleigh_wave_speed": C_R,
           "shear_wave_speed": C_S, "longitudinal_wave_speed": C_P, "n_fronts": 3, "n_stick": 1,
           "stick_speed_median": 3.0, "n_forward": 1, "forward_speed_median": 20.0,
           "forward_speed_max": 30.0, "n_rebound": 1, "rebound_speed_median": 40.0,
           "forward_start_speed_median": 10.0, "forward_exit_speed_median": 25.0,
           "rebound_max_to_mean_median": 1.2, "front_frequency": 5000.0,
           "slip_fraction_in_contact": 0.005, "slip_total": 1e-3, "loading.sliding_velocity": 3.0,
           "loading.sliding_time": 6e-3, "tangential_force_mean": 50.0, "normal_force_mean": 100.0,
           "material.bulk_to_shear_ratio": 20.0, "contact.friction_law": "coulomb"}
    row.update(values)
    return row


def _fronts(point, speeds) -> pd.DataFrame:
    return pd.DataFrame({"point": point, "kind": "forward", "speed_mean": speeds})


def test_a_parameter_study_is_one_with_an_axis_beyond_E_density_and_speed():
    assert not P.is_parameter_study(["material.youngs_modulus", "loading.sliding_velocity"])
    assert not P.is_parameter_study(["material.density"])
    assert P.is_parameter_study(["material.youngs_modulus", "contact.static_friction"])
    data = {"E": (None, None, None, {"axes": {"material.youngs_modulus": [1]}}),
            "K": (None, None, None, {"axes": {"material.bulk_to_shear_ratio": [5, 20]}})}
    claims, parameters = P.split(data)
    assert list(claims) == ["E"] and list(parameters) == ["K"]


@pytest.mark.parametrize("values, fronts, expected", [
    # median 20 m/s in [17, 83] and 2 of 2 fronts inside; rebound 40 > 20; slip in contact 0.5 %
    ({}, [20.0, 25.0], ("yes", "yes", "yes")),
    # a median above c_p; rebound slower than forward; 5 % slip in contact
    ({"forward_speed_median": 90.0, "rebound_speed_median": 30.0, "slip_fraction_in_contact": 0.05},
     [90.0, 95.0], ("no", "no", "no")),
    # the median inside but only 1 of 2 fronts (50 % < 80 %) inside
    ({}, [20.0, 10.0], ("no", "yes", "yes")),
    # no rebound front; the tracked point slipped less than 1 % of the travel (18 mm): not tested
    ({"n_rebound": 0, "rebound_speed_median": np.nan, "slip_total": 1e-4}, [20.0], ("yes", "-", "-")),
])
def test_run_answers_are_the_claims_rules_on_one_run(values, fronts, expected):
    one = pd.DataFrame([_run(**values)])
    assert tuple(P.run_answers(one, _fronts("p0", fronts))[a] for a in P.ANSWERS) == expected


def test_parameter_table_numbers_and_labels():
    axes = {"material.bulk_to_shear_ratio": [20.0, 5.0, 20.0, 20.0],
            "contact.static_friction": [1.5, 1.5, 1.0, 1.5], "contact.kinetic_friction": [1.0, 1.0, 0.8, 1.0],
            "contact.friction_law": ["coulomb", "coulomb", "coulomb", "slip_weakening"]}
    rows = [_run(f"p{i}", i, **{"material.bulk_to_shear_ratio": k, "contact.static_friction": s,
                                "contact.kinetic_friction": m, "contact.friction_law": law})
            for i, (k, s, m, law) in enumerate(zip(*axes.values()))]
    rows[3]["status"] = "failed"
    table = pd.DataFrame(rows[::-1])                       # the plan order comes from "index"
    fronts = pd.concat([_fronts(f"p{i}", [20.0]) for i in range(4)])
    frame = P.parameter_table("unstated", table, fronts, axes)
    assert list(frame["point"]) == ["p0", "p1", "p2", "p3"]
    first = frame.iloc[0]
    assert first["v / c_R"] == pytest.approx(20.0 / C_R) and first["v / c_p"] == pytest.approx(20.0 / C_P)
    assert first["fastest forward / c_p"] == pytest.approx(30.0 / C_P)
    assert first["rebound / forward"] == pytest.approx(2.0) and first["Ft/Fn"] == pytest.approx(0.5)
    labels = [P.run_label(r, axes, frame.iloc[0]) for _, r in frame.iterrows()]
    assert labels == ["reference", "K/mu = 5", "mu_s = 1, mu_k = 0.8", "slip_weakening"]
    assert frame.iloc[3][list(P.ANSWERS)].tolist() == ["-", "-", "-"]     # the failed run
    text = P.summary(frame, axes)
    assert text.startswith("fronts between c_R and c_p: 3 of 3 runs (reference; K/mu = 5; mu_s = 1, mu_k = 0.8)")
    fig = P.figure_parameters({"unstated": frame}, {"unstated": axes})
    ax = fig.axes[0]
    assert "c_R" in ax.get_ylabel() and ax.get_xlabel()
    assert [t.get_text() for t in ax.get_xticklabels()] == labels
    fig.canvas.draw()                                      # nothing clipped: the tick labels inside
    box = fig.get_window_extent()
    for t in ax.get_xticklabels():
        e = t.get_window_extent()
        assert e.x0 >= box.x0 - 1 and e.y0 >= box.y0 - 1


def test_parameters_under_refinement_compares_each_runs_answers():
    def level(answers):
        return {"parameters": {"u": [{"study": "u", "K/mu": k, "status": "done", "v / c_R": 1.1,
                                      "rebound / forward": 2.0,
                                      "slip in contact": 0.01, **dict(zip(P.ANSWERS, a))}
                                     for k, a in zip((20.0, 5.0), answers)]}}
    coarse = level([("yes", "no", "no"), ("no", "-", "no")])
    fine = level([("yes", "yes", "no"), ("yes", "no", "no")])
    frame = P.parameters_under_refinement([coarse, fine])
    assert list(frame["run"]) == ["reference", "K/mu = 5"]
    assert frame[f"{P.ANSWERS[0]}: holds"].tolist() == ["yes", "no: no -> yes"]
    assert frame[f"{P.ANSWERS[1]}: holds"].tolist() == ["no: no -> yes", "-"]
    assert frame[f"{P.ANSWERS[2]}: holds"].tolist() == ["yes", "yes"]


ZIP_STUDY = """
[studies.unstated]
mode = "zip"
[studies.unstated.axes]
"material.bulk_to_shear_ratio" = [20.0, 5.0]
"contact.static_friction" = [1.5, 1.0]
"contact.kinetic_friction" = [1.0, 0.8]
"""


def _zip_preset(tmp_path, tiny_preset, study=ZIP_STUDY, only_zip=False):
    text = tiny_preset(tmp_path)
    if only_zip:                              # the tiny preset's E, rho, 3d studies left out
        text = text[:text.index("[studies.E]")]
    path = tmp_path / "zip.toml"
    path.write_text(text + study)
    return path


def test_zip_studies_run_one_point_per_position_and_only_keeps_positions(tmp_path, tiny_preset):
    preset = rp.load_preset(_zip_preset(tmp_path, tiny_preset))
    points = rp.plans(preset)["unstated"]
    assert [(p.config.material.bulk_to_shear_ratio, p.config.contact.static_friction,
             p.config.contact.kinetic_friction) for p in points] == [(20.0, 1.5, 1.0), (5.0, 1.0, 0.8)]
    assert 'mode = "zip"' in rp.sweep_text(preset, preset.studies[-1])
    kept = L.restrict(preset, ["material.bulk_to_shear_ratio=5"]).studies
    assert kept[-1].axes == {"material.bulk_to_shear_ratio": [5.0], "contact.static_friction": [1.0],
                             "contact.kinetic_friction": [0.8]}
    for bad, message in (('mode = "zip"\n', "needs axes of equal length"), ('mode = "grid"\n', "is not allowed")):
        study = ZIP_STUDY.replace('mode = "zip"\n', bad).replace("[1.5, 1.0]", "[1.5]")
        with pytest.raises(UserInputError, match=message):
            rp.load_preset(_zip_preset(tmp_path, tiny_preset, study))


@pytest.fixture(scope="module")
def parameter_levels(tmp_path_factory, tiny_preset):
    root = tmp_path_factory.mktemp("parameters")
    preset = _zip_preset(root, tiny_preset, only_zip=True)
    out = root / "out"
    rc = main(["reproduce", "-o", str(out), "--preset", str(preset), "--levels", "2", "--workers", "2",
               "--no-progress"])
    return out, rc


def test_a_parameter_study_end_to_end_at_two_levels(parameter_levels):
    out, rc = parameter_levels
    assert rc == 0
    per_level = []
    for k in (0, 1):
        level = out / f"level{k}"
        numbers = json.loads((level / "reproduction.json").read_text())
        per_level.append(numbers)
        assert {c["verdict"] for c in numbers["claims"]} == {"not tested"}    # no claims study
        assert numbers["exponents"] == []
        rows = numbers["parameters"]["unstated"]
        table = pd.read_csv(level / "unstated" / "sweep.csv")
        fronts = pd.read_csv(level / "unstated" / "fronts.csv")
        assert [r["K/mu"] for r in rows] == [20.0, 5.0]
        for row in rows:                                   # the page's answers are the rules' own
            one = table[table["point"] == row["point"]]
            assert {a: row[a] for a in P.ANSWERS} == P.run_answers(one, fronts)
            assert row["c_p (m/s)"] == pytest.approx(float(one["longitudinal_wave_speed"].iloc[0]))
        page = (level / "reproduction.md").read_text()
        assert "What the paper left unstated" in page and "Study `unstated` (2 runs" in page
        assert (level / "reproduction" / f"{P.FIGURE}.png").is_file()
    top = json.loads((out / "reproduction.json").read_text())
    assert [r["run"] for r in top["parameters"]] == ["reference", "K/mu = 5, mu_s = 1, mu_k = 0.8"]
    for r, fine in zip(top["parameters"], per_level[1]["parameters"]["unstated"]):
        assert r["level 1: v / c_R"] == fine["v / c_R"] or (pd.isna(r["level 1: v / c_R"])
                                                             and pd.isna(fine["v / c_R"]))
    assert "Parameter studies under refinement" in (out / "reproduction.md").read_text()


def test_master_curve_draws_parameter_runs_unfitted_and_its_legend_inside_the_figure():
    """The parameter studies' runs are drawn (marked not fitted) and leave the fit alone; with many
    groups the legend goes below the axes, inside the saved figure."""
    from detachwave.sweep import reproduce_figures as rf

    def runs(study, n, **over):
        base = {"status": "done", "rayleigh_wave_speed": 17.0, "geometry.radius": 0.02,
                "geometry.kind": "half_disk", "contact.static_friction": 1.5,
                "contact.kinetic_friction": 1.0, "contact.friction_law": "coulomb",
                "material.bulk_to_shear_ratio": 20.0, "loading.indentation_depth": 1e-3,
                "geometry.element_size_contact": 1e-4, "study": study}
        return [{**base, **over, "loading.sliding_velocity": v, "forward_speed_median": 17.0 * (1.1 + 0.01 * i),
                 "point": f"{study}/p{i}"} for i, v in enumerate(np.geomspace(1.0, 8.0, n))]
    claims = pd.DataFrame(runs("E", 6))
    extra = [runs("u", 1, **{"contact.static_friction": s, "contact.kinetic_friction": k})[0]
             for s, k in ((1.0, 0.8), (2.0, 1.5))]
    extra += [runs("u", 1, **{"material.bulk_to_shear_ratio": q})[0] for q in (5.0, 100.0)]
    extra += [runs("u", 1, **{"contact.friction_law": "slip_weakening"})[0]]
    every = pd.concat([claims, pd.DataFrame(extra)], ignore_index=True)
    m = rf.master_curve(claims)
    assert m["n_runs"] == 6 and rf.master_curve(every)["n_runs"] == 11    # the page fits the claims runs
    fig = rf.figure_master_curve(every, m, unfitted=("u",))
    ax = fig.axes[0]
    labels = ax.get_legend_handles_labels()[1]
    assert sum("(not fitted)" in t for t in labels) == 5 and ax.get_legend() is None
    assert len(fig.legends) == 1
    fig.canvas.draw()
    box, legend = fig.get_window_extent(), fig.legends[0].get_window_extent()
    assert legend.x0 >= box.x0 and legend.x1 <= box.x1 and legend.y0 >= box.y0
    assert [t.get_text() for t in ax.get_yticklabels() if t.get_text()]        # plain-number ticks
    assert all("times" not in t.get_text() for t in ax.get_yticklabels())
