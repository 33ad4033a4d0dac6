"""`detachwave converge` end to end on a tiny case (two levels, very coarse, 0.3 ms of sliding),
and the study's planning and bookkeeping (levels, blow-ups as results, resume) without runs."""
from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from detachwave.cli import main
from detachwave.errors import UserInputError
from detachwave.sweep import store
from detachwave.sweep.converge import (QUANTITIES, common_window, converge, failed_levels,
                                       level_sizes, level_state, levels_to_run, plan_study,
                                       sweep_text, write_plan)

TINY = ["geometry.element_size_contact=8e-4", "loading.indentation_time=4e-4",
        "loading.hold_time=2e-4", "loading.sliding_time=3e-4", "output.frame_interval=2e-6"]


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """The command line run once: demo case, levels at 0.8 and 0.4 mm at the contact."""
    out = tmp_path_factory.mktemp("converge") / "study"
    argv = ["converge", "demo", "-o", str(out), "--levels", "2", "--no-progress"]
    for item in TINY:
        argv += ["--set", item]
    assert main(argv) == 0
    return out


def test_files_hold_the_levels(study):
    table = pd.read_csv(study / "converge.csv")
    assert table["element_size_contact_m"].tolist() == [8e-4, 4e-4]
    assert table["status"].tolist() == ["completed", "completed"]
    assert table["n_elements"].is_monotonic_increasing and table["n_elements"].iloc[0] > 100
    assert table["time_step_s"].iloc[1] < table["time_step_s"].iloc[0]     # follows the mesh
    assert (table["wall_time_s"] > 0).all()
    summary = json.loads((study / "converge.json").read_text())
    assert [r["element_size_contact"] for r in summary["level_results"]] == [8e-4, 4e-4]
    assert set(summary["convergence"]) == set(QUANTITIES)
    assert summary["git_commit"]
    order = pd.read_csv(study / "converge_order.csv")
    assert order["quantity"].tolist() == list(QUANTITIES)
    md = (study / "converge.md").read_text()
    assert "| 0.8 |" in md and "| 0.4 |" in md and "GCI" in md
    assert "criteria met" in md and "no level blows up" in md
    assert [c["quantity"] for c in summary["criteria"]][-1] == "no_blow_up"
    assert (study / "kymographs.png").stat().st_size > 10_000
    # the study is a sweep folder: one point per level, both done
    sweep = pd.read_csv(study / "sweep.csv")
    assert sweep["status"].tolist() == ["done", "done"]
    for point in table["point"]:
        assert (study / "points" / point / store.DONE).exists()


def test_quantities_match_the_results(study):
    """Mean Ft/Fn and contact length recomputed from each level's result.nc over the window
    (start of sliding + ramp to the common end); their two-level GCI from the closed form."""
    table = pd.read_csv(study / "converge.csv")
    summary = json.loads((study / "converge.json").read_text())
    t_end = summary["window"]["end_s"]
    ramp = 1.0e-4                                    # loading.ramp_time of the defaults
    for _, row in table.iterrows():
        with xr.open_dataset(study / "points" / row["point"] / "result.nc", engine="h5netcdf") as ds:
            t0 = ds.attrs["sliding_start_time"]
            win = ds.sel(time=slice(t0 + ramp, t_end))
            ratio = (win["tangential_force"] / win["normal_force"]).values
            assert row["ft_fn_mean"] == pytest.approx(np.mean(ratio), rel=1e-9)
            assert row["contact_length_mean_m"] == pytest.approx(float(win["contact_length"].mean()),
                                                                 rel=1e-9)
            assert row["end_time_s"] == pytest.approx(float(ds["time"][-1]))
    f2, f1 = table["ft_fn_mean"]                     # coarse, fine
    c = summary["convergence"]["ft_fn_mean"]
    assert c["status"] == "two_levels"
    # converge.csv holds 10 significant digits; a 2 % difference of them is good to ~1e-8
    assert c["change"] == pytest.approx((f1 - f2) / f1, rel=1e-7)
    assert c["gci_fine"] == pytest.approx(3.0 * abs((f1 - f2) / f1) / (2.0 ** 2 - 1), rel=1e-7)
    assert t_end == pytest.approx(min(table["end_time_s"]))


