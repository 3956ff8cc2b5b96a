"""Which rules fired: the memberships, firing strengths, implied and aggregated sets and crisp
outputs of one evaluation, read from the compiled kernel (no second copy of the inference),
with a table (CSV) and a figure.

Examples
--------
>>> from fuzzysmc.fuzzy import fls1
>>> ex = fls1().explain(e=0.3, de=-0.1)
>>> [(r.index, r.strength) for r in ex.fired]
[(8, 0.2), (9, 0.2), (13, 0.4), (14, 0.6)]
>>> ex.value("lambda") == fls1()(e=0.3, de=-0.1)["lambda"]
True
"""

from __future__ import annotations

import csv
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import ConfigError
from . import inference as _inf
from .terms import Constant, Linear

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from .system import FuzzySystem

#: Samples of each output range for the implied and aggregated sets.
EXPLAIN_POINTS = 1001


@dataclass(frozen=True)
class RuleFiring:
    """One rule at the explained point.

    Attributes
    ----------
    index : int
        1-based position of the rule in ``system.rules`` (the line order of a .fis file).
    text : str
        The rule in the text form of :class:`fuzzysmc.fuzzy.Rule`.
    strength : float
        Its firing strength times its weight (0 when it did not fire).
    conclusions : tuple of (output, term)
    """

    index: int
    text: str
    strength: float
    conclusions: tuple[tuple[str, str], ...]


@dataclass(frozen=True)
class OutputExplanation:
    """How one output was formed.

    Attributes
    ----------
    name : str
    mode : str
        As :meth:`FuzzySystem.output_modes` ("fast", "exact", "quadrature", "sugeno",
        "matlab-grid").
    value : float
        The crisp output (that of :meth:`FuzzySystem.evaluate`, bit for bit).
    y : np.ndarray
        Sample points of the output range (Mamdani; empty for Sugeno).
    implied : dict rule index -> np.ndarray
        Each fired rule's implied set on ``y`` (Mamdani).
    aggregate : np.ndarray
        The aggregated set on ``y`` (Mamdani; what the defuzzifier integrates).
    levels : dict rule index -> float
        Each fired rule's output level ``z`` (Sugeno).
    """

    name: str
    mode: str
    value: float
    y: np.ndarray
    implied: dict[int, np.ndarray] = field(default_factory=dict)
    aggregate: np.ndarray = field(default_factory=lambda: np.empty(0))
    levels: dict[int, float] = field(default_factory=dict)


@dataclass(frozen=True)
class Explanation:
    """The result of :meth:`FuzzySystem.explain`.

    Attributes
    ----------
    system : FuzzySystem
    inputs : dict input -> float
        The crisp inputs after clamping to their ranges.
    memberships : dict input -> tuple of float
        Each input's membership degree in each of its terms, in term order.
    rules : tuple of RuleFiring
        Every rule, in the system's order.
    outputs : tuple of OutputExplanation
    """

    system: FuzzySystem
    inputs: dict[str, float]
    memberships: dict[str, tuple[float, ...]]
    rules: tuple[RuleFiring, ...]
    outputs: tuple[OutputExplanation, ...]

    @property
    def fired(self) -> tuple[RuleFiring, ...]:
        """The rules with a strength above 0, in the system's order."""
        return tuple(r for r in self.rules if r.strength > 0.0)

    def output(self, name: str) -> OutputExplanation:
        for o in self.outputs:
            if o.name == name:
                return o
        raise ConfigError(f"Explanation: no output {name!r} (outputs: "
                          f"{', '.join(o.name for o in self.outputs)})")

    def value(self, name: str) -> float:
        """The crisp value of output ``name``."""
        return self.output(name).value

    def table(self) -> list[dict[str, object]]:
        """One row per rule and concluded output: rule, text, strength, output, term, and
        ``height`` (the implied set's maximum, Mamdani) or ``level`` (Sugeno); then one row
        per output with its crisp value (rule empty)."""
        rows: list[dict[str, object]] = []
        outs = {o.name: o for o in self.outputs}
        for r in self.rules:
            for out, term in r.conclusions:
                o = outs[out]
                height = (float(np.max(o.implied[r.index])) if r.index in o.implied
                          else 0.0) if o.mode != "sugeno" else ""
                level = o.levels.get(r.index, "") if o.mode == "sugeno" else ""
                rows.append({"rule": r.index, "text": r.text, "strength": r.strength,
                             "output": out, "term": term, "height": height, "level": level,
                             "value": ""})
        for o in self.outputs:
            rows.append({"rule": "", "text": f"{o.name} ({o.mode})", "strength": "",
                         "output": o.name, "term": "", "height": "", "level": "",
                         "value": o.value})
        return rows


