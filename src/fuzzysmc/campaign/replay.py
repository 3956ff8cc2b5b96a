"""Re-flying one stored flight of a campaign with full records.

The case is rebuilt from the folder's ``campaign.toml`` and the factor values stored in the
flight's row (float64 in Parquet: exactly the numbers it flew with), so the flight is bit for bit
the one that produced the row: :func:`fuzzysmc.measure` of the rebuilt case gives the row's
metrics exactly, and :func:`fuzzysmc.simulate` gives its full time series.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..control.base import Controller
from ..params import QuadrotorParams
from ..sim.result import Result
from ..sim.scenario import Scenario
from .description import Campaign
from .store import read_description, read_flight


@dataclass(frozen=True)
class StoredFlight:
    """One flight of a campaign folder, rebuilt: its row and the case that produced it."""

    campaign: Campaign
    row: dict[str, Any]
    params: QuadrotorParams
    controller: Controller
    scenario: Scenario

    @property
    def label(self) -> str:
        return str(self.row["controller"])


def rebuild(folder: str | Path, flight_id: int) -> StoredFlight:
    """The stored row of ``flight_id`` and its case (plant, controller, scenario)."""
    campaign, _ = read_description(folder)
    row = read_flight(folder, int(flight_id))
    values = {f.name: row[f.name] for f in campaign.factors}
    params, controller, scenario = campaign.build(values, str(row["controller"]))
    return StoredFlight(campaign, row, params, controller, scenario)


def replay(folder: str | Path, flight_id: int, out: str | Path | None = None) -> Result:
    """Re-fly one stored flight with :func:`fuzzysmc.simulate` (every sample recorded);
    ``out`` writes it as CSV with its JSON sidecar (:meth:`fuzzysmc.Result.save`)."""
    from ..sim.simulate import simulate

    f = rebuild(folder, flight_id)
    result = simulate(f.params, f.controller, f.scenario, label=f.label)
    if out is not None:
        result.save(out)
    return result
