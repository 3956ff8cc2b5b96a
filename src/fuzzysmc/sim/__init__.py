"""Scenarios, the compiled fixed-step simulator and the flight record."""

from __future__ import annotations

from .measure import FlightMetrics, measure, measure_many, metric_columns
from .result import Result, csv_columns
from .scenario import (
    Constant,
    Disturbance,
    Reference,
    Scenario,
    Sinusoid,
    SmoothStep,
    Step,
    Sum,
)
from .simulate import Case, simulate, simulate_many

__all__ = [
    "Case",
    "Constant",
    "Disturbance",
    "FlightMetrics",
    "Reference",
    "Result",
    "Scenario",
    "Sinusoid",
    "SmoothStep",
    "Step",
    "Sum",
    "csv_columns",
    "measure",
    "measure_many",
    "metric_columns",
    "simulate",
    "simulate_many",
]