def explain(system: FuzzySystem, crisp: Mapping[str, float],
            points: int = EXPLAIN_POINTS) -> Explanation:
    """:meth:`FuzzySystem.explain` (``points`` samples of each output range)."""
    missing = [n for n in system.input_names if n not in crisp]
    unknown = [n for n in crisp if n not in system.input_names]
    if missing or unknown:
        raise ConfigError(f"FuzzySystem({system.name!r}).explain: expected inputs "
                          f"{', '.join(system.input_names)}; missing {missing}, "
                          f"unknown {unknown}")
    try:
        x = np.array([float(crisp[n]) for n in system.input_names])
    except (TypeError, ValueError):
        raise ConfigError(f"FuzzySystem({system.name!r}).explain: inputs must be numbers, "
                          f"got {dict(crisp)!r}") from None
    if not np.all(np.isfinite(x)):
        raise ConfigError(f"FuzzySystem({system.name!r}).explain: inputs must be finite, "
                          f"got {dict(crisp)!r}")
    values = system.compile().infer(x.tolist())  # the outputs of evaluate(), bit for bit
    c = system._compiled_explain
    work = c.new_work()
    out = np.empty(c.n_outputs)
    _inf.infer(c.ints, c.floats, work, x, out)
    ints, floats = c.ints, c.floats
    n_in = c.n_inputs
    off_in = int(ints[_inf.H_OFF_IN])
    memberships = {}
    for i, v in enumerate(system.inputs):
        first = int(ints[off_in + _inf.IN_STRIDE * i + _inf.IN_FIRST])
        memberships[v.name] = tuple(float(work[first + j]) for j in range(len(v.terms)))
    w_x = int(ints[_inf.H_W_X])
    clamped = {v.name: float(work[w_x + i]) for i, v in enumerate(system.inputs)}
    w_rules = int(ints[_inf.H_W_RULES])
    strengths = [0.0] * len(system.rules)
    for r, original in enumerate(c.rule_order):
        strengths[original] = float(work[w_rules + r])
    rules = tuple(RuleFiring(i + 1, str(rule), strengths[i], rule.conclusions)
                  for i, rule in enumerate(system.rules))
    modes = system.output_modes()
    off_r = int(ints[_inf.H_OFF_RULES])
    stride = 1 + n_in + c.n_outputs
    sugeno = system.fis_type == "sugeno"
    outputs = []
    for o, ov in enumerate(system.outputs):
        if sugeno:
            levels = {}
            for original, (_, cons, _, _) in enumerate(system._encoded_rules):
                conclusion = cons[o]
                if conclusion is not None and strengths[original] > 0.0:
                    term = ov.terms[conclusion[0]]
                    if isinstance(term, Constant | Linear):
                        levels[original + 1] = float(term.level(list(clamped.values())))
            outputs.append(OutputExplanation(ov.name, modes[ov.name], float(values[o]),
                                             np.empty(0), levels=levels))
            continue
        y = np.linspace(ov.lo, ov.hi, points)
        implied = {}
        for r, original in enumerate(c.rule_order):
            code = int(ints[off_r + r * stride + 1 + n_in + o])
            if code > 0 and strengths[original] > 0.0:
                buf = np.empty(points)
                _inf.implied_array(ints, floats, code - 1, strengths[original], y, buf)
                implied[original + 1] = buf
        aggregate = np.empty(points)
        _inf.aggregated_array(ints, floats, work, o, y, aggregate)
        outputs.append(OutputExplanation(ov.name, modes[ov.name], float(values[o]), y,
                                         implied=dict(sorted(implied.items())),
                                         aggregate=aggregate))
    return Explanation(system, clamped, memberships, rules, tuple(outputs))