def test_rerun_needs_resume_and_skips_done_levels(study):
    with pytest.raises(UserInputError, match="--resume"):
        converge("demo", study, levels=2, overrides=TINY, progress=False)
    plan = plan_study("demo", 2, 2.0, TINY, out_dir=study)
    assert levels_to_run(plan, study) == [] and failed_levels(plan, study) == []
    # another config on resume mixes two studies: refused before anything runs
    with pytest.raises(UserInputError, match="another config"):
        converge("demo", study, levels=2, overrides=[*TINY, "loading.sliding_velocity=2.0"],
                 resume=True, progress=False)


def test_level_sizes():
    assert level_sizes(1e-4, 1e-3, 3, 2) == [(1e-4, 1e-3), (5e-5, 1e-3), (2.5e-5, 1e-3)]
    # element_size_far is lifted to the contact size where it would fall below it
    assert level_sizes(2e-3, 1e-3, 3, 2.0) == [(2e-3, 2e-3), (1e-3, 1e-3), (5e-4, 1e-3)]
    sizes = level_sizes(2e-4, 1e-3, 4, 1.5)
    assert [h for h, _ in sizes] == pytest.approx([2e-4 / 1.5 ** k for k in range(4)], rel=1e-11)


def test_split_levels_are_the_coarsest_mesh_split(tmp_path):
    """--refine split: level k is level 0's mesh split r^k times per edge (both element sizes
    divided by r^k, geometry.subdivide = r^k), so its element count is r^(2k) times level 0's."""
    from detachwave.mesh.body import build_mesh
    assert level_sizes(2e-4, 1e-3, 3, 2, "split") == [(2e-4, 1e-3), (1e-4, 5e-4), (5e-5, 2.5e-4)]
    plan = plan_study("demo", 3, 2.0, ["geometry.element_size_contact=8e-4"], out_dir=tmp_path, refine="split")
    g = [p.config.geometry for p in plan.points]
    assert [x.subdivide for x in g] == [1, 2, 4]
    assert [x.element_size_contact for x in g] == [8e-4, 4e-4, 2e-4]
    assert [x.element_size_far for x in g] == [1e-3, 5e-4, 2.5e-4]
    counts = [build_mesh(x).n_elements for x in g[:2]]
    assert counts[1] == 4 * counts[0]
    assert plan.refine == "split" and "--refine split" in sweep_text(plan)
    with pytest.raises(UserInputError, match="whole number"):
        plan_study("demo", 3, 1.5, refine="split")
    with pytest.raises(UserInputError, match="--refine"):
        plan_study("demo", 3, 2.0, refine="nested")
    assert main(["converge", "demo", "-o", str(tmp_path / "bad"), "--refine", "nested", "--dry-run"]) == 2


def test_plan_checks_its_input(tmp_path):
    with pytest.raises(UserInputError, match="--levels"):
        plan_study("demo", levels=1)
    with pytest.raises(UserInputError, match="--ratio"):
        plan_study("demo", levels=3, ratio=1.0)
    with pytest.raises(UserInputError, match="time_step"):
        plan_study("demo", overrides=["solver.time_step=1e-7"])
    with pytest.raises(UserInputError, match="not a file"):
        plan_study(str(tmp_path / "missing.toml"))
    config = tmp_path / "case.toml"
    config.write_text("[geometry]\nelement_size_contact = 4e-4\n")
    plan = plan_study(str(config), levels=3, ratio=2.0, quick=True)
    sizes = [p.config.geometry.element_size_contact for p in plan.points]
    assert sizes == [4e-4, 2e-4, 1e-4]
    assert all(p.config.loading.sliding_time == 2.5e-3 for p in plan.points)      # --quick
    assert any("mesh_damping_ratio" in n for n in plan.notes)


def test_dry_run_lists_levels_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "dry"
    assert main(["converge", "demo", "-o", str(out), "--levels", "3", "--dry-run",
                 "--set", "geometry.element_size_contact=2e-4"]) == 0
    text = capsys.readouterr().out
    assert "0.2" in text and "0.1" in text and "0.05" in text and "elements" in text
    assert not out.exists()
    assert main(["converge", "demo", "-o", str(out), "--levels", "1"]) == 2


