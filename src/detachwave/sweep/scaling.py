"""Power-law fits ``y = A x^b`` on log-log axes, with a bootstrap over runs and fronts.

The data of a fit are *groups* (one per value of x, e.g. one material), each holding *runs*
(replicates), each holding *samples* (e.g. the speeds of its forward fronts). The statistic of a
group is the mean (or median) of its pooled samples, and ``log y = log A + b log x`` is fitted by
least squares across groups. The 95 % interval of ``b`` comes from a two-stage bootstrap: in each
draw, every group's runs are resampled with replacement, then the samples within each drawn run;
the percentiles of the refitted exponents give the interval. A run with a single value and a
standard uncertainty (a frequency ``f +- u``) is resampled parametrically, ``f + u N(0, 1)``.
Pure functions of arrays; no I/O.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

STATISTICS = {"mean": np.mean, "median": np.median}


@dataclass(frozen=True)
class PowerLawFit:
    """``y = prefactor * x ** exponent`` with the exponent's interval (``level``, e.g. 0.95).

    ``method`` is 'bootstrap', 'exact' (deterministic data, no spread: the interval is the
    estimate), or 'none' (fewer than two groups: NaN).
    """

    exponent: float
    prefactor: float
    ci_low: float
    ci_high: float
    n_groups: int
    n_runs: int
    n_samples: int
    level: float = 0.95
    method: str = "bootstrap"

    def predict(self, x) -> np.ndarray:
        return self.prefactor * np.asarray(x, float) ** self.exponent

    def covers(self, value: float) -> bool:
        return bool(self.ci_low <= value <= self.ci_high)

    def as_dict(self) -> dict:
        return dict(self.__dict__)


def fit_power_law(x, y) -> tuple[float, float]:
    """Least-squares ``(exponent, prefactor)`` of ``log y`` against ``log x`` (positive, finite
    values only; NaN with fewer than two distinct x)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    good = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
    lx, ly = np.log(x[good]), np.log(y[good])
    if np.unique(lx).size < 2:
        return np.nan, np.nan
    slope, intercept = np.polyfit(lx, ly, 1)
    return float(slope), float(np.exp(intercept))


def _slopes(lx: np.ndarray, ly: np.ndarray) -> np.ndarray:
    """Least-squares slopes of the rows of ``ly`` (B, G) against ``lx`` (G,)."""
    dx = lx - lx.mean()
    return (ly - ly.mean(axis=1, keepdims=True)) @ dx / np.sum(dx * dx)


def _run_sums(values: np.ndarray, error: float, draws: int, rng) -> tuple[np.ndarray, int]:
    """Sums of ``draws`` resamples of one run's samples (B,), and the sample count."""
    if values.size == 1 and error > 0:
        return values[0] + error * rng.standard_normal(draws), 1
    picks = rng.integers(0, values.size, size=(draws, values.size))
    return values[picks].sum(axis=1), values.size


def _group_draws(runs: Sequence[np.ndarray], errors: Sequence[float], draws: int, rng,
                 statistic: str) -> np.ndarray:
    """Bootstrap replicates (B,) of one group's statistic: runs, then samples within runs."""
    chosen = rng.integers(0, len(runs), size=(draws, len(runs)))
    if statistic == "median":
        out = np.empty(draws)
        for b in range(draws):
            pooled = [runs[j][rng.integers(0, runs[j].size, runs[j].size)] for j in chosen[b]]
            out[b] = np.median(np.concatenate(pooled))
        return out
    total, count = np.zeros(draws), np.zeros(draws)
    for j, values in enumerate(runs):
        times = np.sum(chosen == j, axis=1)           # how often run j was drawn, per draw
        for k in range(1, int(times.max(initial=0)) + 1):
            rows = times >= k
            sums, n = _run_sums(values, errors[j], int(rows.sum()), rng)
            total[rows] += sums
            count[rows] += n
    return total / count


def _clean(groups) -> tuple[np.ndarray, list, list]:
    xs, runs, errors = [], [], []
    for x, group_runs, *rest in groups:
        errs = list(rest[0]) if rest else [0.0] * len(group_runs)
        kept = [(np.asarray(r, float)[np.isfinite(r)], e) for r, e in zip(group_runs, errs)]
        kept = [(r, e if np.isfinite(e) else 0.0) for r, e in kept if r.size and np.all(r > 0)]
        if np.isfinite(x) and x > 0 and kept:
            xs.append(float(x))
            runs.append([r for r, _ in kept])
            errors.append([e for _, e in kept])
    return np.array(xs), runs, errors


def bootstrap_power_law(groups, *, n_boot: int = 2000, level: float = 0.95, seed: int = 0,
                        statistic: str = "mean") -> PowerLawFit:
    """Fit ``y = A x^b`` to grouped samples and bootstrap the exponent's interval.

    Parameters
    ----------
    groups : iterable of (x, runs) or (x, runs, errors)
        ``x`` > 0 the group's abscissa; ``runs`` a list of 1-D arrays of positive samples (one
        array per run); ``errors`` optional standard uncertainties, one per run, used when a run
        holds a single value. Non-finite or non-positive samples and empty runs are dropped.
    n_boot : int
        Bootstrap draws. level : float, the interval's coverage. seed : int, for the generator.
    statistic : {'mean', 'median'}
        The statistic of a group's pooled samples.
    """
    xs, runs, errors = _clean(groups)
    n_runs, n_samples = sum(len(r) for r in runs), sum(v.size for r in runs for v in r)
    stat = STATISTICS[statistic]
    y = np.array([stat(np.concatenate(r)) for r in runs])
    if np.unique(xs).size < 2:
        return PowerLawFit(np.nan, np.nan, np.nan, np.nan, len(xs), n_runs, n_samples, level, "none")
    exponent, prefactor = fit_power_law(xs, y)
    spread = any(v.size > 1 and np.ptp(v) > 0 for r in runs for v in r) or \
        any(e > 0 for errs in errors for e in errs) or any(len(r) > 1 for r in runs)
    if not spread:
        return PowerLawFit(exponent, prefactor, exponent, exponent, len(xs), n_runs, n_samples,
                           level, "exact")
    rng = np.random.default_rng(seed)
    draws = np.column_stack([_group_draws(r, e, n_boot, rng, statistic) for r, e in zip(runs, errors)])
    slopes = _slopes(np.log(xs), np.log(np.clip(draws, 1e-300, None)))
    low, high = np.percentile(slopes, [50 * (1 - level), 50 * (1 + level)])
    return PowerLawFit(exponent, prefactor, float(low), float(high), len(xs), n_runs, n_samples,
                       level, "bootstrap")


def groups_from_table(table, x: str, y: str, run: str = "point", error: str | None = None):
    """Groups for :func:`bootstrap_power_law` from a long table (pandas DataFrame): one row per
    sample with columns ``x``, ``y``, ``run`` (and ``error``, one value per run)."""
    groups = []
    data = table[np.isfinite(table[x].astype(float))]
    for xv, rows in data.groupby(x, sort=True):
        by_run = list(rows.groupby(run, sort=True))
        runs = [r[y].to_numpy(float) for _, r in by_run]
        errs = [float(r[error].iloc[0]) if error else 0.0 for _, r in by_run]
        groups.append((float(xv), runs, errs))
    return groups
