"""Reproduce the paper in one call: run the scenario with every controller, compute the metrics,
check the claims, draw Figs 4-18 and write the report (``fuzzysmc reproduce``).

Outputs in ``out_dir`` (see docs/reproduce.md):

* ``figures/figNN_*.png`` and ``.svg``: one per paper figure, plus ``rotor_speeds`` and
  ``flight_path_3d``;
* ``metrics.csv`` and ``metrics.md``: the metric table (docs/metrics.md);
* ``claims.csv``: the paper's claims, verdicts and numbers;
* ``report.md`` and ``report.html`` (self-contained: figures embedded as base64 PNG);
* ``runs/<controller>.csv`` + ``.csv.json``: every run's time series and configuration
  (:meth:`fuzzysmc.Result.save`), to re-plot with any tool;
* ``fuzzysmc-complete.json``, written last: every file with its size and SHA-256. While the
  folder is being written it holds ``fuzzysmc-incomplete.jsonl`` instead
  (:class:`fuzzysmc.files.OutputFolder`).
"""

from __future__ import annotations

import importlib.resources
import math
import os
import platform
import re
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from ._version import __version__
from .analysis.claims import HOLDS, ClaimResult, evaluate_claims
from .analysis.jobs import run_jobs
from .analysis.metrics import (
    CHANNEL_INPUT,
    CHANNELS,
    ChannelMetrics,
    MetricsSettings,
    disturbance_start,
    result_metrics,
)
from .analysis.report import (
    claims_markdown,
    data_uri_png,
    markdown_to_html,
    metrics_markdown,
    shift_headings,
    write_claims_csv,
    write_metrics_csv,
)
from .errors import ConfigError
from .files import OutputFolder, output_error_from
from .progress import ProgressBar
from .sim.result import CSV_BYTES_PER_ROW, sidecar_path

__all__ = [
    "FIGURES",
    "PAPER_LABELS",
    "QUICK_AFTER_DISTURBANCE",
    "Reproduction",
    "paper_controllers",
    "paper_notes",
    "reproduce_paper",
]

#: Run label of each controller role; the claims refer to roles.
PAPER_LABELS = {
    "SMC": "SMC",
    "ISMC-sgn": "ISMC (sgn)",
    "ISMC-sat": "ISMC (sat)",
    "AFGS-text": "AFGS-ISMC (text)",
    "AFGS-paper": "AFGS-ISMC (paper)",
}

#: ``--quick`` keeps the disturbance and flies this long after its start, s.
QUICK_AFTER_DISTURBANCE = 4.0


@dataclass(frozen=True)
class FigureSpec:
    """One output figure: identifier (``fig11``), file stem and caption."""

    id: str
    stem: str
    caption: str


_CH_NAME = {"z": "altitude", "phi": "roll", "theta": "pitch", "psi": "yaw"}
FIGURES: tuple[FigureSpec, ...] = (
    FigureSpec("fig04", "fig04_lambda_surface", "Fig. 4. Fuzzy surface for the lambda_i gains "
               "(FLS1, Table I; normalised inputs and output)."),
    FigureSpec("fig05", "fig05_beta_surface", "Fig. 5. Fuzzy surface for the beta_i gains "
               "(FLS1, Table II)."),
    FigureSpec("fig06", "fig06_K_surface", "Fig. 6. Fuzzy surface for the K_i gains (FLS2, "
               "Table III) in both orientations: 'text' (K small near the sliding surface) and "
               "'paper' (Table III as printed)."),
    *(FigureSpec(f"fig{7 + i:02d}", f"fig{7 + i:02d}_gains_{ch}",
                 f"Fig. {7 + i}. Time evolution of the fuzzy gains-scheduled ISMC gains "
                 f"lambda, beta, K: {_CH_NAME[ch]} dynamics.") for i, ch in enumerate(CHANNELS)),
    *(FigureSpec(f"fig{11 + i:02d}", f"fig{11 + i:02d}_step_{ch}",
                 f"Fig. {11 + i}. Closed-loop step responses of the {_CH_NAME[ch]} dynamics, "
                 "with a zoom around the disturbance.") for i, ch in enumerate(CHANNELS)),
    *(FigureSpec(f"fig{15 + i:02d}", f"fig{15 + i:02d}_control_{CHANNEL_INPUT[ch][1]}_{ch}",
                 f"Fig. {15 + i}. Control law {CHANNEL_INPUT[ch][1]} (applied) for the "
                 f"{_CH_NAME[ch]} dynamics, with a zoom on the switching at the disturbance.")
      for i, ch in enumerate(CHANNELS)),
    FigureSpec("rotors", "rotor_speeds", "Rotor speeds w1..w4 of every controller."),
    FigureSpec("path", "flight_path_3d", "3D flight path (x and y are not controlled in the "
               "paper's scenario, so the vehicle drifts)."),
)


