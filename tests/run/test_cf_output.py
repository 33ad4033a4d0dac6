"""result.nc and the video's kymograph.nc as CF netCDF files that other tools open without help:
read back with the netCDF4 library (an independent reader) and with xarray, units checked by
UDUNITS (cf_units), the frames appended in chunks (and across a resume) equal to what was
written, the fields compressed, open_result lazy."""
import os

import numpy as np
import pytest

import detachwave as dw
from detachwave import contract as C
from detachwave.run.recorder import Recorder

netCDF4 = pytest.importorskip("netCDF4")

SMALL_2D = ["geometry.element_size_contact=4e-4", "loading.indentation_time=4e-4", "loading.hold_time=2e-4",
            "loading.sliding_time=3e-4", "output.frame_interval=2e-6"]
SMALL_3D = ["geometry.element_size_contact=6e-4", "geometry.element_size_far=2e-3",
            "loading.indentation_time=4e-4", "loading.hold_time=2e-4", "loading.sliding_time=3e-4",
            "output.frame_interval=4e-6", "output.contact_map_interval=5e-5"]


@pytest.fixture(scope="module")
def run2d(tmp_path_factory):
    out = tmp_path_factory.mktemp("cf") / "r2"
    dw.simulate(dw.load_config(overrides=SMALL_2D), out, progress=False, analyze=False)
    return out / "result.nc"


@pytest.fixture(scope="module")
def run3d(tmp_path_factory):
    from detachwave.run.demo import demo_base_3d
    out = tmp_path_factory.mktemp("cf") / "r3"
    dw.simulate(dw.load_config(base=demo_base_3d(True), overrides=SMALL_3D), out, progress=False, analyze=False)
    return out / "result.nc"


def _check_cf_file(path, expected: dict, dim: int):
    """The CF rules this project follows, read with the netCDF4 library."""
    cf_units = pytest.importorskip("cf_units")
    with netCDF4.Dataset(path) as nc:
        assert nc.data_model == "NETCDF4"
        assert nc.Conventions == C.CONVENTIONS
        for name in ("title", "history", "source", "references"):
            assert isinstance(nc.getncattr(name), str) and nc.getncattr(name), name
        assert "detachwave" in nc.history.splitlines()[0]
        assert set(nc.variables) == set(expected)
        for name, var in nc.variables.items():
            spec = expected[name]
            assert var.dimensions == spec.dims, name
            assert var.long_name == spec.long_name, name
            if spec.units is None:                                 # the string labels
                assert "units" not in var.ncattrs(), name
                continue
            assert var.units == spec.units_for(dim), name
            unit = cf_units.Unit(var.units)                        # UDUNITS parses it
            assert not unit.is_unknown(), name
            if "flag_values" in var.ncattrs():
                assert var.flag_values.dtype == var.dtype, name
                assert len(var.flag_meanings.split()) == np.size(var.flag_values), name
        # dimensional sanity of the CF strings: forces and energies per unit depth in 2D
        force = cf_units.Unit(nc["normal_force"].units)
        assert force.is_convertible(cf_units.Unit("kg s-2" if dim == 2 else "kg m s-2"))
        assert cf_units.Unit(nc["ALLWK"].units).is_convertible(cf_units.Unit("N" if dim == 2 else "N m"))
        assert cf_units.Unit(nc["rayleigh_wave_speed"].units).is_convertible(cf_units.Unit("km h-1"))
        # tracked_status is a status code
        ts = nc["tracked_status"]
        assert list(ts.flag_values) == [0, 1, 2] and ts.flag_meanings == "open stick slip"
        assert set(np.unique(ts[:])) <= {0.0, 1.0, 2.0}
        # the (time, x) fields are compressed with zlib 4
        for name in ("contact", "gap"):
            filters = nc[name].filters()
            assert filters["zlib"] and filters["complevel"] == C.COMPLEVEL and filters["shuffle"], name
        # the parameters: 0-d variables equal to the global attributes of the same name
        for name in C.PARAMETER_NAMES:
            if name in nc.variables:
                assert nc[name].ndim == 0
                np.testing.assert_equal(float(nc[name][...]), float(nc.getncattr(name)), err_msg=name)