def test_blow_up_is_a_result(tmp_path):
    """A level that blew up keeps FAILED.json (SimulationUnstable) and counts as done: it is not
    rerun, even with retry_failed; a level that failed otherwise reruns with retry_failed."""
    plan = plan_study("demo", 3, 2.0, TINY, out_dir=tmp_path)
    blown, other, fresh = plan.points
    store.mark_failed(store.point_dir(tmp_path, blown.id),
                      {"status": "failed", "error_type": "SimulationUnstable", "error": "unstable"})
    store.mark_failed(store.point_dir(tmp_path, other.id),
                      {"status": "failed", "error_type": "UserInputError", "error": "memory"})
    assert level_state(blown, tmp_path)["status"] == "blew up"
    assert level_state(other, tmp_path)["status"] == "failed"
    assert level_state(fresh, tmp_path)["status"] == "not run"
    assert levels_to_run(plan, tmp_path) == [fresh]
    assert levels_to_run(plan, tmp_path, retry_failed=True) == [other, fresh]
    assert failed_levels(plan, tmp_path) == [other.id]
    # a kept blow-up must come from this config: one of another config is refused on resume
    with pytest.raises(UserInputError, match="blew up with another config"):
        write_plan(plan, tmp_path, "demo")
    store.mark_failed(store.point_dir(tmp_path, blown.id),
                      {"status": "failed", "error_type": "SimulationUnstable", "error": "unstable",
                       "config_hash": blown.config_hash})
    write_plan(plan, tmp_path, "demo")
    assert len(pd.read_csv(tmp_path / store.PLAN)) == 3


def test_common_window():
    states = [{"end_time": 6.0e-3}, {"end_time": 4.2e-3}, {"end_time": math.nan},
              {"end_time": 1.0e-3}]
    # the last level never reached sliding (3.6 ms): it does not cut the window
    assert common_window(states, [3.6e-3] * 4) == 4.2e-3
    assert math.isnan(common_window([{"end_time": math.nan}], [3.6e-3]))


def _level(state="completed", **metrics):
    from detachwave.sweep.converge import LevelResult

    class _P:                      # criteria() reads a level's id only when it did not complete
        id = "h-test"
    return LevelResult(_P(), {"status": state, "end_time": 9.6e-3}, metrics)


def test_criteria_between_the_two_finest_levels():
    """The acceptance table against changes worked by hand: relative (fine - coarse) / fine, the
    slip fraction absolute, the crossing frequency also within the combined standard error, a
    quantity missing at one level not met, and a blow-up at any level."""
    from detachwave.sweep.converge import TOLERANCES, criteria, criteria_rows, parse_tolerances

    base = dict(onset_time=1.00e-3, forward_speed_median=20.0, rebound_speed_median=14.0,
                front_frequency=8000.0, front_frequency_uncertainty=100.0, ft_fn_mean=0.50,
                slip_fraction_in_contact=0.10)
    fine = dict(onset_time=1.025e-3, forward_speed_median=20.5, rebound_speed_median=math.nan,
                front_frequency=7000.0, front_frequency_uncertainty=1500.0, ft_fn_mean=0.51,
                slip_fraction_in_contact=0.125)
    rows = {r["quantity"]: r for r in criteria([_level(**base), _level(**base), _level(**fine)])}
    assert rows["onset_time"]["change"] == pytest.approx(0.025e-3 / 1.025e-3)       # 2.44 % > 2 %
    assert not rows["onset_time"]["met"]
    assert rows["forward_speed_median"]["change"] == pytest.approx(0.5 / 20.5)      # 2.44 % < 3 %
    assert rows["forward_speed_median"]["met"]
    assert not rows["rebound_speed_median"]["met"]
    assert rows["rebound_speed_median"]["how"] == "not measured at both levels"
    # -14.3 %, but 1000 Hz against sqrt(100^2 + 1500^2) = 1503 Hz: 0.67 standard errors
    assert rows["front_frequency"]["change"] == pytest.approx(-1000 / 7000)
    assert rows["front_frequency"]["met"] and "0.67 standard errors" in rows["front_frequency"]["how"]
    assert rows["ft_fn_mean"]["met"]                                                # 1.96 %
    assert rows["slip_fraction_in_contact"]["change"] == pytest.approx(0.025)       # absolute
    assert not rows["slip_fraction_in_contact"]["met"]
    assert rows["no_blow_up"]["met"]
    head, table = criteria_rows(list(rows.values()))
    assert len(head) == 5 and len(table) == len(TOLERANCES) + 1
    assert table[0][:4] == ["onset (ms)", "1.000 -> 1.025", "+2.4%", "2 %"]
    # a blow-up at the coarsest level fails the last criterion; looser tolerances pass the onset
    rows = {r["quantity"]: r for r in criteria([_level("blew up", **base), _level(**base), _level(**fine)],
                                               parse_tolerances(["onset_time=0.03"]))}
    assert rows["onset_time"]["met"] and not rows["no_blow_up"]["met"]
    assert criteria([_level(**base)]) == []


