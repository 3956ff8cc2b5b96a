"""fuzzysmc: fuzzy gain-scheduled integral sliding mode control (AFGS-ISMC) of quadrotors.

The public API is re-exported here; see the README and docs/ for a tour.
"""

from __future__ import annotations

from .control.base import Controller
from .control.openloop import OpenLoop
from .errors import ConfigError, FileFormatError, FuzzysmcError
from .params import QuadrotorParams

__version__ = "0.1.0"

# --- foundation: simulator (issue 2) ---
from .sim import Case, Disturbance, Result, Scenario, simulate, simulate_many  # noqa: E402

# isort: split
# --- fuzzy engine (issue 3) ---
from .fuzzy import (  # noqa: E402
    FuzzySystem,
    Gaussian,
    InputVariable,
    LeftShoulder,
    OutputVariable,
    RightShoulder,
    Rule,
    Trapezoid,
    Triangle,
    fls1,
    fls2,
    read_fis,
    write_fis,
    write_fll,
)

# isort: split
# --- controllers (issue 4) ---
# --- reproduction (issue 5) ---
# isort: split
from .analysis.metrics import ChannelMetrics, MetricsSettings, result_metrics  # noqa: E402
from .reproduce import paper_controllers, reproduce_paper  # noqa: E402

__all__ = [
    "ConfigError",
    "Controller",
    "FileFormatError",
    "FuzzysmcError",
    "OpenLoop",
    "QuadrotorParams",
    "__version__",
    # foundation (issue 2)
    "Case",
    "Disturbance",
    "Result",
    "Scenario",
    "simulate",
    "simulate_many",
    # fuzzy engine (issue 3)
    "FuzzySystem",
    "Gaussian",
    "InputVariable",
    "LeftShoulder",
    "OutputVariable",
    "RightShoulder",
    "Rule",
    "Trapezoid",
    "Triangle",
    "fls1",
    "fls2",
    "read_fis",
    "write_fis",
    "write_fll",
    # reproduction (issue 5)
    "ChannelMetrics",
    "MetricsSettings",
    "paper_controllers",
    "reproduce_paper",
    "result_metrics",
]
