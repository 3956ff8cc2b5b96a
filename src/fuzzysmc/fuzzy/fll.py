"""Write fuzzylite ``.fll`` files (the FuzzyLite Language), readable by fuzzylite and pyfuzzylite.

Mapping: Triangle, Trapezoid and Gaussian keep their names; a left shoulder is a decreasing
``Ramp`` (``Ramp b a``) and a right shoulder an increasing one (``Ramp a b``). Inputs are written
with ``lock-range: true`` (fuzzylite then clamps them, as fuzzysmc does). The defuzzifiers
integrate on ``resolution`` samples in fuzzylite (fuzzysmc is exact), and fuzzylite's
``MeanOfMaximum`` takes the middle of the smallest and largest maximum, which differs from
fuzzysmc's (MATLAB's) mean when the maximum is reached on separate plateaus.
"""

from __future__ import annotations

import re
from pathlib import Path

from ..errors import ConfigError
from .system import FuzzySystem
from .terms import Gaussian, LeftShoulder, RightShoulder, Term, Trapezoid, Triangle

_TNORM = {"min": "Minimum", "prod": "AlgebraicProduct"}
_SNORM = {"max": "Maximum", "probor": "AlgebraicSum"}
_DEFUZZ = {"centroid": "Centroid", "bisector": "Bisector", "mom": "MeanOfMaximum"}


def _num(v: float) -> str:
    return repr(float(v))


def _term(t: Term) -> str:
    if isinstance(t, Triangle):
        return f"Triangle {_num(t.a)} {_num(t.b)} {_num(t.d)}"
    if isinstance(t, Trapezoid):
        return "Trapezoid " + " ".join(_num(v) for v in (t.a, t.b, t.c, t.d))
    if isinstance(t, Gaussian):
        return f"Gaussian {_num(t.mean)} {_num(t.sigma)}"
    if isinstance(t, LeftShoulder):
        return f"Ramp {_num(t.b)} {_num(t.a)}"
    if isinstance(t, RightShoulder):
        return f"Ramp {_num(t.a)} {_num(t.b)}"
    raise ConfigError(f"term {t.name!r}: {type(t).__name__} cannot be written to .fll")


def to_fll(system: FuzzySystem, resolution: int = 10_000) -> str:
    """The ``.fll`` text of a system; ``resolution`` is fuzzylite's defuzzifier sample count."""
    if not isinstance(resolution, int) or resolution < 2:
        raise ConfigError(f"to_fll.resolution = {resolution!r}: must be an integer >= 2")
    engine = re.sub(r"[^A-Za-z0-9_]", "_", system.name)
    lines = [f"Engine: {engine}"]
    for v in system.inputs:
        lines += [f"InputVariable: {v.name}", "  enabled: true",
                  f"  range: {_num(v.lo)} {_num(v.hi)}", "  lock-range: true"]
        lines += [f"  term: {t.name} {_term(t)}" for t in v.terms]
    for v in system.outputs:
        lines += [f"OutputVariable: {v.name}", "  enabled: true",
                  f"  range: {_num(v.lo)} {_num(v.hi)}", "  lock-range: false",
                  "  aggregation: Maximum",
                  f"  defuzzifier: {_DEFUZZ[system.defuzzification]} {resolution}",
                  f"  default: {_num(v.default)}", "  lock-previous: false"]
        lines += [f"  term: {t.name} {_term(t)}" for t in v.terms]
    lines += ["RuleBlock: rules", "  enabled: true",
              f"  conjunction: {_TNORM[system.and_method]}",
              f"  disjunction: {_SNORM[system.or_method]}",
              f"  implication: {_TNORM[system.implication]}",
              "  activation: General"]
    lines += [f"  rule: {r}" for r in system.rules]
    return "\n".join(lines) + "\n"


def write_fll(system: FuzzySystem, path: str | Path, resolution: int = 10_000) -> Path:
    """Write ``system`` to a fuzzylite ``.fll`` file; return the path."""
    p = Path(path)
    try:
        p.write_text(to_fll(system, resolution), encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"cannot write {p}: {exc.strerror}") from None
    return p