@pytest.mark.parametrize("item", ["onset=0.02", "onset_time", "onset_time=0", "onset_time=x",
                                  "ft_fn_mean=-1", "ft_fn_mean=nan"])
def test_bad_tolerance_is_refused(item, tmp_path):
    from detachwave.sweep.converge import parse_tolerances

    with pytest.raises(UserInputError, match="--tolerance"):
        parse_tolerances([item])
    assert main(["converge", "demo", "-o", str(tmp_path / "s"), "--dry-run", "--tolerance", item]) == 2


def test_noise_seed_zero_reproduces_the_level_and_seeds_move_only_free_nodes(study, tmp_path):
    """detachwave.sweep.noise on the tiny study: the unperturbed rerun through the importer gives
    the level's numbers exactly (the solver is deterministic); a seed moves every node on none
    of the mesh's named sets by at most the amplitude, and no node of a set."""
    from detachwave.config.load import load_config
    from detachwave.mesh.body import build_mesh
    from detachwave.sweep import noise

    point, record = noise.level_point(study, 0)
    row = noise.run_seed(study, 0, 0, tmp_path)
    assert noise.compare_to_level(study, row) == []
    assert row["ft_fn_mean"] == record["ft_fn_mean"]
    mesh = build_mesh(load_config(study / "points" / point / "config.toml").geometry)
    moved, a = noise.perturbed_mesh(mesh, seed=3)
    extent = float(np.max(mesh.nodes.max(axis=0) - mesh.nodes.min(axis=0)))
    assert a == pytest.approx(1e-9 * extent)
    d = np.abs(moved.points[:, :2] - mesh.nodes)
    on_set = np.zeros(mesh.n_nodes, bool)
    for ids in mesh.boundaries.values():
        on_set[ids] = True
    assert on_set.any() and (~on_set).any()
    assert np.all(d[on_set] == 0.0)
    assert np.all(d[~on_set] <= a) and np.all(d[~on_set].max(axis=0) > 0.5 * a)
    same, _ = noise.perturbed_mesh(mesh, seed=0)
    assert np.array_equal(same.points[:, :2], mesh.nodes)
    # a changed quantity is reported
    assert noise.compare_to_level(study, {**row, "ft_fn_mean": row["ft_fn_mean"] * (1 + 1e-12)}) == ["ft_fn_mean"]
    with pytest.raises(UserInputError, match="--level 5"):
        noise.level_point(study, 5)


