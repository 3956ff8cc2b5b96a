"""Campaigns: Monte Carlo and grid studies of many flights (docs/campaigns.md).

A :class:`Campaign` describes the controllers, the base flight and the factors that vary;
:func:`run_campaign` samples the cases, flies every (case, controller) pair with the metrics
computed in the compiled loop, on local cores or a Dask cluster, and stores one row per flight
in ``DIR/flights.parquet`` (resumable); :func:`write_report` summarises a folder;
:func:`replay` re-flies one stored flight with full records.
"""

from __future__ import annotations

from ..control.registry import PAPER_TYPES as BUILTIN
from ..control.registry import build_controller, controller_types, register_controller
from .description import Campaign, ControllerSpec, Factor
from .outcome import BAND_FLOOR, OUTCOME_COLUMNS, outcome
from .replay import rebuild, replay
from .report import write_report
from .runner import CampaignResult, fly_chunk, run_campaign
from .sampling import design
from .store import read_flight, read_flights

__all__ = [
    "BUILTIN",
    "Campaign",
    "CampaignResult",
    "ControllerSpec",
    "Factor",
    "OUTCOME_COLUMNS",
    "BAND_FLOOR",
    "build_controller",
    "controller_types",
    "design",
    "fly_chunk",
    "outcome",
    "read_flight",
    "read_flights",
    "rebuild",
    "register_controller",
    "replay",
    "run_campaign",
    "write_report",
]
