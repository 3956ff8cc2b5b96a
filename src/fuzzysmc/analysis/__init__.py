"""Analysis of flights: metrics (:mod:`.metrics`), the paper's claims (:mod:`.claims`), figures
(:mod:`.plots`, imports matplotlib) and reports (:mod:`.report`).

Only the light modules are imported here; ``from fuzzysmc.analysis import plots`` loads
matplotlib on demand.
"""

from __future__ import annotations

from .claims import CLAIMS, ClaimResult, evaluate_claims
from .metrics import (
    METRICS,
    ChannelMetrics,
    MetricsSettings,
    channel_metrics,
    disturbance_start,
    result_metrics,
)

__all__ = [
    "CLAIMS",
    "METRICS",
    "ChannelMetrics",
    "ClaimResult",
    "MetricsSettings",
    "channel_metrics",
    "disturbance_start",
    "evaluate_claims",
    "result_metrics",
]
