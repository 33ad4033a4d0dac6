"""docs/results-contract.md cannot drift from the code: the committed page is the generated one,
and a real run's result.nc, fronts.csv and summary.json, and the config defaults and schema, have
exactly what the page lists (read from the page's own tables, not from the contract module)."""
import json
import re
from pathlib import Path

import pytest

import detachwave as dw
from detachwave import contract as C

PAGE = Path(__file__).resolve().parents[1] / "docs" / "results-contract.md"
SMALL_2D = ["geometry.element_size_contact=4e-4", "loading.indentation_time=4e-4", "loading.hold_time=2e-4",
            "loading.sliding_time=3e-4", "output.frame_interval=2e-6"]
SMALL_3D = ["geometry.element_size_contact=6e-4", "geometry.element_size_far=2e-3",
            "loading.indentation_time=4e-4", "loading.hold_time=2e-4", "loading.sliding_time=3e-4",
            "output.frame_interval=4e-6", "output.contact_map_interval=5e-5"]
ROW = re.compile(r"^\| `([^`]+)` \| (.*) \|$")


def _section(text: str, title: str) -> str:
    """The text of the '## title' section (up to the next '## ')."""
    start = text.index(f"\n## {title}\n")
    end = text.find("\n## ", start + 1)
    return text[start:end if end > 0 else None]


def _rows(text: str) -> dict[str, list[str]]:
    out = {}
    for line in text.splitlines():
        m = ROW.match(line)
        if m:
            assert m.group(1) not in out, f"{m.group(1)} documented twice"
            out[m.group(1)] = [c.strip() for c in m.group(2).split(" | ")]
    return out


def _units(cell: str) -> tuple:
    """'`N m-1` (2D), `N` (3D)' -> ('N m-1', 'N'); '`m`' -> ('m', 'm'); '(string)' -> (None, None)."""
    found = re.findall(r"`([^`]*)`", cell)
    if not found:
        return None, None
    return (found[0], found[-1])


@pytest.fixture(scope="module")
def page() -> str:
    return PAGE.read_text()


def _subsections(section: str) -> dict[str, str]:
    """{'### title': text} of a section."""
    parts = re.split(r"\n### (.+)\n", section)
    return dict(zip(parts[1::2], parts[2::2]))


VARIABLE_TABLES = ("Coordinates", "Time series", "Kymograph fields", "Normal nodal force snapshots",
                   "Contact maps (3D)", "Self-contact events", "Parameters (0-d variables)")


@pytest.fixture(scope="module")
def documented(page):
    """{variable: (dims, 2D units, 3D units, where present)} from the result.nc tables of the page."""
    sub = _subsections(_section(page, "result.nc"))
    assert set(VARIABLE_TABLES) | {"Dimensions", "Other global attributes"} == set(sub)
    out = {}
    for title in VARIABLE_TABLES:
        for name, cells in _rows(sub[title]).items():
            assert name not in out, f"{name} documented twice"
            d = () if cells[0] == "0-d" else tuple(s.strip() for s in cells[0].strip("()").split(","))
            out[name] = (d, *_units(cells[1]), cells[3])
    dims = _rows(sub["Dimensions"])
    for name, (d, *_rest) in out.items():          # every variable's dims are documented dims
        assert set(d) <= set(dims), name
    return out


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    from detachwave.run.demo import demo_base_3d
    base = tmp_path_factory.mktemp("contract")
    dw.simulate(dw.load_config(overrides=SMALL_2D), base / "r2", progress=False, analyze=True)
    dw.simulate(dw.load_config(base=demo_base_3d(True), overrides=SMALL_3D), base / "r3", progress=False,
                analyze=True)
    return base / "r2", base / "r3"


def test_committed_page_is_the_generated_one(page):
    assert page == C.render(), ("docs/results-contract.md is stale: regenerate it with "
                                "`python -m detachwave.contract > docs/results-contract.md`")


@pytest.mark.parametrize("dim", [2, 3])
def test_result_nc_has_exactly_the_documented_variables_and_units(documented, runs, dim):
    present = {"2D and 3D"} | ({"3D only", "3D with output.contact_map_interval > 0"} if dim == 3 else set())
    wanted = {n: v for n, v in documented.items() if v[3] in present}
    with dw.open_result(runs[dim - 2]) as ds:
        assert set(ds.variables) == set(wanted)
        for name, (dims, u2, u3, _) in wanted.items():
            assert ds[name].dims == dims, name
            assert ds[name].attrs.get("units") == (u2 if dim == 2 else u3), name
            assert ds[name].attrs.get("long_name"), name


def test_result_nc_global_attributes_are_the_documented_ones(page, runs):
    sub = _subsections(_section(page, "result.nc"))
    also_attributes = {**_rows(sub["Parameters (0-d variables)"]), **_rows(sub["Self-contact events"])}
    others = _rows(sub["Other global attributes"])
    for dim, run in zip((2, 3), runs):
        present = {"2D and 3D"} | ({"3D only"} if dim == 3 else set())
        wanted = {n for n, cells in {**also_attributes, **others}.items() if present & set(cells)}
        with dw.open_result(run) as ds:
            assert set(ds.attrs) == wanted


def test_fronts_csv_columns_are_the_documented_ones(page, runs):
    columns = list(_rows(_section(page, "fronts.csv")))
    from detachwave.analysis import FRONT_COLUMNS
    from detachwave.video.output import FRONT_COLUMNS as VIDEO_COLUMNS
    assert columns == list(FRONT_COLUMNS) == list(VIDEO_COLUMNS)
    for run in runs:
        header = (run / "fronts.csv").read_text().splitlines()[0].split(",")
        assert header == columns


def test_summary_json_keys_are_the_documented_ones(page, runs):
    keys = list(_rows(_section(page, "summary.json")))
    for run in runs:
        summary = json.loads((run / "summary.json").read_text())
        assert list(summary) == keys


def test_config_keys_are_the_documented_ones(page):
    from detachwave.config.load import default_dict
    from detachwave.config.schema import Config
    rows = _rows(_section(page, "Config keys"))
    defaults = {f"{s}.{k}": v for s, table in default_dict().items() for k, v in table.items()}
    unset = [k for k, cells in rows.items() if cells[0] == "(unset)"]
    assert [k for k in rows if k not in unset] == list(defaults)
    schema = {f"{s}.{k}" for s, field in Config.model_fields.items()
              for k in field.annotation.model_fields}
    assert set(rows) == schema
    for key in unset:                              # keys the defaults leave unset: None in the schema
        section, name = key.split(".")
        assert Config.model_fields[section].annotation.model_fields[name].default is None, key
    for key, cells in rows.items():               # the documented default is the file's value
        if key in unset:
            continue
        shown = cells[0].strip("`")
        value = defaults[key]
        expected = (str(value).lower() if isinstance(value, bool) else
                    f'"{value}"' if isinstance(value, str) else repr(value))
        assert shown == expected, key
