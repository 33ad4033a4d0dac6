"""``detachwave reproduce``: the presets, the pipeline on a tiny plan end to end (files, claims
table, master curve, resume, refusals), the figures' labels, and the rules' numbers against
independent computations. The full ``--quick`` run is the slow test at the end."""
from __future__ import annotations

import json
import time

import numpy as np
import pandas as pd
import pytest

from detachwave.cli import main
from detachwave.sweep import reproduce as rp
from detachwave.sweep import reproduce_figures as rf
from detachwave.sweep import store

CLAIM_FIELDS = ("claim", "paper", "measured", "interval_95", "verdict", "mesh", "subsets", "evidence")


def test_packaged_presets_resolve_every_run():
    """Both presets, full and quick, resolve every point; the paper preset is the paper's model
    on the paper's geometry at the paper's speeds and moduli."""
    for name in rp.PRESETS:
        for quick in (False, True):
            plans = rp.plans(rp.load_preset(name, quick=quick))
            assert set(plans) == {"E", "rho", "3d"} | (set() if quick else {"unstated"})
    paper = rp.plans(rp.load_preset("paper"))
    for study in ("E", "rho", "3d"):
        for p in paper[study]:
            c = p.config
            assert c.contact.friction_law == "coulomb" and c.contact.friction_decay == 0.0
            assert c.material.prony_g == [] and c.contact.normal_stress_regularization == 0.0
    assert {p.config.geometry.kind for p in paper["E"] + paper["rho"]} == {"half_disk"}
    assert {p.config.geometry.kind for p in paper["3d"]} == {"hemisphere"}
    e = {(p.config.material.youngs_modulus, p.config.loading.sliding_velocity) for p in paper["E"]}
    assert e == {(m, v) for m in (0.3e6, 1.1e6, 1.5e6, 4.8e6, 21e6, 28e6) for v in (1.0, 3.0, 8.0)}
    assert sorted(p.config.material.density for p in paper["rho"]) == [575.0, 1150.0, 2300.0, 4600.0]
    # the parameter study: the reference, then one setting (or the friction pair) changed per run
    unstated = [p.config for p in paper["unstated"]]
    settings = [(c.material.bulk_to_shear_ratio, (c.contact.static_friction, c.contact.kinetic_friction),
                 c.contact.friction_law, c.loading.indentation_depth) for c in unstated]
    assert settings[0] == (20.0, (1.5, 1.0), "coulomb", 1e-3)
    assert [sum(a != b for a, b in zip(s, settings[0])) for s in settings[1:]] == [1] * 7
    assert {c.material.youngs_modulus for c in unstated} == {1.1e6}
    assert {c.loading.sliding_velocity for c in unstated} == {3.0}
    quick = rp.plans(rp.load_preset("paper", quick=True))
    assert len(quick["3d"]) == 1 and sum(map(len, quick.values())) <= 10


def test_bad_presets_are_refused(tmp_path, tiny_preset):
    from detachwave.errors import UserInputError

    text = tiny_preset(tmp_path)
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace('"material.density"', '"material.densty"'))
    with pytest.raises(UserInputError, match="densty"):
        rp.load_preset(bad)
    bad.write_text(text + '\n[quick.studies.nope]\nskip = true\n')
    with pytest.raises(UserInputError, match="nope"):
        rp.load_preset(bad, quick=True)
    with pytest.raises(UserInputError, match="neither a packaged preset"):
        rp.load_preset("no-such-preset")


def test_dry_run_prints_the_estimated_cost(tmp_path, capsys):
    from detachwave.run.estimate import estimate, format_seconds, total

    assert main(["reproduce", "-o", str(tmp_path / "out"), "--dry-run", "--preset", "paper", "--quick"]) == 0
    out = capsys.readouterr().out
    points = [p for ps in rp.plans(rp.load_preset("paper", quick=True)).values() for p in ps]
    expected = format_seconds(total([estimate(p.config) for p in points])["wall_time"])
    assert f"in all: {len(points)} runs" in out and expected in out
    assert not (tmp_path / "out").exists()                   # a dry run writes nothing


@pytest.fixture(scope="module")
def tiny(tmp_path_factory, tiny_preset):
    root = tmp_path_factory.mktemp("reproduce")
    preset = root / "tiny.toml"
    preset.write_text(tiny_preset(root))
    out = root / "out"
    start = time.perf_counter()
    rc = main(["reproduce", "-o", str(out), "--preset", str(preset), "--workers", "2", "--no-progress"])
    return preset, out, rc, time.perf_counter() - start