def test_2d_result_is_cf_and_readable_by_netcdf4(run2d):
    _check_cf_file(run2d, C.expected_variables(2), dim=2)
    with netCDF4.Dataset(run2d) as nc:
        assert nc["normal_force"].units == "N m-1" and nc["ALLKE"].units == "J m-1"
        assert nc["dimension"][...] == 2
        nc_contact = np.asarray(nc["contact"][:])
        nc_time = np.asarray(nc["time"][:])
    with dw.open_result(run2d) as ds:                # the same numbers through xarray / h5netcdf
        np.testing.assert_array_equal(ds.contact.values, nc_contact)
        np.testing.assert_array_equal(ds.time.values, nc_time)
        assert ds.attrs["sliding_velocity"] == float(ds["sliding_velocity"]) == 3.0


def test_3d_result_is_cf_and_readable_by_netcdf4(run3d):
    _check_cf_file(run3d, C.expected_variables(3, maps=True), dim=3)
    with netCDF4.Dataset(run3d) as nc:
        assert nc["normal_force"].units == "N" and nc["ALLKE"].units == "J"
        assert nc["contact_area"].units == "m2" and nc["contact_map"].filters()["zlib"]
        assert nc["dimension"][...] == 3


def test_fields_are_compressed(run2d):
    """The (time, x) fields of the run take less than half their raw size on disk."""
    with dw.open_result(run2d) as ds:
        raw = ds.contact.nbytes + ds.gap.nbytes
        total = ds.nbytes
    assert os.path.getsize(run2d) < 0.5 * raw < 0.5 * total


def test_open_result_is_lazy_and_still_analyses(run2d):
    ds = dw.open_result(run2d)
    try:
        assert not ds.contact.variable._in_memory and not ds.gap.variable._in_memory
        lazy = dw.analyze(ds)
        assert not ds.gap.variable._in_memory                # the analysis did not need the gap
        with dw.open_result(run2d) as other:
            loaded = dw.analyze(other.load())
        assert lazy.fronts.equals(loaded.fronts)
        assert lazy.summary() == loaded.summary()
    finally:
        ds.close()


def _truth(n, nx, seed=0):
    rng = np.random.default_rng(seed)
    names = [v.name for v in C.TIME_SERIES if v.when == "always"]
    scalars = [{k: float(rng.normal()) for k in names} for _ in range(n)]
    contact = rng.uniform(0, 1, (n, nx)).astype(np.float32)
    gap = rng.normal(0, 1e-4, (n, nx)).astype(np.float32)
    return names, scalars, contact, gap


