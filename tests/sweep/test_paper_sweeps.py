"""The reduced paper sweeps end to end (slow: ~30 s of runs on 2 cores)."""
from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from detachwave.plot.report import write_report
from detachwave.sweep.dask_runner import run_sweep
from detachwave.sweep.plan import load_spec


@pytest.mark.slow
@pytest.mark.parametrize("name, quantity", [("paper_E_sweep_ci.toml", "5a"),
                                            ("paper_density_sweep_ci.toml", "5b")])
def test_ci_sweep_and_report(tmp_path, name, quantity):
    outcome = run_sweep(load_spec(name), tmp_path, progress=False)
    assert outcome.failed == 0 and outcome.done == outcome.total == 3
    table = pd.read_csv(tmp_path / "sweep.csv")
    assert (table["n_forward"] > 0).all()
    write_report(tmp_path)
    claims = {c["claim"]: c for c in json.loads((tmp_path / "report" / "claims.json").read_text())}
    assert claims[quantity]["verdict"] != "not tested"
    exponent = float(claims[quantity]["evidence"].split("b = ")[1].split()[0])
    assert np.sign(exponent) == (1 if quantity == "5a" else -1) and 0.2 < abs(exponent) < 0.8