def explain_figure(ex: Explanation) -> Figure:
    """The explanation as a :class:`~matplotlib.figure.Figure`: one panel per input (its terms'
    memberships, the input value, each degree), one per output (the fired rules' implied sets,
    the aggregate filled, the crisp value marked; Sugeno: each rule's level as a stem of its
    strength), and the firing strength of every rule."""
    from matplotlib.figure import Figure

    from ..analysis.plots import _colour

    system = ex.system
    n_top = max(len(system.inputs), len(system.outputs))
    fig = Figure(figsize=(4.0 * n_top, 9.0), layout="constrained")
    grid = fig.add_gridspec(3, n_top)
    for i, v in enumerate(system.inputs):
        ax = fig.add_subplot(grid[0, i])
        xs = np.linspace(v.lo, v.hi, 501)
        for j, t in enumerate(v.terms):
            mu = ex.memberships[v.name][j]
            ax.plot(xs, t.membership(xs), color=_colour(j), lw=1.8 if mu > 0 else 0.8,
                    label=f"{t.name}: {mu:.3g}")
        ax.axvline(ex.inputs[v.name], color="k", ls="--", lw=1.0)
        ax.set_title(f"input {v.name} = {ex.inputs[v.name]:.6g}")
        ax.set_ylim(-0.02, 1.05)
        if v.terms:
            ax.legend(fontsize=7, loc="best")
    for o, out in enumerate(ex.outputs):
        ax = fig.add_subplot(grid[1, o])
        ov = system.outputs[o]
        if out.mode == "sugeno":
            strength = {r.index: r.strength for r in ex.rules}
            for k, (idx, z) in enumerate(out.levels.items()):
                ax.vlines(z, 0.0, strength[idx], color=_colour(k), lw=2.0)
                ax.annotate(f"R{idx}", (z, strength[idx]), fontsize=7)
            ax.set_ylabel("rule strength")
        else:
            for k, (idx, mf) in enumerate(out.implied.items()):
                ax.plot(out.y, mf, color=_colour(k), lw=0.9, label=f"R{idx}")
            ax.fill_between(out.y, out.aggregate, color="0.6", alpha=0.5, label="aggregate")
            ax.set_ylim(-0.02, 1.05)
            if out.implied:
                ax.legend(fontsize=7, loc="best", ncol=2)
        ax.axvline(out.value, color="r", lw=1.5)
        xs_all = [ov.lo, ov.hi, out.value, *out.levels.values()]
        lo, hi = min(xs_all), max(xs_all)
        ax.set_xlim(lo, hi if hi > lo else lo + 1.0)
        ax.set_title(f"output {out.name} = {out.value:.6g} ({system.defuzzification})")
    ax = fig.add_subplot(grid[2, :])
    ax.bar([r.index for r in ex.rules], [r.strength for r in ex.rules], color="C0")
    ax.set_xlabel("rule")
    ax.set_ylabel("firing strength x weight")
    ax.set_ylim(0.0, 1.05)
    ax.set_title(f"{system.name}: {len(ex.fired)} of {len(ex.rules)} rules fired")
    return fig


def write_explanation(ex: Explanation, out_dir: str | Path, fmt: str = "png",
                      command: str | None = None) -> list[Path]:
    """Write ``explain.csv`` (:meth:`Explanation.table`), ``sets.csv`` (the sampled output
    sets: output, y, aggregate, then one column per fired rule) and ``explain.<fmt>`` (the
    figure) into ``out_dir``, each atomically; return the paths."""
    from ..analysis.plots import FIGURE_FORMATS, save_figure
    from ..files import OutputFolder, atomic_write

    if fmt not in FIGURE_FORMATS:
        raise ConfigError(f"write_explanation.fmt = {fmt!r}: must be one of "
                          f"{', '.join(FIGURE_FORMATS)}")
    written = []
    with OutputFolder(out_dir, command=command, label="--out") as folder:
        p = folder.file("explain.csv")
        columns = ["rule", "text", "strength", "output", "term", "height", "level", "value"]
        with atomic_write(p, newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=columns)
            w.writeheader()
            for row in ex.table():
                w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in row.items()})
        written.append(p)
        p = folder.file("sets.csv")
        fired_rules = [r.index for r in ex.fired]
        with atomic_write(p, newline="") as fh:
            w2 = csv.writer(fh)
            w2.writerow(["output", "y", "aggregate"] + [f"rule {i}" for i in fired_rules])
            for out in ex.outputs:
                for k in range(out.y.shape[0]):
                    w2.writerow([out.name, repr(float(out.y[k])), repr(float(out.aggregate[k]))]
                                + [repr(float(out.implied[i][k])) if i in out.implied else ""
                                   for i in fired_rules])
        written.append(p)
        fig = explain_figure(ex)
        base = folder.file(f"explain.{fmt}")
        written += save_figure(fig, base.with_suffix(""), formats=(fmt,))
    return written
