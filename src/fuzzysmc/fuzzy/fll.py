"""Write fuzzylite ``.fll`` files (the FuzzyLite Language), readable by fuzzylite and pyfuzzylite.

Mapping: Triangle, Trapezoid and Gaussian keep their names; a left shoulder and ``linzmf`` are a
decreasing ``Ramp``, a right shoulder and ``linsmf`` an increasing one; ``gauss2mf`` is
``GaussianProduct``, ``gbellmf`` ``Bell``, ``sigmf`` ``Sigmoid``, ``dsigmf``
``SigmoidDifference``, ``psigmf`` ``SigmoidProduct``, ``pimf`` ``PiShape``, ``smf`` / ``zmf``
``SShape`` / ``ZShape``; Sugeno levels are ``Constant`` and ``Linear``. Names that are not
identifiers (MATLAB allows spaces and parentheses) are written with every other character
replaced by ``_`` (and a suffix if that makes two names equal). Inputs are written with
``lock-range: true`` (fuzzylite then clamps them, as fuzzysmc does). fuzzylite's defuzzifiers
integrate on ``resolution`` samples (fuzzysmc is exact), and its ``MeanOfMaximum`` takes the
middle of the smallest and largest maximum, which differs from fuzzysmc's (MATLAB's) mean when
the maximum is reached on separate plateaus. Linear Sugeno levels use the clamped inputs in
fuzzysmc and the locked (clamped) input values in fuzzylite: the same numbers.
"""

from __future__ import annotations

import re
from pathlib import Path

from ..errors import ConfigError
from ._io import atomic_write_text
from .system import FuzzySystem, iter_rule_codes
from .terms import (
    Bell,
    Constant,
    DiffSigmoid,
    Gaussian,
    Gaussian2,
    LeftShoulder,
    Linear,
    LinearS,
    LinearZ,
    PiShape,
    ProdSigmoid,
    RightShoulder,
    Sigmoid,
    SShape,
    Term,
    Trapezoid,
    Triangle,
    ZShape,
)

_TNORM = {"min": "Minimum", "prod": "AlgebraicProduct"}
_SNORM = {"max": "Maximum", "probor": "AlgebraicSum", "sum": "UnboundedSum"}
_DEFUZZ = {"centroid": "Centroid", "bisector": "Bisector", "mom": "MeanOfMaximum",
           "som": "SmallestOfMaximum", "lom": "LargestOfMaximum",
           "wtaver": "WeightedAverage", "wtsum": "WeightedSum"}


def _num(v: float) -> str:
    return repr(float(v))


def _nums(*vs: float) -> str:
    return " ".join(_num(v) for v in vs)


def _term(t: Term) -> str:
    if isinstance(t, Triangle):
        return f"Triangle {_nums(t.a, t.b, t.d)}"
    if isinstance(t, Trapezoid):
        return f"Trapezoid {_nums(t.a, t.b, t.c, t.d)}"
    if isinstance(t, Gaussian):
        return f"Gaussian {_nums(t.mean, t.sigma)}"
    if isinstance(t, LeftShoulder | LinearZ):
        return f"Ramp {_nums(t.b, t.a)}"
    if isinstance(t, RightShoulder | LinearS):
        return f"Ramp {_nums(t.a, t.b)}"
    if isinstance(t, Gaussian2):
        return f"GaussianProduct {_nums(t.c1, t.sigma1, t.c2, t.sigma2)}"
    if isinstance(t, Bell):
        return f"Bell {_nums(t.c, abs(t.a), t.b)}"
    if isinstance(t, Sigmoid):
        return f"Sigmoid {_nums(t.c, t.a)}"
    if isinstance(t, DiffSigmoid):
        return f"SigmoidDifference {_nums(t.c1, t.a1, t.a2, t.c2)}"
    if isinstance(t, ProdSigmoid):
        return f"SigmoidProduct {_nums(t.c1, t.a1, t.a2, t.c2)}"
    if isinstance(t, PiShape):
        return f"PiShape {_nums(t.a, t.b, t.c, t.d)}"
    if isinstance(t, SShape):
        return f"SShape {_nums(t.a, t.b)}"
    if isinstance(t, ZShape):
        return f"ZShape {_nums(t.a, t.b)}"
    if isinstance(t, Constant):
        return f"Constant {_num(t.value)}"
    if isinstance(t, Linear):
        return f"Linear {_nums(*t.coefficients)}"
    raise ConfigError(f"term {t.name!r}: {type(t).__name__} cannot be written to .fll")