def paper_controllers(params: Any) -> list[tuple[str, Any]]:
    """The five controllers of the paper's comparison, with their run labels.

    SMC, ISMC with sgn switching, ISMC with a saturation boundary layer, and AFGS-ISMC with
    Table III in the "text" and in the "paper" orientation, each with its default configuration.
    """
    from .control.afgs import AFGSISMC
    from .control.smc import ISMC, SMC

    return [
        (PAPER_LABELS["SMC"], SMC(params)),
        (PAPER_LABELS["ISMC-sgn"], ISMC(params, switching="sgn")),
        (PAPER_LABELS["ISMC-sat"], ISMC(params, switching="sat")),
        (PAPER_LABELS["AFGS-text"], AFGSISMC(params, orientation="text")),
        (PAPER_LABELS["AFGS-paper"], AFGSISMC(params, orientation="paper")),
    ]


def paper_notes() -> str:
    """The text of docs/paper-notes.md as shipped inside the package."""
    res = importlib.resources.files("fuzzysmc") / "data" / "paper-notes.md"
    return res.read_text(encoding="utf-8")


@dataclass
class Reproduction:
    """What :func:`reproduce` computed and wrote."""

    out_dir: Path
    results: list[Any]
    metrics: list[ChannelMetrics]
    claims: list[ClaimResult]
    figures: dict[str, list[Path]]
    files: dict[str, Path]
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def n_holding(self) -> int:
        return sum(c.verdict == HOLDS for c in self.claims)


def _slug(label: str) -> str:
    s = re.sub(r"[^a-z0-9]+", "-", label.lower()).strip("-")
    return s or "run"


#: Bytes the figures, tables and report take, generously (the runs come on top).
_FIGURE_BYTES = 40 * 2**20


def _save_run(result: Any, path: Path) -> Path:
    result.save(path)
    return path


def _gain_units(channel: str) -> dict[str, str]:
    """Units of the scheduled gains (fuzzysmc.control.config): lambda 1/s, beta 1/s^2, K in the
    input's unit (N for z, N m for the angles)."""
    return {"lambda": "1/s", "beta": "1/s\u00b2", "K": CHANNEL_INPUT[channel][2]}


def _surface_grid(system: Any, output: str, n: int = 41) -> tuple[np.ndarray, ...]:
    a, b = system.inputs
    xa = np.linspace(a.lo, a.hi, n)
    xb = np.linspace(b.lo, b.hi, n)
    X, Y = np.meshgrid(xa, xb)
    vals = system.evaluate(np.column_stack([X.ravel(), Y.ravel()]))
    k = list(system.output_names).index(output)
    return X, Y, np.asarray(vals)[:, k].reshape(X.shape)


def _surface_makers() -> dict[str, Callable[[], Any]]:
    """Figures 4-6: the surfaces are evaluated here (compiled fuzzy kernels, in this process);
    the returned callables only draw them."""
    from .analysis import plots
    from .fuzzy import paper

    f1 = paper.fls1()
    makers: dict[str, Callable[[], Any]] = {}
    for fid, name, sym in (("fig04", "lambda", "\u03bb"), ("fig05", "beta", "\u03b2")):
        X, Y, Z = _surface_grid(f1, name)
        title = f"FLS1: fuzzy surface of {sym}_i (Table {'I' if name == 'lambda' else 'II'})"
        makers[fid] = (lambda X=X, Y=Y, Z=Z, sym=sym, title=title: plots.surface_figure(
            X, Y, Z, xlabel="e (normalised)", ylabel="de (normalised)",
            zlabel=f"{sym} (normalised)", title=title))
    grids = []
    for orientation in paper.ORIENTATIONS:
        X, Y, Z = _surface_grid(paper.fls2(orientation), "K")
        grids.append((orientation, X, Y, Z))
    makers["fig06"] = lambda: plots.surfaces_side_by_side(
        grids, xlabel="|s| (normalised)", ylabel="|ds| (normalised)", zlabel="K (normalised)",
        title="FLS2: fuzzy surface of K_i (Table III)")
    return makers


def _scenario_markdown(scenario: Any, params: Any, quick: bool) -> str:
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


def _machine() -> str:
    import matplotlib
    import numba
    import scipy

    return (f"{platform.platform()}, {os.cpu_count()} CPUs, Python {platform.python_version()},"
            f" numpy {np.__version__}, scipy {scipy.__version__}, numba {numba.__version__}, "
            f"matplotlib {matplotlib.__version__}")


