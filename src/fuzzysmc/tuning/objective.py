"""The tuning objective: a documented weighted sum of campaign metrics per flight, aggregated over
the training flights as the mean or the CVaR at 90 %.

Per flight i (a row of a campaign, docs/campaigns.md), with weights ``w_m``::

    J_i = sum_m w_m T_m,i          if the flight settled and every weighted term is a number
    J_i = penalty                  otherwise (diverged, invalid, not settled, or a term is NaN)

A term ``m`` is either a column of the rows (``z_iae``, ``settling_time``, ``psi_tv_rate``, ...)
divided by its scale, ``T_m,i = x_m,i / scale_m``, or the name of a per-channel metric (``iae``,
``tv_rate``, ``ise``, ...), the mean over the four channels of the channel columns each divided
by its own scale, ``T_m,i = (1/4) sum_c x_{c_m},i / scale_{c_m}``. The default is
``iae = 1, settling_time = 1, tv_rate = 1`` (tracking error, speed, chattering) with
``penalty = 10``.

Normalisation: ``scale`` of a column is, unless given, the median of that column over the
flights of the *reference* configurations (by default: every tuned controller's starting
configuration, pooled) that settled on the training cases. A term is therefore 1 for a flight
as good as the median reference flight, whatever its unit (m s, rad s, N/s, s), which makes the
terms comparable and the weights meaningful; the same scales are used for every controller of a
tuning, so their objectives can be compared. The penalty (10, against ~3 for a typical settled
flight at the default weights) makes any failure worse than any plausible settled flight.

Aggregation over the n training flights of a candidate: ``mean`` (``(1/n) sum_i J_i``) or
``cvar90``, the conditional value at risk at 90 %: the mean of the worst 10 % of the ``J_i``,
``CVaR_0.9 = min_t { t + sum_i max(J_i - t, 0) / (0.1 n) }``, which for sorted values
``J_(1) >= J_(2) >= ...`` is ``(sum_{k <= floor(0.1 n)} J_(k) + (0.1 n - floor(0.1 n))
J_(floor(0.1 n) + 1)) / (0.1 n)``: it tunes for the bad cases rather than the typical one.

Examples
--------
>>> cvar([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0], 0.9)
10.0
>>> round(cvar(list(range(1, 21)), 0.9), 6)     # the worst 2 of 20: (20 + 19) / 2
19.5
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..channels import CHANNELS
from ..errors import ConfigError

__all__ = ["AGGREGATES", "CHANNEL_TERMS", "FLIGHT_TERMS", "Objective", "Scores", "cvar"]

AGGREGATES = ("mean", "cvar90")
#: Per-channel metrics a term may name (the mean over the channels); docs/metrics.md.
CHANNEL_TERMS = ("iae", "ise", "itae", "tv_rate", "effort", "peak_deviation", "sse_hold",
                 "sse_final", "overshoot", "rise_time")
#: Flight-level columns (docs/campaigns.md, "Outcome"); these names mean the flight's column,
#: not the channel mean (``settling_time``: the latest settling time of the channels).
FLIGHT_TERMS = ("settling_time", "recovery_time", "saturation_fraction")
DEFAULT_WEIGHTS = {"iae": 1.0, "settling_time": 1.0, "tv_rate": 1.0}
DEFAULT_PENALTY = 10.0


def cvar(values: Sequence[float] | np.ndarray, level: float = 0.9) -> float:
    """The conditional value at risk of ``values`` at ``level``: the mean of the worst (largest)
    ``1 - level`` share, the boundary value weighted by its fraction (module docstring)."""
    x = np.sort(np.asarray(values, dtype=float))[::-1]
    n = x.size
    if n == 0:
        return math.nan
    tail = round((1.0 - level) * n, 9)  # 0.1 * 10 is 0.999...: the tail of 1 flight
    if tail <= 0.0:
        return float(x[0])
    k = int(math.floor(tail))
    total = float(np.sum(x[:k]))
    frac = tail - k
    if frac > 0.0 and k < n:
        total += frac * float(x[k])
    return total / tail


def _columns_of(term: str) -> tuple[str, ...]:
    if term in FLIGHT_TERMS:
        return (term,)
    if term in CHANNEL_TERMS:
        return tuple(f"{c}_{term}" for c in CHANNELS)
    return (term,)


def _known_columns() -> set[str]:
    from ..sim.measure import metric_columns

    return ({c for c in metric_columns() if c not in ("status", "samples", "t_diverged")}
            | set(FLIGHT_TERMS))


@dataclass(frozen=True)
class Scores:
    """The objective of one candidate on a set of flights.

    Attributes
    ----------
    objective : float
        The aggregate (mean or CVaR) of ``per_flight``.
    per_flight : numpy.ndarray
        ``J_i`` of every flight, in case order.
    failed : numpy.ndarray of bool
        The flights that scored the penalty.
    terms : dict
        Each weighted term's mean over the flights that did not fail (NaN if all failed).
    """

    objective: float
    per_flight: np.ndarray
    failed: np.ndarray
    terms: dict[str, float]

    @property
    def failures(self) -> int:
        return int(np.count_nonzero(self.failed))


@dataclass(frozen=True)
class Objective:
    """What a tuning minimises (module docstring).

    Parameters
    ----------
    weights : mapping
        Term name -> weight (>= 0, at least one > 0): a per-channel metric of
        :data:`CHANNEL_TERMS` (mean over the channels), a flight column of
        :data:`FLIGHT_TERMS`, or any metric column (``z_iae``).
    penalty : float
        ``J_i`` of a failed flight (> 0).
    aggregate : {"mean", "cvar90"}
        How the flights' ``J_i`` become one number.
    scales : mapping, optional
        Column -> scale (> 0) for the normalisation; columns not given take the median of the
        reference flights that settled.
    """

    weights: Mapping[str, float] = field(default_factory=lambda: dict(DEFAULT_WEIGHTS))
    penalty: float = DEFAULT_PENALTY
    aggregate: str = "mean"
    scales: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        o = "objective"
        if not isinstance(self.weights, Mapping) or not self.weights:
            raise ConfigError(f"{o}.weights = {self.weights!r}: expected a table of term = "
                              "weight (e.g. iae = 1.0)")
        known = _known_columns()
        weights: dict[str, float] = {}
        for k, v in self.weights.items():
            if k not in CHANNEL_TERMS and k not in known:
                raise ConfigError(f"{o}.weights.{k}: unknown term (a channel metric: "
                                  f"{', '.join(CHANNEL_TERMS)}; a flight column: "
                                  f"{', '.join(FLIGHT_TERMS)}; or a column such as z_iae)")
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                    or v < 0:
                raise ConfigError(f"{o}.weights.{k} = {v!r}: must be a finite number >= 0")
            weights[str(k)] = float(v)
        if not any(v > 0 for v in weights.values()):
            raise ConfigError(f"{o}.weights = {weights!r}: at least one weight must be > 0")
        object.__setattr__(self, "weights", weights)
        p = self.penalty
        if isinstance(p, bool) or not isinstance(p, (int, float)) or not math.isfinite(p) \
                or p <= 0:
            raise ConfigError(f"{o}.penalty = {p!r}: must be a finite number > 0")
        object.__setattr__(self, "penalty", float(p))
        if self.aggregate not in AGGREGATES:
            raise ConfigError(f"{o}.aggregate = {self.aggregate!r}: must be one of "
                              f"{', '.join(AGGREGATES)}")
        if not isinstance(self.scales, Mapping):
            raise ConfigError(f"{o}.scales = {self.scales!r}: expected a table of column = "
                              "scale")
        scales: dict[str, float] = {}
        for k, v in self.scales.items():
            if k not in known:
                raise ConfigError(f"{o}.scales.{k}: unknown column (e.g. z_iae, "
                                  "settling_time)")
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                    or v <= 0:
                raise ConfigError(f"{o}.scales.{k} = {v!r}: must be a finite number > 0")
            scales[str(k)] = float(v)
        object.__setattr__(self, "scales", scales)

    # -------------------------------------------------------------------------------- terms
    @property
    def active(self) -> dict[str, float]:
        """The terms with a weight > 0."""
        return {k: v for k, v in self.weights.items() if v > 0}

    def columns(self) -> list[str]:
        """The metric columns the weighted terms read, in order, each once."""
        out: list[str] = []
        for term in self.active:
            for c in _columns_of(term):
                if c not in out:
                    out.append(c)
        return out

    def reference_scales(self, cols: Mapping[str, np.ndarray]) -> dict[str, float]:
        """The scale of every column the objective reads: the given ``scales``, else the median
        over the rows of ``cols`` (reference flights) that settled and have a value there."""
        settled = np.asarray(cols["settled"], dtype=bool)
        out: dict[str, float] = {}
        for c in self.columns():
            if c in self.scales:
                out[c] = self.scales[c]
                continue
            v = np.asarray(cols[c], dtype=float)[settled]
            v = v[np.isfinite(v)]
            med = float(np.median(v)) if v.size else math.nan
            if not (med > 0 and math.isfinite(med)):
                why = "no reference flight settled" if not v.size else f"its median is {med!r}"
                raise ConfigError(f"objective: cannot normalise {c} ({why} on the training "
                                  f"cases); give objective.scales.{c} = <a typical value>")
            out[c] = med
        return out

    def score(self, cols: Mapping[str, np.ndarray], scales: Mapping[str, float],
              rows: np.ndarray | None = None) -> Scores:
        """The objective of the flights ``rows`` (indices into ``cols``; default all)."""
        n = len(cols["settled"])
        idx = np.arange(n) if rows is None else np.asarray(rows, dtype=np.int64)
        settled = np.asarray(cols["settled"], dtype=bool)[idx]
        total = np.zeros(idx.size)
        bad = ~settled
        terms: dict[str, np.ndarray] = {}
        for term, w in self.active.items():
            parts = [np.asarray(cols[c], dtype=float)[idx] / scales[c]
                     for c in _columns_of(term)]
            t = np.mean(parts, axis=0) if len(parts) > 1 else parts[0]
            bad |= ~np.isfinite(t)
            terms[term] = t
            total = total + w * t
        per_flight = np.where(bad, self.penalty, total)
        means = {k: (float(np.mean(v[~bad])) if np.any(~bad) else math.nan)
                 for k, v in terms.items()}
        return Scores(self.aggregate_of(per_flight), per_flight, bad, means)

    def aggregate_of(self, per_flight: np.ndarray) -> float:
        """Mean or CVaR_0.9 of per-flight values."""
        if per_flight.size == 0:
            return math.nan
        if self.aggregate == "mean":
            return float(np.mean(per_flight))
        return cvar(per_flight, 0.9)

    # ----------------------------------------------------------------------- serialisation
    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"aggregate": self.aggregate, "penalty": self.penalty,
                               "weights": dict(self.weights)}
        if self.scales:
            out["scales"] = dict(self.scales)
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], where: str = "objective") -> Objective:
        if not isinstance(data, Mapping):
            raise ConfigError(f"{where} = {data!r}: expected a table")
        known = ("weights", "penalty", "aggregate", "scales")
        for k in data:
            if k not in known:
                raise ConfigError(f"{where}.{k}: unknown field (known: {', '.join(known)})")
        return cls(**dict(data))