def _identifiers(names: list[str]) -> list[str]:
    """A distinct fuzzylite identifier for every name, in order (repeated names get a suffix:
    fuzzylite's rules address terms by name)."""
    out: list[str] = []
    used: set[str] = set()
    for n in names:
        ident = re.sub(r"\W", "_", n)
        if not re.match(r"[A-Za-z_]", ident):
            ident = "_" + ident
        base, k = ident, 1
        while ident in used:
            k += 1
            ident = f"{base}_{k}"
        used.add(ident)
        out.append(ident)
    return out


def to_fll(system: FuzzySystem, resolution: int = 10_000) -> str:
    """The ``.fll`` text of a system; ``resolution`` is fuzzylite's defuzzifier sample count."""
    if isinstance(resolution, bool) or not isinstance(resolution, int) or resolution < 2:
        raise ConfigError(f"to_fll.resolution = {resolution!r}: must be an integer >= 2")
    engine = re.sub(r"[^A-Za-z0-9_]", "_", system.name)
    all_vars = system.inputs + system.outputs
    variables = dict(zip((v.name for v in all_vars), _identifiers([v.name for v in all_vars]),
                         strict=True))
    terms = {v.name: _identifiers([t.name for t in v.terms]) for v in all_vars}
    sugeno = system.fis_type == "sugeno"
    lines = [f"Engine: {engine}"]
    for v in system.inputs:
        lines += [f"InputVariable: {variables[v.name]}", "  enabled: true",
                  f"  range: {_nums(v.lo, v.hi)}", "  lock-range: true"]
        lines += [f"  term: {terms[v.name][j]} {_term(t)}" for j, t in enumerate(v.terms)]
    defuzz = _DEFUZZ[str(system.defuzzification)]  # always set by FuzzySystem
    defuzz += " TakagiSugeno" if sugeno else f" {resolution}"
    for out_var in system.outputs:
        aggregation = "none" if sugeno else _SNORM[system.aggregation]
        lines += [f"OutputVariable: {variables[out_var.name]}", "  enabled: true",
                  f"  range: {_nums(out_var.lo, out_var.hi)}", "  lock-range: false",
                  f"  aggregation: {aggregation}", f"  defuzzifier: {defuzz}",
                  f"  default: {_num(out_var.default_value)}", "  lock-previous: false"]
        lines += [f"  term: {terms[out_var.name][j]} {_term(t)}"
                  for j, t in enumerate(out_var.terms)]
    lines += ["RuleBlock: rules", "  enabled: true",
              f"  conjunction: {_TNORM[system.and_method]}",
              f"  disjunction: {_SNORM[system.or_method]}",
              f"  implication: {'none' if sugeno else _TNORM[system.implication]}",
              "  activation: General"]
    names_in = [variables[v.name] for v in system.inputs]
    names_out = [variables[v.name] for v in system.outputs]
    for ante, cons, conn, weight in iter_rule_codes(system):
        premises = [f"{names_in[i]} is {'not ' if k < 0 else ''}"
                    f"{terms[system.inputs[i].name][abs(k) - 1]}"
                    for i, k in enumerate(ante) if k != 0]
        conclusions = [f"{names_out[o]} is {'not ' if k < 0 else ''}"
                       f"{terms[system.outputs[o].name][abs(k) - 1]}"
                       for o, k in enumerate(cons) if k != 0]
        w = "" if weight == 1.0 else f" with {weight!r}"
        lines.append(f"  rule: if {f' {conn} '.join(premises)} then "
                     f"{' and '.join(conclusions)}{w}")
    return "\n".join(lines) + "\n"


def write_fll(system: FuzzySystem, path: str | Path, resolution: int = 10_000) -> Path:
    """Write ``system`` to a fuzzylite ``.fll`` file (atomically); return the path."""
    return atomic_write_text(path, to_fll(system, resolution))
