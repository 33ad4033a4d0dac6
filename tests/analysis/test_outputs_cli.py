"""write_outputs, summary.json and the ``detachwave analyze`` command (exit code 2 on bad input)."""
import json

import matplotlib.axes
import pandas as pd
import pytest

from detachwave.analysis import analyze, write_outputs
from detachwave.analysis.fronts import FRONT_COLUMNS
from detachwave.analysis.synthetic_signals import (add_force_history, add_normal_force_snapshots,
                                                   add_tracked_point)
from detachwave.cli import main
from detachwave.errors import UserInputError
from detachwave.plot import figures

ALL_FIGURES = {"kymograph.png", "front_speeds.png", "forces.png", "stick_slip.png",
               "normal_force.png", "frequency.png"}


@pytest.fixture(scope="module")
def full_dataset(paper_cycles):
    ds, truth = paper_cycles
    a = truth.of("forward")[0].t_start
    ds = add_force_history(ds, [(a, a + 2e-4, a + 4e-4, a + 6e-4)])
    return add_normal_force_snapshots(add_tracked_point(ds))


def test_write_outputs_files_columns_and_summary(full_dataset, tmp_path):
    analysis = analyze(full_dataset)
    paths = write_outputs(analysis, full_dataset, tmp_path)
    assert {p.name for p in paths} == ALL_FIGURES | {"fronts.csv", "summary.json"}
    assert all(p.stat().st_size > 0 for p in paths)
    table = pd.read_csv(tmp_path / "fronts.csv")
    assert tuple(table.columns) == FRONT_COLUMNS and len(table) == len(analysis.fronts)
    assert set(table["kind"]) <= {"stick", "forward", "rebound"}
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["n_fronts"] == len(table)
    assert summary["fronts_by_kind"]["forward"]["count"] == 3
    assert summary["events"]["A"] is not None and summary["stick_slip"] is not None
    with pytest.raises(UserInputError, match="already exist"):
        write_outputs(analysis, full_dataset, tmp_path)
    write_outputs(analysis, full_dataset, tmp_path, overwrite=True)


def test_figures_skip_absent_data(paper_cycles, tmp_path):
    ds = paper_cycles[0].drop_vars("scratch_contact")
    names = {p.name for p in write_outputs(analyze(ds), ds, tmp_path)}
    assert names == {"fronts.csv", "summary.json", "kymograph.png", "front_speeds.png",
                     "frequency.png"}     # frequency from the kymograph column at x = 0


def test_figures_a_caller_writes_itself_are_skipped(paper_cycles, tmp_path):
    ds = paper_cycles[0]
    names = {p.name for p in write_outputs(analyze(ds), ds, tmp_path, skip_figures=("kymograph",))}
    assert "kymograph.png" not in names and "front_speeds.png" in names
    assert not (tmp_path / "kymograph.png").exists()


def test_figure_functions_take_and_return_an_axes(full_dataset):
    import matplotlib.pyplot as plt
    analysis = analyze(full_dataset)
    fig, axes = plt.subplots(2, 4)
    calls = [lambda ax: figures.plot_kymograph(full_dataset, analysis, ax=ax),
             lambda ax: figures.plot_front_speeds(analysis, ax=ax),
             lambda ax: figures.plot_forces(full_dataset, analysis.events, ax=ax),
             lambda ax: figures.plot_stick_slip(full_dataset, ax=ax),
             lambda ax: figures.plot_normal_force(full_dataset, "before_first_wave", ax=ax),
             lambda ax: figures.plot_spectrum(analysis.frequency, ax=ax)]
    for ax, call in zip(axes.flat, calls):
        assert call(ax) is ax
    assert axes.flat[0].get_xlabel() == "position along the centre line $x$ (mm)"
    assert axes.flat[2].get_ylabel() == "tangential force $F_t$ (N/m)"
    assert isinstance(figures.plot_kymograph(full_dataset), matplotlib.axes.Axes)
    plt.close("all")


def test_cli_writes_next_to_the_file_and_to_dir(paper_cycles, tmp_path, capsys):
    path = tmp_path / "result.nc"
    paper_cycles[0].to_netcdf(path, engine="h5netcdf")
    assert main(["analyze", str(path)]) == 0
    assert (tmp_path / "fronts.csv").exists() and (tmp_path / "kymograph.png").exists()
    assert "forward" in capsys.readouterr().out
    assert main(["analyze", str(path)]) == 2                      # refuses to overwrite
    assert main(["analyze", str(path), "--overwrite"]) == 0
    assert main(["analyze", str(path), "-o", str(tmp_path / "elsewhere")]) == 0
    assert (tmp_path / "elsewhere" / "summary.json").exists()


def test_cli_exit_code_2_on_missing_or_bad_files(paper_cycles, tmp_path, capsys):
    assert main(["analyze", str(tmp_path / "missing.nc")]) == 2
    (tmp_path / "junk.nc").write_text("not a netCDF file")
    assert main(["analyze", str(tmp_path / "junk.nc")]) == 2
    no_contact = tmp_path / "no_contact.nc"
    paper_cycles[0].drop_vars("contact").to_netcdf(no_contact, engine="h5netcdf")
    assert main(["analyze", str(no_contact)]) == 2
    err = capsys.readouterr().err
    assert "no such file" in err and "cannot be read" in err and "no variable 'contact'" in err
