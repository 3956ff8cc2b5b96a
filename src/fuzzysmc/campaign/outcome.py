"""How a flight ended, judged from its in-loop metrics: settled or not, and when.

Every row of a campaign has, besides the metrics of docs/metrics.md, four flight-level columns
computed from them (:data:`OUTCOME_COLUMNS`):

``disturbed``
    The flight's scenario has a disturbance (its metrics then have a post-disturbance window).
``settled``
    The flight ran to the end and every channel holds its set-point over the last
    ``steady_window`` (1 s) of the flight, within ``max(band |step|, floor)``: the metrics'
    band (2 % of the step ``r_f - y0``) or the floor :data:`BAND_FLOOR` (0.005 rad, 0.01 m),
    whichever is larger (the floor keeps the band meaningful for set-points next to the start;
    a switching law's chattering alone is ~0.002 rad). Where the 2 % band is the larger, the
    test is exact on the in-loop metrics: the channel's last exit from the band -- its settling
    time for an undisturbed flight, the disturbance start plus its recovery time for a
    disturbed one -- is no later than ``T - steady_window``. Where the floor is larger (steps
    below 0.25 rad or 0.5 m, and channels without a step), the in-loop metrics have no maximum
    over the last second, so the test is on its mean: ``sse_final <= floor``.
``settling_time``
    The latest settling time of the channels with a step (the initial step, before any
    disturbance), s; NaN if one of them has not settled, 0 with no step at all.
``recovery_time``
    The latest recovery time of the channels with a step after the disturbance starts, s
    (NaN for an undisturbed flight or when one does not recover).

A channel has a step exactly when its ``overshoot`` is a number (docs/metrics.md: the
overshoot is NaN for a zero step, and always computed for a complete flight).
"""

from __future__ import annotations

import math
from typing import Any

from ..analysis.metrics import MetricsSettings, disturbance_start
from ..channels import CHANNELS
from ..sim.measure import FlightMetrics
from ..sim.scenario import Scenario

OUTCOME_COLUMNS = ("settled", "disturbed", "settling_time", "recovery_time")
#: Absolute floor of the band a channel must end in (rad for the angles, m for z).
BAND_FLOOR = {"z": 0.01, "phi": 0.005, "theta": 0.005, "psi": 0.005}
_TIME_SLACK = 1e-9


def step_sizes(scenario: Scenario) -> dict[str, float]:
    """Each channel's step ``r_f - y0`` (m or rad): the planned reference at the last sample
    before the disturbance (or the end) minus the initial output, as docs/metrics.md defines
    it."""
    from ..channels import CHANNEL

    t_d = disturbance_start(scenario)
    ts = float(scenario.Ts)
    hold_end = float(scenario.duration) + ts if t_d is None else float(t_d)
    # The same sample as fuzzysmc.measure takes the step's target from: the number of k in
    # [0, N) with k Ts < hold_end - 5e-7 (k Ts grows with k, so it is found from an estimate).
    limit = hold_end - 5e-7
    n_pre = min(max(int(math.ceil(limit / ts)), 0), scenario.n_samples)
    while n_pre > 0 and (n_pre - 1) * ts >= limit:
        n_pre -= 1
    while n_pre < scenario.n_samples and n_pre * ts < limit:
        n_pre += 1
    t_last = max(n_pre - 1, 0) * ts
    ref = scenario.reference_rows([t_last])[0, 0]
    return {c: float(ref[CHANNEL[c].reference_column]) - float(scenario.x0[CHANNEL[c].state_index])
            for c in CHANNELS}


def outcome(metrics: FlightMetrics, scenario: Scenario,
            settings: MetricsSettings | None = None) -> dict[str, Any]:
    """The :data:`OUTCOME_COLUMNS` of one flight (module docstring)."""
    settings = settings or MetricsSettings()
    t_d = disturbance_start(scenario)
    disturbed = t_d is not None
    nan = math.nan
    if not metrics.ok:
        return {"settled": False, "disturbed": disturbed, "settling_time": nan,
                "recovery_time": nan}
    end = float(scenario.duration) - float(settings.steady_window) + _TIME_SLACK
    steps = step_sizes(scenario)
    settled = True
    settle: list[float] = []
    recover: list[float] = []
    for c in CHANNELS:
        m = metrics.channels[c]
        if not math.isnan(m["overshoot"]):  # a channel with a step
            settle.append(m["settling_time"])
            if disturbed:
                recover.append(m["recovery_time"])
        if settings.band * abs(steps[c]) < BAND_FLOOR[c]:
            settled = settled and m["sse_final"] <= BAND_FLOOR[c]
            continue
        exit_time = (t_d + m["recovery_time"] if t_d is not None else m["settling_time"])
        settled = settled and exit_time <= end  # NaN compares False
    return {"settled": bool(settled), "disturbed": disturbed,
            "settling_time": _latest(settle) if settle else 0.0,
            "recovery_time": _latest(recover) if disturbed and recover else nan}


def _latest(values: list[float]) -> float:
    return math.nan if any(math.isnan(v) for v in values) else max(values)
