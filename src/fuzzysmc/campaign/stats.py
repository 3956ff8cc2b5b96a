"""The statistics of a campaign report: success rates with Wilson intervals, paired win rates
and paired differences with bootstrap intervals, binned maps over two factors.

All of them take plain numpy columns (``{column: array}`` as
:func:`fuzzysmc.campaign.store.columns_as_numpy` gives them), so they are tested on synthetic
tables with known answers.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["PairedComparison", "Success", "binned_map", "paired_comparison", "success_rates",
           "wilson_interval"]


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a success rate (scipy.stats.binomtest), as fractions; NaN for
    ``n = 0``."""
    from scipy.stats import binomtest

    if n == 0:
        return math.nan, math.nan
    ci = binomtest(int(successes), int(n)).proportion_ci(confidence_level=confidence,
                                                          method="wilson")
    return float(ci.low), float(ci.high)


@dataclass(frozen=True)
class Success:
    """Success rate of one controller: flights, settled, diverged, invalid, Wilson interval."""

    controller: str
    flights: int
    settled: int
    diverged: int
    invalid: int
    low: float
    high: float

    @property
    def rate(self) -> float:
        return self.settled / self.flights if self.flights else math.nan


def success_rates(cols: Mapping[str, np.ndarray], controllers: Sequence[str]) -> list[Success]:
    """Per controller: how many flights settled (95 % Wilson interval), diverged (status
    ``diverged: ...``) and could not be built (``invalid: ...``)."""
    out = []
    ctrl = cols["controller"]
    status = cols["status"]
    for name in controllers:
        sel = ctrl == name
        n = int(sel.sum())
        k = int(np.count_nonzero(cols["settled"][sel]))
        st = status[sel]
        div = sum(1 for s in st if str(s).startswith("diverged"))
        inv = sum(1 for s in st if str(s).startswith("invalid"))
        lo, hi = wilson_interval(k, n)
        out.append(Success(name, n, k, div, inv, lo, hi))
    return out


@dataclass(frozen=True)
class PairedComparison:
    """One metric of controller ``a`` against ``b`` over the cases both flew.

    ``win_rate`` is the share of cases where ``a`` has the strictly lower value (NaN -- never
    settled, never recovered, a failed flight -- counts as worse than any number; two NaN are
    a tie); ``median_difference`` is the median of ``a - b`` over the cases where both are
    numbers. Intervals are 95 % bootstrap percentile intervals over the cases."""

    metric: str
    a: str
    b: str
    cases: int
    wins: int
    ties: int
    win_low: float
    win_high: float
    finite_pairs: int
    median_difference: float
    difference_low: float
    difference_high: float

    @property
    def win_rate(self) -> float:
        return self.wins / self.cases if self.cases else math.nan


def _pairs(cols: Mapping[str, np.ndarray], metric: str, a: str,
           b: str) -> tuple[np.ndarray, np.ndarray]:
    ctrl = cols["controller"]
    case = cols["case_id"]
    va = {int(c): float(v) for c, v in zip(case[ctrl == a], cols[metric][ctrl == a],
                                           strict=True)}
    vb = {int(c): float(v) for c, v in zip(case[ctrl == b], cols[metric][ctrl == b],
                                           strict=True)}
    common = sorted(set(va) & set(vb))
    return (np.array([va[c] for c in common], dtype=float),
            np.array([vb[c] for c in common], dtype=float))


def paired_comparison(cols: Mapping[str, np.ndarray], metric: str, a: str, b: str, *,
                      resamples: int = 1000, seed: int = 0,
                      confidence: float = 0.95) -> PairedComparison:
    """Compare controller ``a`` with ``b`` on ``metric`` (lower is better), case by case.

    The bootstrap of the win rate resamples the cases: the resampled number of wins of a share
    ``p`` of ``n`` cases is Binomial(n, p), drawn directly. The median difference is
    bootstrapped by resampling the finite pairs (``resamples`` times, seeded)."""
    x, y = _pairs(cols, metric, a, b)
    n = x.size
    xi = np.where(np.isnan(x), np.inf, x)
    yi = np.where(np.isnan(y), np.inf, y)
    wins = int(np.count_nonzero(xi < yi))
    ties = int(np.count_nonzero(xi == yi))
    rng = np.random.default_rng(seed)
    alpha = 0.5 * (1.0 - confidence)
    if n:
        boot = rng.binomial(n, wins / n, size=resamples) / n
        wl, wh = (float(v) for v in np.quantile(boot, [alpha, 1.0 - alpha]))
    else:
        wl = wh = math.nan
    finite = np.isfinite(x) & np.isfinite(y)
    d = x[finite] - y[finite]
    if d.size:
        med = float(np.median(d))
        meds = np.empty(resamples)
        per = max(1, min(resamples, 2_000_000 // d.size))
        for start in range(0, resamples, per):
            k = min(per, resamples - start)
            idx = rng.integers(0, d.size, size=(k, d.size))
            meds[start:start + k] = np.median(d[idx], axis=1)
        dl, dh = (float(v) for v in np.quantile(meds, [alpha, 1.0 - alpha]))
    else:
        med = dl = dh = math.nan
    return PairedComparison(metric, a, b, n, wins, ties, wl, wh, int(d.size), med, dl, dh)


def binned_map(x: np.ndarray, y: np.ndarray, value: np.ndarray, *, bins: int = 10,
               statistic: str = "mean") -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                 np.ndarray]:
    """``value`` summarised over a grid of ``x`` and ``y`` bins.

    A coordinate with at most ``bins`` distinct values (a grid factor) gets one bin per value;
    otherwise ``bins`` equal bins over its range. ``statistic`` is ``"mean"`` (e.g. of a 0/1
    success column: the success rate) or ``"median"`` (NaN values left out). Returns the bin
    edges of x and y, the statistic per bin (NaN where a bin is empty), shape (ny, nx), and the
    count per bin."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    v = np.asarray(value, dtype=float)

    def edges(a: np.ndarray) -> np.ndarray:
        u = np.unique(a[np.isfinite(a)])
        if u.size == 0:
            return np.array([0.0, 1.0])
        if u.size <= bins:
            if u.size == 1:
                return np.array([u[0] - 0.5, u[0] + 0.5])
            mid = 0.5 * (u[1:] + u[:-1])
            return np.concatenate(([u[0] - (mid[0] - u[0])], mid, [u[-1] + (u[-1] - mid[-1])]))
        return np.linspace(u[0], u[-1], bins + 1)

    ex, ey = edges(x), edges(y)
    ix = np.clip(np.searchsorted(ex, x, side="right") - 1, 0, ex.size - 2)
    iy = np.clip(np.searchsorted(ey, y, side="right") - 1, 0, ey.size - 2)
    out = np.full((ey.size - 1, ex.size - 1), np.nan)
    count = np.zeros_like(out, dtype=np.int64)
    for j in range(ey.size - 1):
        for i in range(ex.size - 1):
            sel = (ix == i) & (iy == j)
            count[j, i] = int(sel.sum())
            vals = v[sel]
            if statistic == "median":
                vals = vals[~np.isnan(vals)]
                if vals.size:
                    out[j, i] = float(np.median(vals))
            elif vals.size:
                out[j, i] = float(np.mean(vals))
    return ex, ey, out, count