def test_pipeline_writes_every_file(tiny):
    _, out, rc, _ = tiny
    assert rc == 0
    for name in ("reproduce.json", "reproduction.md", "reproduction.json", "specs/E.toml", "specs/rho.toml",
                 "E/sweep.csv", "rho/sweep.csv", "E/report/report.md", "rho/report/report.md"):
        assert (out / name).is_file(), name
    assert not (out / "3d").exists()                          # skipped study
    table = pd.read_csv(out / "E" / "sweep.csv")
    assert len(table) == 4 and (table["status"] == "done").all()
    numbers = json.loads((out / "reproduction.json").read_text())
    for path in numbers["figures"].values():
        assert (out / path).is_file()
    assert {"fig4a_speed_vs_E", "fig4b_speed_vs_rho", "fig4c_frequency_vs_E", "master_curve",
            "fig3_kymograph_speeds_force", "fig2b_stick_slip", "figA1_normal_force"} <= set(numbers["figures"])
    page = (out / "reproduction.md").read_text()
    assert "Generated by `detachwave reproduce" in page and "QUICK" not in page


def test_claims_table_has_one_row_per_claim(tiny):
    _, out, _, _ = tiny
    claims = json.loads((out / "reproduction.json").read_text())["claims"]
    assert [c["claim"] for c in claims] == list(rf.CLAIM_ORDER)
    for c in claims:
        assert set(CLAIM_FIELDS) <= set(c)
        assert c["verdict"] in ("reproduced", "partly", "not reproduced", "not tested")
    mesh = {c["claim"]: c["mesh"] for c in claims}
    assert mesh["1"] == "2D h = 0.5 mm"                        # the element size at the contact


def test_master_curve_number_is_computed_from_the_runs(tiny):
    _, out, _, _ = tiny
    numbers = json.loads((out / "reproduction.json").read_text())["master_curve"]
    table = pd.concat([pd.read_csv(out / s / "sweep.csv") for s in ("E", "rho")], ignore_index=True)
    again = rf.master_curve(table)
    for key in ("s_curve", "s_fixed_V", "ratio", "n_runs"):
        a, b = numbers[key], again[key]
        assert (a is None and not np.isfinite(b)) or a == pytest.approx(b, rel=1e-12), key