def _report_markdown(rep: Reproduction, scenario: Any, params: Any, quick: bool,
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
    out += ["## Scenario\n", _scenario_markdown(scenario, params, quick)]
    out += ["## Controllers and runs\n"]
    rows = []
    for r in rep.results:
        csv_rel = f"runs/{_slug(r.label)}.csv"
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
    out += ["## Reproducibility\n", f"- Machine: {_machine()}", f"- Timings: {timings}",
            f"- Command: `{command}`", ""]
    return "\n".join(out)


def reproduce_paper(out_dir: str | Path, *, quick: bool = False, progress: bool | None = None,
              params: Any = None, scenario: Any = None,
              controllers: Sequence[tuple[str, Any]] | None = None,
              roles: dict[str, str] | None = None, workers: int | None = None,
              settings: MetricsSettings | None = None, command: str | None = None,
              ) -> Reproduction:
    """Run the paper's comparison and write figures, tables, report and time series.

    Parameters
    ----------
    out_dir : path
        Output folder (created; existing files of the same names are overwritten).
    quick : bool
        Shorter flight for smoke tests: it ends ``QUICK_AFTER_DISTURBANCE`` s after the
        disturbance starts (the disturbance is kept).
    progress : bool or None
        Progress bar on stderr: ``None`` draws it on a terminal only, ``True`` always, ``False``
        never.
    params : QuadrotorParams, optional
        The vehicle (default: Table IV).
    scenario : Scenario, optional
        The flight (default: :meth:`fuzzysmc.Scenario.paper`).
    controllers : sequence of (label, Controller), optional
        Default: :func:`paper_controllers`.
    roles : dict role -> label, optional
        Which run plays which role in the claims (default :data:`PAPER_LABELS`, restricted to
        the labels present).
    workers : int, optional
        Threads for :func:`fuzzysmc.simulate_many`, and forked processes that draw the figures
        and write the run files (Linux; elsewhere they run in this process). Default: all
        cores; 1 does everything in this process, one job after the other.
    settings : MetricsSettings, optional
        Metric band, windows and cutoff.
    command : str, optional
        The command line written into the report.

    Returns
    -------
    Reproduction

    Raises
    ------
    OutputError
        ``out_dir`` cannot be written (checked before anything is flown), or writing failed
        (the folder is then marked incomplete).

    Notes
    -----
    ``out_dir`` is an :class:`fuzzysmc.files.OutputFolder`: while it is written it holds
    ``fuzzysmc-incomplete.jsonl``, and ``fuzzysmc-complete.json`` (every file, its size and
    SHA-256) is written last. A rerun removes the files an earlier run recorded, and nothing
    else.
    """
    import fuzzysmc as fs

    from .analysis import plots  # matplotlib is imported only when figures are drawn

    t_start = time.perf_counter()
    timings: dict[str, float] = {}
    params = params if params is not None else fs.QuadrotorParams()
    scenario = scenario if scenario is not None else fs.Scenario.paper()
    t_dist = disturbance_start(scenario)
    if quick:
        end = (t_dist if t_dist is not None else 0.5 * scenario.duration) + QUICK_AFTER_DISTURBANCE
        end = round(end / scenario.Ts) * scenario.Ts
        if end < scenario.duration:
            scenario = scenario.replace(duration=end)
    # The output folder is checked before anything is flown.
    n_runs = len(controllers) if controllers is not None else len(PAPER_LABELS)
    folder = OutputFolder(out_dir, label="output folder", min_free_bytes=_FIGURE_BYTES
                          + n_runs * scenario.n_samples * CSV_BYTES_PER_ROW)
    out = folder.path
    ctrls = list(controllers) if controllers is not None else paper_controllers(params)
    if not ctrls:
        raise ConfigError("controllers is empty: nothing to reproduce")
    labels = [lbl for lbl, _ in ctrls]
    if len(set(labels)) != len(labels):
        raise ConfigError(f"controller labels {labels!r} are not unique")
    roles = dict(roles) if roles is not None else {
        r: lbl for r, lbl in PAPER_LABELS.items() if lbl in labels}
    settings = settings or MetricsSettings()
    command = command or (f"fuzzysmc.reproduce_paper({str(out)!r}"
                          + (", quick=True)" if quick else ")"))
    folder.command = command

    n_units = len(ctrls) + len(FIGURES) + 2
    bar = ProgressBar(n_units, "reproduce", force=bool(progress), enabled=progress is not False)
    try:
        # 1. Fly.
        t0 = time.perf_counter()
        cases = [(params, c, scenario, lbl) for lbl, c in ctrls]
        results = fs.simulate_many(cases, workers=workers,
                                   progress=lambda done, total: bar.update(done))
        timings["simulation"] = time.perf_counter() - t0

        # 2. Metrics and claims.
        t0 = time.perf_counter()
        table: list[ChannelMetrics] = []
        for r in results:
            table.extend(result_metrics(r, scenario, settings=settings))
        by_key = {(m.controller, m.channel): m for m in table}
        claims = evaluate_claims(by_key, roles, {r.label: r.status for r in results})
        files: dict[str, Path] = {}
        # From here on the folder is marked incomplete until the completion marker is written.
        folder.begin()
        files["metrics.csv"] = write_metrics_csv(folder.file("metrics.csv"), table)
        files["metrics.md"] = folder.write_text(
            "metrics.md",
            "# Metrics\n\nDefinitions and units: docs/metrics.md. `never`: the band is not "
            "reached; `n/a`: undefined.\n\n" + metrics_markdown(table, heading_level=2))
        files["claims.csv"] = write_claims_csv(folder.file("claims.csv"), claims)
        timings["metrics"] = time.perf_counter() - t0
        bar.advance()

        # 3. Figures and run files: independent jobs, drawn and written in forked processes
        # (matplotlib and the CSV writer hold the GIL) or one by one with workers = 1.
        t0 = time.perf_counter()
        by_label = {r.label: r for r in results}
        afgs = [by_label[roles[r]] for r in ("AFGS-text", "AFGS-paper") if r in roles]
        makers = _surface_makers()
        for i, ch in enumerate(CHANNELS):
            makers[f"fig{7 + i:02d}"] = (lambda ch=ch: plots.gains_figure(
                afgs if afgs else results, ch, t_dist, units=_gain_units(ch)))
            makers[f"fig{11 + i:02d}"] = (lambda ch=ch: plots.step_response_figure(
                results, ch, t_dist))
            makers[f"fig{15 + i:02d}"] = (lambda ch=ch: plots.control_law_figure(
                results, ch, t_dist))
        limits = (params.w_min, params.w_max) if getattr(params, "rotor_limits", True) else None
        makers["rotors"] = lambda: plots.rotor_speeds_figure(results, limits)
        makers["path"] = lambda: plots.flight_path_figure(results)
        # Every file is recorded before it is written (the workers write them).
        run_files = {r.label: folder.file(f"runs/{_slug(r.label)}.csv") for r in results}
        folder.files([f"runs/{sidecar_path(p).name}" for p in run_files.values()])
        folder.files([f"figures/{spec.stem}{ext}" for spec in FIGURES for ext in (".png", ".svg")])
        jobs: list[tuple[str, Callable[[], Any]]] = [
            (f"run:{r.label}", lambda r=r: _save_run(r, run_files[r.label])) for r in results]
        jobs += [(f"figure:{spec.id}", lambda spec=spec: plots.save_figure(
            makers[spec.id](), out / "figures" / spec.stem)) for spec in FIGURES]
        # Load (or, on a fresh installation, build) matplotlib's font cache here, once, rather
        # than in every forked worker.
        from matplotlib import font_manager

        font_manager.findfont("DejaVu Sans")
        done = run_jobs(jobs, workers=workers,
                        on_done=lambda key: bar.advance() if key.startswith("figure:") else None)
        for r in results:
            files[f"run:{r.label}"] = done[f"run:{r.label}"]
        figures: dict[str, list[Path]] = {spec.id: done[f"figure:{spec.id}"] for spec in FIGURES}
        timings["figures and run files"] = time.perf_counter() - t0

        # 4. Report.
        t0 = time.perf_counter()
        rep = Reproduction(out, results, table, claims, figures, files, timings)
        timings["report"] = 0.0
        timings["total"] = time.perf_counter() - t_start
        md = _report_markdown(rep, scenario, params, quick, command, t_dist, settings)
        files["report.md"] = folder.write_text("report.md", md)

        def embed(src: str) -> str:
            p = out / src
            return data_uri_png(p) if src.endswith(".png") and p.is_file() else src

        page = markdown_to_html(md, title="fuzzysmc: paper reproduction", image_src=embed)
        files["report.html"] = folder.write_text("report.html", page)
        timings["report"] = time.perf_counter() - t0
        timings["total"] = time.perf_counter() - t_start
        folder.finish({"claims_holding": rep.n_holding, "claims": len(claims),
                       "runs": {r.label: r.status for r in results}, "quick": quick})
        bar.advance()
    except OSError as exc:
        folder.abandon()
        raise output_error_from(exc, getattr(exc, "filename", None) or out) from None
    except BaseException:
        folder.abandon()
        raise
    finally:
        bar.close()
    return rep
