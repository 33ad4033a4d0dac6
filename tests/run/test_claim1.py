"""The paper's claim 1 (Fig. 2b) on a short demo-like run: the tracked bottom point's slip
relative to the substrate should happen while it is detached, not while in contact."""
import pytest

import detachwave as dw
from detachwave.run.demo import demo_base

QUICK = ["loading.sliding_time=2.0e-3"]


@pytest.fixture(scope="module")
def stick_slip(tmp_path_factory):
    ds = dw.simulate(dw.load_config(base=demo_base(quick=True), overrides=QUICK),
                     tmp_path_factory.mktemp("claim1") / "run", progress=False, analyze=False)
    result = dw.analyze(ds).stick_slip
    assert result is not None and result.slip_total > 1e-3        # the point does slip (> 1 mm)
    return result


def test_most_slip_of_the_bottom_point_comes_with_detachment(stick_slip):
    # measured 8-10 % in contact at the defaults (docs/regime-map.md: 0.2-95 % over the map)
    assert stick_slip.fraction_in_contact < 0.5


@pytest.mark.xfail(strict=True, reason="not reproduced: with plain Coulomb (mu_s 1.5, mu_k 1.0) the node slips at "
                   "mu_k for a few frames at the edges of each detachment; measured 8-10 % of its slip in contact, "
                   "the issue asks < 1 % (docs/regime-map.md)")
def test_no_slip_while_in_contact(stick_slip):
    assert stick_slip.fraction_in_contact < 0.01