def test_appends_across_chunks_flushes_and_resume_read_back_exactly(tmp_path):
    """Frames appended 7 at a time into chunks of 65536 // 301 = 217 frames, the file synced
    (closed and reopened) and then reopened as a resume does: netCDF4 reads back every value."""
    nx, n1, n2 = 301, 260, 190
    names, scalars, contact, gap = _truth(n1 + n2, nx)
    x = np.linspace(-0.01, 0.01, nx)
    path = tmp_path / "result.nc"
    rec = Recorder(path, x, {"sliding_velocity": 3.0, "n_elements": 10, "element": "test"}, flush_frames=7)
    for i in range(n1):
        rec.append(1e-6 * i, scalars[i], contact[i], gap[i])
        if i == 100:
            rec.sync()
    rec.close()
    rec = Recorder(path, x, {}, flush_frames=7, resume_frames=n1)
    for i in range(n1, n1 + n2):
        rec.append(1e-6 * i, scalars[i], contact[i], gap[i])
    rec.set_attrs(n_steps=1234, termination="completed")
    rec.close()
    with netCDF4.Dataset(path) as nc:
        assert len(nc.dimensions["time"]) == n1 + n2
        assert nc["contact"].chunking() == [65536 // nx, nx]
        np.testing.assert_array_equal(nc["contact"][:], contact)
        np.testing.assert_array_equal(nc["gap"][:], gap)
        np.testing.assert_array_equal(nc["time"][:], 1e-6 * np.arange(n1 + n2))
        for k in names:
            np.testing.assert_array_equal(nc[k][:], [s[k] for s in scalars], err_msg=k)
        assert int(nc["n_steps"][...]) == 1234 and nc["n_steps"].units == "1"
        assert float(nc["sliding_velocity"][...]) == 3.0 and nc["sliding_velocity"].units == "m s-1"
        lines = nc.history.splitlines()
        assert len(lines) == 2 and " created by detachwave " in lines[0] and " resumed by " in lines[1]


def test_load_control_parameters_get_3d_units(tmp_path):
    rec = Recorder(tmp_path / "r.nc", np.linspace(0, 1e-3, 5), {"dimension": 3}, dim=3)
    rec.set_attrs(normal_force_target=5.0, normal_force_reached=4.99, load_control_tries=3,
                  indentation_depth_found=1e-3)
    rec.close()
    with netCDF4.Dataset(tmp_path / "r.nc") as nc:
        assert nc["normal_force_target"].units == "N" and float(nc["normal_force_reached"][...]) == 4.99
        assert nc["indentation_depth_found"].units == "m" and int(nc["load_control_tries"][...]) == 3
        assert nc.normal_force_target == 5.0                  # still a global attribute too


def test_self_contact_events_become_variables(tmp_path):
    """The onsets' arrays (global attributes) are also 1-D variables along self_contact_event,
    empty when there was none."""
    for n, path in ((0, tmp_path / "none.nc"), (2, tmp_path / "two.nc")):
        rec = Recorder(path, np.linspace(0, 1e-3, 5), {}, dim=2)
        t, x = 1e-4 * np.arange(1, n + 1), -1e-3 * np.arange(1, n + 1)
        rec.set_attrs(self_contact_events=n, self_contact_event_time=t, self_contact_event_x=x,
                      self_contact_event_y=np.zeros(n))
        rec.close()
        with netCDF4.Dataset(path) as nc:
            assert len(nc.dimensions["self_contact_event"]) == n
            np.testing.assert_array_equal(nc["self_contact_event_time"][:], t)
            np.testing.assert_array_equal(nc["self_contact_event_x"][:], x)
            assert nc["self_contact_event_x"].units == "m" and nc["self_contact_event_time"].units == "s"
            assert int(nc["self_contact_events"][...]) == n


def test_video_kymograph_gets_the_same_cf_attributes(tmp_path):
    """The video path writes kymograph.nc through the contract's helper: CF attributes, wave
    speeds as 0-d variables, compressed contact."""
    from detachwave.video import synthetic as sy
    from detachwave.video.output import write_run
    from detachwave.video.pipeline import process_video
    camera = sy.Camera(frame_shape=(48, 200), pixel_size=2e-4, frame_rate=100_000.0, seed=0)
    history = sy.ContactHistory(patch_radius=6e-3, sample_velocity=3.0, start=(0.010, 24 * 2e-4), fronts=())
    path = sy.render_video(tmp_path / "v.cine", history, camera, 40, "cine-p10")
    result = process_video(path, pixel_size="0.2mm", material=dict(youngs_modulus=1.1e6, density=1150.0))
    out = tmp_path / "run"
    out.mkdir()
    write_run(result, out)
    cf_units = pytest.importorskip("cf_units")
    for name, frame in (("kymograph.nc", "sample"), ("kymograph_lab.nc", "lab")):
        with netCDF4.Dataset(out / name) as nc:
            assert nc.Conventions == C.CONVENTIONS and nc.frame == frame and "TIR video" in nc.title
            assert nc.source == "video" and "detachwave" in nc.history
            assert nc["contact_area"].units == "m2" and nc["contact"].units == "1"
            assert nc["x"].units == "m" and nc["time"].units == "s"
            assert nc["contact"].filters()["zlib"] and nc["contact"].filters()["complevel"] == C.COMPLEVEL
            for var in nc.variables.values():
                assert var.long_name and not cf_units.Unit(var.units).is_unknown()
            assert nc["rayleigh_wave_speed"].units == "m s-1"
            assert float(nc["rayleigh_wave_speed"][...]) == pytest.approx(17.1, rel=0.01)
            assert float(nc["sliding_velocity"][...]) == float(nc.sliding_velocity)
    # and the analysis reads it back as before
    ds = dw.open_result(out / "kymograph.nc")
    try:
        np.testing.assert_allclose(ds.contact.values, result.kymograph.contact.values)
    finally:
        ds.close()