def test_rerun_resumes_and_skips_finished_runs(tiny, capsys):
    preset, out, _, _ = tiny
    markers = {p: p.read_text() for p in out.glob(f"*/points/*/{store.DONE}")}
    assert len(markers) == 6
    capsys.readouterr()
    assert main(["reproduce", "-o", str(out), "--preset", str(preset), "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "study E: 4 runs, 0 run now, 4 skipped" in text and "study rho: 2 runs, 0 run now, 2 skipped" in text
    assert {p: p.read_text() for p in out.glob(f"*/points/*/{store.DONE}")} == markers


def test_another_preset_or_a_foreign_folder_is_refused(tiny, tmp_path, capsys):
    preset, out, _, _ = tiny
    assert main(["reproduce", "-o", str(out), "--preset", "paper", "--quick"]) == 2
    assert "holds the reproduction study of preset 'tiny'" in capsys.readouterr().err
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("my own notes")
    for extra in ([], ["--overwrite"]):
        assert main(["reproduce", "-o", str(foreign), "--preset", str(preset), *extra]) == 2
        assert sorted(p.name for p in foreign.iterdir()) == ["notes.txt"]


def test_figures_label_their_axes_with_symbols_and_units(tiny):
    """Every axis of every figure: a name, a $symbol$ and (units); colour bars a $symbol$
    (dimensionless ones carry no unit, detachwave.plot.figures.axis_label)."""
    from detachwave.sweep.reproduce import load_preset

    preset, out, _, _ = tiny
    data = {}
    for name in ("E", "rho"):
        table, fronts, fits, meta = rf.study_data(out / name)
        data[name] = (table, fronts, fits, {**meta, "_folder": out / name})
    table, _ = rf.combined(data)
    figs, notes = rf.all_figures(load_preset(preset), data, rf.master_curve(table))
    assert not notes and len(figs) == 7
    for name, (fig, _caption) in figs.items():
        main_axes = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
        assert main_axes[0].get_xlabel() and main_axes[0].get_ylabel(), name
        for ax in fig.axes:
            labels = [label for label in (ax.get_xlabel(), ax.get_ylabel()) if label]
            assert labels, name                       # a twin axis has its y label only
            for label in labels:
                assert "$" in label, (name, label)
                if ax in main_axes:
                    assert label.endswith(")") and "(" in label, (name, label)


# ---- the rules against independent computations ------------------------------------------------

def _synthetic(ys, xs, v, group_extra=None):
    n = len(ys)
    base = {"status": ["done"] * n, "rayleigh_wave_speed": [1.0] * n, "loading.sliding_velocity": v,
            "forward_speed_median": ys, "loading.indentation_depth": [1e-3] * n,
            "geometry.radius": [0.02] * n, "contact.static_friction": [1.5] * n,
            "contact.kinetic_friction": [1.0] * n, "geometry.kind": ["half_disk"] * n,
            "geometry.element_size_contact": [1e-4] * n}
    table = pd.DataFrame(base)
    table["rayleigh_wave_speed"] = np.asarray(v, float) / np.asarray(xs, float)
    table["forward_speed_median"] = np.asarray(ys, float) * table["rayleigh_wave_speed"]
    return table


def test_master_curve_against_numpy():
    """Runs on an exact curve ln y = 0.1 (ln x)^2 + 0.3 ln x: s_curve = 0 and the runs collapse;
    perturbed, s_curve and s_fixed_V equal numpy's residual and pooled within-group rms."""
    rng = np.random.default_rng(1)
    v = np.repeat([1.0, 3.0, 8.0], 4)
    x = v / np.tile([9.0, 17.0, 36.0, 75.0], 3)
    exact = np.exp(0.1 * np.log(x) ** 2 + 0.3 * np.log(x))
    m = rf.master_curve(_synthetic(exact, x, v))
    assert m["s_curve"] == pytest.approx(0.0, abs=1e-10) and m["collapse"] is True
    assert m["coefficients"] == pytest.approx([0.1, 0.3, 0.0], abs=1e-10)
    noisy = exact * np.exp(0.02 * rng.standard_normal(x.size))
    m = rf.master_curve(_synthetic(noisy, x, v))
    lx, ly = np.log(x), np.log(noisy)
    resid = ly - np.polyval(np.polyfit(lx, ly, 2), lx)
    assert m["s_curve"] == pytest.approx(np.sqrt(np.sum(resid ** 2) / (x.size - 3)), rel=1e-9)
    within = sum(np.sum((ly[v == s] - ly[v == s].mean()) ** 2) for s in (1.0, 3.0, 8.0))
    assert m["s_fixed_V"] == pytest.approx(np.sqrt(within / (x.size - 3)), rel=1e-9)
    # constant v / c_R: nothing changes with E at fixed V, so the collapse is not tested
    flat = rf.master_curve(_synthetic(np.full(x.size, 1.1), x, v))
    assert flat["s_fixed_V"] == pytest.approx(0.0, abs=1e-12) and flat["collapse"] is None


def test_wilson_interval_against_the_formula():
    # Wilson (1927) for 8 of 10 at 95 %, by hand: centre (0.8 + z^2/20) / (1 + z^2/10) = 0.7167,
    # half-width z sqrt(0.016 + z^2/400) / (1 + z^2/10) = 0.2266 (z = 1.96)
    p, low, high = rf.wilson_interval(8, 10)
    assert p == 0.8 and low == pytest.approx(0.4902, abs=1e-4) and high == pytest.approx(0.9433, abs=1e-4)


def test_median_interval_covers_the_median():
    rng = np.random.default_rng(3)
    values = rng.normal(2.0, 0.1, 200)
    med, low, high = rf.median_interval(values)
    assert med == np.median(values) and low < med < high
    # the standard error of a normal sample's median: 1.2533 sigma / sqrt(n); the 95 % interval
    # is about +- 1.96 of it, within the bootstrap's spread (here 30 %)
    assert (high - low) / 2 == pytest.approx(1.96 * 1.2533 * 0.1 / np.sqrt(200), rel=0.3)


def test_verdicts_combine_over_subsets():
    assert rf.combine(["reproduced", "not tested"]) == "reproduced"
    assert rf.combine(["reproduced", "not reproduced"]) == "partly"
    assert rf.combine(["not reproduced", "not tested"]) == "not reproduced"
    assert rf.combine(["not tested"]) == "not tested"


@pytest.mark.slow
def test_quick_variant_end_to_end(tmp_path):
    """``reproduce --quick`` as CI would run it (10 runs, one of them 3D): under 5 minutes."""
    start = time.perf_counter()
    assert main(["reproduce", "-o", str(tmp_path / "q"), "--quick", "--preset", "paper", "--no-progress"]) == 0
    elapsed = time.perf_counter() - start
    page = (tmp_path / "q" / "reproduction.md").read_text()
    assert "QUICK VARIANT" in page and "not evidence" in page
    assert elapsed < 300, elapsed
