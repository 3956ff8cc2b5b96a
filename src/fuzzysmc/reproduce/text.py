"""The text of the reproduction's report: the scenario, the runs, the claims, the metrics, the
figures, the paper notes and how it was made."""

from __future__ import annotations

import importlib.resources
import math
import os
import platform
from datetime import UTC, datetime
from typing import TYPE_CHECKING, Any

import numpy as np

from .._version import __version__
from ..analysis.metrics import MetricsSettings
from ..analysis.report import claims_markdown, metrics_markdown, shift_headings
from ..params import QuadrotorParams
from ..sim.scenario import Scenario
from .figures import FIGURES

if TYPE_CHECKING:
    from .run import Reproduction


def slug(label: str) -> str:
    """A file name for a run label (``"AFGS-ISMC-paper"`` -> ``"afgs-ismc-paper"``)."""
    import re

    s = re.sub(r"[^a-z0-9]+", "-", label.lower()).strip("-")
    return s or "run"


def paper_notes() -> str:
    """The text of docs/paper-notes.md as shipped inside the package."""
    res = importlib.resources.files("fuzzysmc") / "data" / "paper-notes.md"
    return res.read_text(encoding="utf-8")


def scenario_markdown(scenario: Scenario, params: QuadrotorParams, quick: bool) -> str:
    refs = scenario.to_dict()["references"]
    lines = [f"- Flight: {scenario.duration:g} s, controller sample Ts = {scenario.Ts * 1e3:g} ms, "
             f"{scenario.substeps} RK4 step(s) per sample; initial state at rest on the ground."
             + (" **Quick mode**: shortened flight for smoke tests; the numbers are not the "
                "paper's 20 s flight." if quick else "")]
    def describe(ref: Any) -> str:
        if isinstance(ref, dict):
            kind = ref.get("type", "")
            rest = ", ".join(f"{k} = {v}" for k, v in ref.items() if k != "type")
            return f"{kind} ({rest})" if rest else str(kind)
        return str(ref)

    lines.append("- References (values in m for z, rad for the angles; times in s): " + "; ".join(
        f"{c}: {describe(refs[c])}" for c in ("z", "phi", "theta", "psi") if c in refs))
    if scenario.disturbances:
        unit = {"z": "N (vertical force)", "phi": "N m", "theta": "N m", "psi": "N m"}
        items = []
        for d in scenario.disturbances:
            dur = "to the end" if math.isinf(d.duration) else f"for {d.duration:g} s"
            items.append(f"{d.channel}: {d.kind} of {d.magnitude:g} {unit[d.channel]} from "
                         f"t = {d.start:g} s {dur}")
        lines.append("- Disturbances (not specified by the paper; see the interpretations "
                     "below): " + "; ".join(items))
    else:
        lines.append("- Disturbances: none")
    wind = getattr(scenario, "wind", None)
    if wind is not None:
        t = wind.turbulence
        turb = ("no turbulence" if t is None else
                f"Dryden turbulence ({t.intensity if t.w20 is None else f'W20 = {t.w20:g} m/s'}"
                f", altitude {t.altitude:g} m, seed {t.seed})")
        lines.append(f"- Wind: mean {list(wind.mean)} m/s (earth frame), {len(wind.gusts)} "
                     f"gust(s), {turb}.")
    for f in getattr(scenario, "faults", ()):
        what = (f"keeps {100 * f.value:g} % of its thrust and drag torque" if f.kind == "loss"
                else f"is stuck at {f.value:g} rad/s")
        lines.append(f"- Fault: rotor {f.rotor} {what} from t = {f.start:g} s (the allocation "
                     "does not know).")
    pd = params.to_dict() if hasattr(params, "to_dict") else {}
    if pd:
        lines.append("- Vehicle: " + ", ".join(f"{k} = {v}" for k, v in pd.items()))
    if pd.get("friction") == "physical":
        lines.append("- Friction: `-kappa rate |rate|`, which always opposes the motion, instead "
                     "of the printed `-kappa rate^2` (which accelerates a negative rate); what "
                     "the change of default moves on the paper's flight is measured in paper "
                     "notes M6 (`friction = \"paper\"` flies the printed form).")
    if pd.get("allocation") == "priority":
        lines.append("- Rotor allocation: saturation-aware (roll and pitch before thrust, yaw "
                     "last; paper notes X2); `allocation = \"clip\"` clips each rotor alone.")
    return "\n".join(lines) + "\n"