def test_noise_table_against_hand_computed_bands(tmp_path):
    """The band of a level (its own value and its seeds'), its spread and the change to the next
    finer level, from a converge.json and rows.jsonl written by hand."""
    from detachwave.sweep import noise
    from detachwave.sweep.converge import QUANTITIES

    def level(**values):
        return {"status": "completed", "point": "p", **{n: None for n in QUANTITIES}, **values}

    (tmp_path / "converge.json").write_text(json.dumps({"window": {"end_s": 1.0}, "level_results": [
        level(forward_speed_median=20.0, slip_fraction_in_contact=0.10),
        level(forward_speed_median=21.0, slip_fraction_in_contact=0.13)]}))
    for seed, v, s in ((1, 19.6, 0.12), (2, 20.4, float("nan")), (0, 20.0, 0.10)):
        noise.append_row(tmp_path, {"level": 0, "seed": seed, "forward_speed_median": v,
                                    "slip_fraction_in_contact": s})
    t = noise.noise_table(tmp_path, tmp_path).set_index("quantity")
    f = t.loc["forward_speed_median"]
    assert (f["min"], f["max"], f["runs"]) == (19.6, 20.4, 3)          # seed 0 is the level itself
    assert f["spread"] == pytest.approx(0.8 / 20.0)
    assert f["change_to_finer"] == pytest.approx(1.0 / 21.0)
    s = t.loc["slip_fraction_in_contact"]
    assert (s["min"], s["max"], s["runs"]) == (0.10, 0.12, 2)          # the NaN seed is left out
    assert s["spread"] == pytest.approx(0.02) and s["change_to_finer"] == pytest.approx(0.03)
    assert t.loc["onset_time", "runs"] == 0


def test_noise_seeds_put_round_off_bands_beside_the_criteria(study, tmp_path):
    """converge --resume --noise-seeds 1 on a copy of the tiny study: one perturbed rerun of each
    of the two levels, their bands (the level's value and the seed's) in converge.md and
    converge.json, the verdicts unchanged; a second call reuses the rows; a bad count exits 2."""
    import shutil

    from detachwave.sweep import noise

    copy = tmp_path / "study"
    shutil.copytree(study, copy)
    before = json.loads((copy / "converge.json").read_text())
    converge("demo", copy, levels=2, overrides=TINY, resume=True, progress=False, noise_seeds=1)
    after = json.loads((copy / "converge.json").read_text())
    assert [c["met"] for c in after["criteria"]] == [c["met"] for c in before["criteria"]]
    rows = noise.read_rows(copy / "noise")
    assert sorted(zip(rows["level"], rows["seed"])) == [(0, 1), (1, 1)]
    for level in after["noise"]:
        row = rows[rows["level"] == level["level"]].iloc[0]
        band = level["bands"]["ft_fn_mean"]
        values = [after["level_results"][level["level"]]["ft_fn_mean"], row["ft_fn_mean"]]
        assert (band["min"], band["max"], band["runs"]) == (min(values), max(values), 2)
        assert band["spread"] == pytest.approx((max(values) - min(values)) / values[0])
    assert "Round-off bands of the two finest levels" in (copy / "converge.md").read_text()
    converge("demo", copy, levels=2, overrides=TINY, resume=True, progress=False, noise_seeds=1)
    assert len(noise.read_rows(copy / "noise")) == 2                      # nothing rerun
    assert main(["converge", "demo", "-o", str(tmp_path / "s"), "--dry-run", "--noise-seeds", "-1"]) == 2


def test_a_seed_that_blows_up_is_recorded_and_left_out_of_the_band(study, tmp_path, monkeypatch):
    """A round-off rerun that goes unstable is a result: its row says so, the study's tables are
    still written, and the band holds only the runs that completed (here the level alone)."""
    import shutil

    from detachwave.errors import SimulationUnstable
    from detachwave.sweep import noise

    def unstable(*args, **kwargs):
        raise SimulationUnstable("kinetic energy grew by 1e6 at t = 0.5 ms")

    monkeypatch.setattr(noise, "run_config_seed", unstable)
    copy = tmp_path / "study"
    shutil.copytree(study, copy)
    converge("demo", copy, levels=2, overrides=TINY, resume=True, progress=False, noise_seeds=1)
    summary = json.loads((copy / "converge.json").read_text())
    assert [lv["blew_up"] for lv in summary["noise"]] == [1, 1]
    assert all(lv["bands"]["ft_fn_mean"]["runs"] == 1 for lv in summary["noise"])
    rows = noise.read_rows(copy / "noise")
    assert rows["status"].tolist() == ["blew up", "blew up"]
    assert "1 of them blew up" in (copy / "converge.md").read_text()


