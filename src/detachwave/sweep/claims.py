"""The paper's claims 1-7 (docs/paper.md) checked against a collected sweep.

Each check reads the sweep table (and the fits of :mod:`detachwave.sweep.study`) and returns a
:class:`Claim` whose verdict is computed from the numbers: 'reproduced', 'not reproduced', or
'not tested' (no data for it in this sweep). The thresholds are the constants below; the evidence
string always quotes the measured numbers next to them.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from detachwave.sweep.study import SliceFits, best_slice

# claim 6: the paper's frequency is that of fronts crossing the scratch line; the contact-drop
# events at the scratch point also count element-scale micro-separations in simulations
FREQUENCY = "front_frequency"
SLIP_IN_CONTACT_MAX = 0.01      # claim 1: slip while in contact / all slip of the tracked point (issue 3: < 1 %)
MIN_SLIP_OF_TRAVEL = 0.01       # claim 1: runs whose point slipped less (/ V T) cannot test it
STICK_SPEED_TOLERANCE = 0.5     # claim 2: |stick front speed / V - 1| at most this
REBOUND_MAX_TO_MEAN = 1.5       # claim 2: a rebound front's max/mean speed ("nearly constant")
FRACTION_INSIDE_MIN = 0.8       # claim 4: share of forward fronts with c_R <= v <= c_p
EXPONENT_TOLERANCE = 0.05       # claims 5, 6: |fitted exponent - 0.5| (or + 0.5 for rho)
AUDIBLE = (20.0, 20.0e3)        # claim 6: Hz
AUDIBLE_AT_MODULUS = 10.0e6     # claim 6: Pa, "~10 MPa"
SYMMETRIC_MAX = 0.05            # claim 7: asymmetry after indentation
BIASED_MIN = 0.10               # claim 7: asymmetry just before the first wave
VERDICTS = ("reproduced", "not reproduced", "not tested")


@dataclass(frozen=True)
class Claim:
    """One row of the claims table."""

    claim: str
    statement: str
    verdict: str
    evidence: str


def _done(table: pd.DataFrame) -> pd.DataFrame:
    return table[table["status"] == "done"]


def _verdict(ok: bool | None) -> str:
    return "not tested" if ok is None else ("reproduced" if ok else "not reproduced")


def _runs(mask: pd.Series, tested: pd.Series) -> str:
    return f"{int((mask & tested).sum())} of {int(tested.sum())} runs"


def claim_1(table: pd.DataFrame) -> Claim:
    s = "the bottom point never slips while in contact (Fig. 2b)"
    d = _done(table)
    travel = (d["loading.sliding_velocity"].astype(float).abs() * d["loading.sliding_time"].astype(float))
    moved = d["slip_total"].astype(float) >= MIN_SLIP_OF_TRAVEL * travel
    v = d.loc[moved, "slip_fraction_in_contact"].astype(float).dropna()
    if v.empty:
        return Claim("1", s, "not tested", "no run in which the tracked point moved against the "
                     f"substrate by >= {MIN_SLIP_OF_TRAVEL:.0%} of the substrate's travel")
    return Claim("1", s, _verdict(bool(v.max() <= SLIP_IN_CONTACT_MAX)),
                 f"slip while in contact / all slip of the tracked point: max {v.max():.1%} "
                 f"(median {v.median():.1%}) over {v.size} runs; limit {SLIP_IN_CONTACT_MAX:.0%}")


def claim_2_parts(d: pd.DataFrame) -> dict[str, pd.Series]:
    f = lambda c: d[c].astype(float)  # noqa: E731
    return {
        "all three kinds": (f("n_stick") > 0) & (f("n_forward") > 0) & (f("n_rebound") > 0),
        "stick front at ~V": (f("stick_speed_median") / f("loading.sliding_velocity").abs() - 1).abs()
        <= STICK_SPEED_TOLERANCE,
        "forward starts below c_R, exits above": (f("forward_start_speed_median") < f("rayleigh_wave_speed"))
        & (f("forward_exit_speed_median") > f("rayleigh_wave_speed")),
        "rebound faster than forward": f("rebound_speed_median") > f("forward_speed_median"),
        "rebound nearly constant": f("rebound_max_to_mean_median") <= REBOUND_MAX_TO_MEAN,
    }


def claim_2(table: pd.DataFrame) -> Claim:
    s = "three front signatures: stick line at ~V, forward front accelerating through c_R, faster rebound"
    d = _done(table)
    tested = d["n_fronts"].astype(float) > 0 if len(d) else pd.Series(dtype=bool)
    if not tested.any():
        return Claim("2", s, "not tested", "no fronts detected")
    parts = claim_2_parts(d)
    ok = all(bool((m | ~tested).all()) for m in parts.values())
    medians = (f"median forward speed {d['forward_speed_median'].median():.3g} m/s, "
               f"rebound {d['rebound_speed_median'].median():.3g} m/s")
    return Claim("2", s, _verdict(ok), "; ".join(f"{k}: {_runs(m, tested)}" for k, m in parts.items())
                 + f" ({medians})")


def claim_3(table: pd.DataFrame) -> Claim:
    s = "tangential force: build-up, plateau A-B, drop while fronts run, equilibrium C-D (Fig. 3c)"
    d = _done(table)
    a, b, c = (d[f"event_{k}"].astype(float) for k in "ABC")
    tested = a.notna()
    if not tested.any():
        return Claim("3", s, "not tested", "no force events (no forward front or force data)")
    order = (a < b) & (b < c)
    drop = d["event_plateau_force"].astype(float) > d["event_equilibrium_force"].astype(float)
    ok = bool((order & drop)[tested].all())
    return Claim("3", s, _verdict(ok), f"A < B < C in {_runs(order, tested)}; plateau force above "
                 f"the equilibrium force in {_runs(drop, tested)}; D found in "
                 f"{int(d['event_D'].notna().sum())} runs")


def claim_4(table: pd.DataFrame, fronts: pd.DataFrame) -> Claim:
    s = "forward front speeds lie between c_R and c_p for all materials (Fig. 4a)"
    d = _done(table)
    d = d[d["n_forward"].astype(float) > 0]
    if d.empty:
        return Claim("4", s, "not tested", "no forward fronts")
    v, c_r, c_p = (d[c].astype(float) for c in ("forward_speed_median", "rayleigh_wave_speed",
                                                "longitudinal_wave_speed"))
    inside = (v >= c_r) & (v <= c_p)
    fw = fronts[(fronts["kind"] == "forward") & fronts["point"].isin(d["point"])]
    fw = fw.merge(d[["point", "rayleigh_wave_speed", "longitudinal_wave_speed"]], on="point")
    each = (fw["speed_mean"] >= fw["rayleigh_wave_speed"]) & (fw["speed_mean"] <= fw["longitudinal_wave_speed"])
    share = float(each.mean()) if len(fw) else np.nan
    ok = bool(inside.all()) and share >= FRACTION_INSIDE_MIN
    ratio = v / c_r
    return Claim("4", s, _verdict(ok), f"median forward speed inside [c_R, c_p] in {int(inside.sum())} "
                 f"of {len(d)} runs (v/c_R from {ratio.min():.2f} to {ratio.max():.2f}); "
                 f"{share:.0%} of {len(fw)} forward fronts inside (needed {FRACTION_INSIDE_MIN:.0%})")


def _fit_text(fit) -> str:
    return (f"b = {fit.exponent:.3f} [{fit.ci_low:.3f}, {fit.ci_high:.3f}] "
            f"({fit.level:.0%} {fit.method}, {fit.n_groups} values, {fit.n_samples} samples)")


def _exponent_claim(number: str, s: str, result: SliceFits | None, quantity: str,
                    target: float) -> Claim:
    fit = result.fits.get(quantity) if result else None
    if fit is None or not np.isfinite(fit.exponent):
        return Claim(number, s, "not tested", "the axis does not vary in this sweep, or too few "
                     "values with data")
    ok = abs(fit.exponent - target) <= EXPONENT_TOLERANCE
    ref = result.fits.get("c_R")
    extra = f"; c_R: b = {ref.exponent:.3f}" if ref is not None and np.isfinite(ref.exponent) else ""
    return Claim(number, s, _verdict(ok), f"{_fit_text(fit)}; target {target:+.2f} "
                 f"+- {EXPONENT_TOLERANCE}{extra}")


def claim_6b(table: pd.DataFrame, result: SliceFits | None) -> Claim:
    s = "the frequency lies in the audible range at ~1 m/s and ~10 MPa"
    fit = result.fits.get(FREQUENCY) if result else None
    d = _done(table)
    if fit is not None and np.isfinite(fit.exponent):
        f10, how = float(fit.predict(AUDIBLE_AT_MODULUS)), "fitted power law at E = 10 MPa"
    else:
        near = d[(d["material.youngs_modulus"].between(5e6, 20e6)) & d[FREQUENCY].notna()]
        if near.empty:
            return Claim("6b", s, "not tested", "no frequency near E = 10 MPa")
        f10, how = float(near[FREQUENCY].median()), "median of the runs with 5 <= E <= 20 MPa"
    speeds = ", ".join(f"{v:g}" for v in sorted(d["loading.sliding_velocity"].unique()))
    ok = AUDIBLE[0] <= f10 <= AUDIBLE[1]
    return Claim("6b", s, _verdict(ok), f"f = {f10:.4g} Hz ({how}; sliding at V = {speeds} m/s, "
                 f"not 1 m/s); audible range {AUDIBLE[0]:g}-{AUDIBLE[1]:g} Hz")


def claim_7(table: pd.DataFrame) -> Claim:
    s = "normal nodal force symmetric after indentation, biased with a spike before the first wave (Fig. A1)"
    d = _done(table)
    before, after = d["nf_asymmetry_before_wave"].astype(float), d["nf_asymmetry_indentation"].astype(float)
    tested = before.notna() & after.notna()
    if not tested.any():
        return Claim("7", s, "not tested", "no nodal-force snapshots before a first wave")
    sym, biased = after <= SYMMETRIC_MAX, before >= BIASED_MIN
    ok = bool((sym & biased)[tested].all())
    peak = d.loc[tested, "nf_peak_to_mean_before_wave"].astype(float)
    return Claim("7", s, _verdict(ok), f"asymmetry after indentation max {after[tested].max():.3f} "
                 f"(limit {SYMMETRIC_MAX}), before the first wave min {before[tested].min():.3f} "
                 f"(needed >= {BIASED_MIN}); symmetric in {_runs(sym, tested)}, biased in "
                 f"{_runs(biased, tested)}; peak/mean before the wave {peak.median():.2f}")


def check_claims(table: pd.DataFrame, fronts: pd.DataFrame, fits: list[SliceFits]) -> list[Claim]:
    """Claims 1-7 (5 and 6 split in parts) for a collected sweep."""
    by_e, by_rho = best_slice(fits, "material.youngs_modulus"), best_slice(fits, "material.density")
    return [claim_1(table), claim_2(table), claim_3(table), claim_4(table, fronts),
            _exponent_claim("5a", "front speed scales as E^0.5", by_e, "forward_speed", 0.5),
            _exponent_claim("5b", "front speed scales as rho^-0.5 (paper: -0.53)", by_rho,
                            "forward_speed", -0.5),
            _exponent_claim("6a", "frequency scales as E^0.5", by_e, FREQUENCY, 0.5),
            claim_6b(table, by_e), claim_7(table)]


def claims_table(claims: list[Claim]) -> pd.DataFrame:
    return pd.DataFrame([c.__dict__ for c in claims])