def machine() -> str:
    import matplotlib
    import numba
    import scipy

    return (f"{platform.platform()}, {os.cpu_count()} CPUs, Python {platform.python_version()},"
            f" numpy {np.__version__}, scipy {scipy.__version__}, numba {numba.__version__}, "
            f"matplotlib {matplotlib.__version__}")


def report_markdown(rep: Reproduction, scenario: Scenario, params: QuadrotorParams, quick: bool,
                     command: str, t_dist: float | None, settings: MetricsSettings) -> str:
    fig_rel = {spec.id: f"figures/{spec.stem}.png" for spec in FIGURES}
    n_hold = rep.n_holding
    out = ["# Reproduction of \u201cFuzzy Gains-Scheduling of an Integral Sliding Mode "
           "Controller for a Quadrotor UAV\u201d\n",
           f"Generated by fuzzysmc {__version__} on "
           f"{datetime.now(UTC).strftime('%Y-%m-%d %H:%M UTC')} with `{command}`.\n",
           "## Summary\n",
           f"{n_hold} of {len(rep.claims)} claim checks hold. Every run's time series is in "
           "`runs/` (CSV + JSON sidecar), every metric in `metrics.csv`; the metrics are "
           "defined in docs/metrics.md and summarised below.\n"]
    for c in rep.claims:
        out.append(f"- {c.id} ({c.subject}): **{c.verdict}**")
    out.append("")
    out += ["## Scenario\n", scenario_markdown(scenario, params, quick)]
    out += ["## Controllers and runs\n"]
    rows = []
    for r in rep.results:
        csv_rel = f"runs/{slug(r.label)}.csv"
        ctrl = r.config.get("controller", {}) if isinstance(r.config, dict) else {}
        kind = ctrl.get("type", "") if isinstance(ctrl, dict) else ""
        rows.append(f"| {r.label} | {kind} | {r.status} | [{csv_rel}]({csv_rel}) |")
    out += ["| controller | type | status | time series |", "|---|---|---|---|", *rows, ""]
    out += ["## Claims\n",
            "Each claim of the paper, quoted, is checked against the numbers below with the "
            "stated test; the verdict is what the numbers give.\n",
            claims_markdown(rep.claims, {k: v for k, v in fig_rel.items()})]
    disturbance = "none" if t_dist is None else f"t = {t_dist:g} s"
    out += ["## Metrics\n",
            f"Initial step response before the disturbance ({disturbance}); band "
            f"{100 * settings.band:g} % of the step size; steady-state errors over the last "
            f"{settings.steady_window:g} s before the disturbance and of the flight; integrals "
            "over the whole flight; control effort and chattering on the applied input; power "
            f"share above {settings.hf_cutoff:g} Hz from the periodogram of the detrended "
            "second half of the hold before the disturbance. `never`: the band is not reached; "
            "`n/a`: undefined. Full definitions: docs/metrics.md.\n",
            metrics_markdown(rep.metrics, heading_level=3)]
    out += ["## Figures\n"]
    for spec in FIGURES:
        out += [f"### {spec.caption.split('. ')[0]}: {spec.stem}\n",
                f"{spec.caption} ([SVG](figures/{spec.stem}.svg))\n",
                f"![{spec.stem}](figures/{spec.stem}.png)\n"]
    out += ["## Interpretations of the paper\n",
            "The paper's errors, gaps and ambiguities and what fuzzysmc does about each "
            "(docs/paper-notes.md, as shipped with this version):\n",
            shift_headings(paper_notes(), 2)]
    timings = ", ".join(f"{k} {v:.2f} s" for k, v in rep.timings.items())
    out += ["## Reproducibility\n", f"- Machine: {machine()}", f"- Timings: {timings}",
            f"- Command: `{command}`", ""]
    return "\n".join(out)