def test_interim_reads_a_level_under_way_from_its_checkpoint(study, tmp_path):
    """converge --interim on a copy of the tiny study whose finest level is made "under way": no
    marker, a checkpoint.npz of its config and a result.checkpoint.nc that stops 0.25 ms into sliding. Nothing runs; the tables go
    to interim/ over the window that ends at the checkpoint, the level's status says so, mean Ft/Fn
    is recomputed by hand over that window, and the study's own tables are not touched."""
    import shutil

    from detachwave.run.checkpoint import RESULT_COPY, config_hash
    from detachwave.sweep.converge import INTERIM

    copy = tmp_path / "study"
    shutil.copytree(study, copy)
    table = pd.read_csv(copy / "converge.csv")
    fine = copy / "points" / table["point"].iloc[1]
    (fine / store.DONE).unlink()
    with xr.open_dataset(fine / "result.nc", engine="h5netcdf") as ds:
        t_cut = float(ds.attrs["sliding_start_time"]) + 2.5e-4
        part = ds.sel(time=slice(None, t_cut)).load()
    part.to_netcdf(fine / RESULT_COPY, engine="h5netcdf")
    (fine / "result.nc").unlink()                   # a running level's file is not read
    point = plan_study("demo", 2, 2.0, TINY, out_dir=copy).points[1]
    np.savez(fine / "checkpoint.npz", config_hash=np.array(config_hash(point.config)))   # as the solver writes it
    own = {name: (copy / name).read_bytes() for name in ("converge.md", "converge.json", "converge.csv")}
    argv = ["converge", "demo", "-o", str(copy), "--levels", "2", "--interim", "--no-progress"]
    for item in TINY:
        argv += ["--set", item]
    assert main(argv) == 0
    assert {name: (copy / name).read_bytes() for name in own} == own
    assert not (fine / "result.nc").exists() and not (fine / store.DONE).exists()   # nothing ran
    summary = json.loads((copy / INTERIM / "converge.json").read_text())
    t_end = float(part["time"][-1])
    assert summary["window"]["end_s"] == pytest.approx(t_end, rel=1e-12)
    assert [r["status"] for r in summary["level_results"]] == ["completed", "under way"]
    assert summary["level_results"][1]["wall_time"] is None         # not known before the end
    ramp = 1.0e-4                                   # loading.ramp_time of the defaults
    for k, path in enumerate([copy / "points" / table["point"].iloc[0] / "result.nc", fine / RESULT_COPY]):
        with xr.open_dataset(path, engine="h5netcdf") as ds:
            win = ds.sel(time=slice(ds.attrs["sliding_start_time"] + ramp, t_end))
            ratio = (win["tangential_force"] / win["normal_force"]).values
            assert summary["level_results"][k]["ft_fn_mean"] == pytest.approx(np.mean(ratio), rel=1e-9)
    md = (copy / INTERIM / "converge.md").read_text()
    assert f"under way (checkpoint at {t_end * 1e3:.3f} ms)" in md and "interim reading" in md
    assert summary["criteria"][-1]["met"] is False              # a level under way has not completed
    assert (copy / INTERIM / "kymographs.png").stat().st_size > 10_000
    # a checkpoint of another config under way is refused
    np.savez(fine / "checkpoint.npz", config_hash=np.array("0" * 64))
    with pytest.raises(UserInputError, match="under way run another config"):
        converge("demo", copy, levels=2, overrides=TINY, interim=True, progress=False)


def test_interim_refuses_what_it_cannot_read(study, tmp_path):
    """--interim on a folder with no study, with another config than the study's, or with
    --noise-seeds: one message each, exit code 2."""
    base = ["converge", "demo", "--levels", "2", "--interim", "--no-progress"]
    tiny = [a for item in TINY for a in ("--set", item)]
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main([*base, "-o", str(empty), *tiny]) == 2
    assert main([*base, "-o", str(study), *tiny, "--set", "loading.sliding_velocity=2.0"]) == 2
    assert main([*base, "-o", str(study), *tiny, "--noise-seeds", "1"]) == 2
    with pytest.raises(UserInputError, match="another config"):
        converge("demo", study, levels=2, overrides=[*TINY, "loading.sliding_velocity=2.0"],
                 interim=True, progress=False)
    with pytest.raises(UserInputError, match="none of this study's levels"):
        converge("demo", study, levels=2, overrides=[*TINY, "geometry.element_size_contact=6e-4"],
                 interim=True, progress=False)
    assert not (study / "interim").exists()
