"""examples/01_quickstart.py runs (smoke path: the quick demo case) and finds forward fronts."""
import os
import runpy
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "01_quickstart.py"


def test_quickstart_example_runs(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("SMOKE", "1")
    monkeypatch.setenv("OUT", str(tmp_path))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    runpy.run_path(str(EXAMPLE), run_name="__main__")
    out = capsys.readouterr().out
    assert "forward fronts" in out
    assert int(out.split(" forward fronts")[0].split()[-1]) > 0      # the quick demo has waves
    assert (tmp_path / "quickstart.png").stat().st_size > 0 and (tmp_path / "fronts.csv").exists()
