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

import math
import re
from collections.abc import Callable
from pathlib import Path

from ..errors import ConfigError, FileFormatError
from ._io import atomic_write_text, quote_line, read_text
from .system import (
    FuzzySystem,
    InputVariable,
    OutputVariable,
    Rule,
    _activation_text,
    iter_rule_codes,
)
from .terms import (
    Arc,
    Bell,
    Binary,
    Concave,
    Constant,
    Cosine,
    DiffSigmoid,
    Discrete,
    Gaussian,
    Gaussian2,
    LeftShoulder,
    Linear,
    LinearS,
    LinearZ,
    PiShape,
    ProdSigmoid,
    Rectangle,
    RightShoulder,
    SemiEllipse,
    Sigmoid,
    Spike,
    SShape,
    Term,
    Trapezoid,
    Triangle,
    ZShape,
    ramp,
)

_TNORM = {"min": "Minimum", "prod": "AlgebraicProduct",
          "bounded_difference": "BoundedDifference", "drastic_product": "DrasticProduct",
          "einstein_product": "EinsteinProduct", "hamacher_product": "HamacherProduct",
          "nilpotent_minimum": "NilpotentMinimum"}
_SNORM = {"max": "Maximum", "probor": "AlgebraicSum", "sum": "UnboundedSum",
          "bounded_sum": "BoundedSum", "drastic_sum": "DrasticSum",
          "einstein_sum": "EinsteinSum", "hamacher_sum": "HamacherSum",
          "nilpotent_maximum": "NilpotentMaximum", "normalized_sum": "NormalizedSum"}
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
    if isinstance(t, Rectangle):
        return f"Rectangle {_nums(t.a, t.d)}"
    if isinstance(t, Binary):
        return f"Binary {_nums(t.start, t.direction)}"
    if isinstance(t, Spike):
        return f"Spike {_nums(t.center, t.width)}"
    if isinstance(t, Cosine):
        return f"Cosine {_nums(t.center, t.width)}"
    if isinstance(t, Concave):
        return f"Concave {_nums(t.inflection, t.end)}"
    if isinstance(t, SemiEllipse):
        return f"SemiEllipse {_nums(t.start, t.end)}"
    if isinstance(t, Arc):
        return f"Arc {_nums(t.start, t.end)}"
    if isinstance(t, Discrete):
        return f"Discrete {_nums(*t.params())}"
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


def _activation_fll(text: str) -> str:
    """fuzzylite's spelling of an activation method ("highest 2" -> "Highest 2")."""
    words = text.split()
    if words[0] in ("first", "last") and len(words) == 2:
        words.append("0.0")  # fuzzylite reads both parameters
    return " ".join([words[0].capitalize(), *words[1:]])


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
    lines = [f"Engine: {engine}"]
    for v in system.inputs:
        lines += [f"InputVariable: {variables[v.name]}", "  enabled: true",
                  f"  range: {_nums(v.lo, v.hi)}",
                  f"  lock-range: {'true' if v.clamp else 'false'}"]
        lines += [f"  term: {terms[v.name][j]} {_term(t)}" for j, t in enumerate(v.terms)]
    modes = system.output_modes()
    mamdani_defuzz = f"{_DEFUZZ[str(system.defuzzification)]} {resolution}"
    weighted = _DEFUZZ[str(system.level_defuzzification)]
    any_mamdani = False
    for out_var in system.outputs:
        mode = modes[out_var.name]
        if mode == "sugeno":
            aggregation, defuzz = "none", f"{weighted} TakagiSugeno"
        elif mode == "tsukamoto":
            aggregation, defuzz = "none", f"{weighted} Tsukamoto"
        else:
            any_mamdani = True
            aggregation, defuzz = _SNORM[system.aggregation], mamdani_defuzz
        lines += [f"OutputVariable: {variables[out_var.name]}", "  enabled: true",
                  f"  range: {_nums(out_var.lo, out_var.hi)}", "  lock-range: false",
                  f"  aggregation: {aggregation}", f"  defuzzifier: {defuzz}",
                  f"  default: {_num(out_var.default_value)}", "  lock-previous: false"]
        lines += [f"  term: {terms[out_var.name][j]} {_term(t)}"
                  for j, t in enumerate(out_var.terms)]
    lines += ["RuleBlock: rules", "  enabled: true",
              f"  conjunction: {_TNORM[system.and_method]}",
              f"  disjunction: {_SNORM[system.or_method]}",
              f"  implication: {_TNORM[system.implication] if any_mamdani else 'none'}",
              f"  activation: {_activation_fll(system.activation)}"]
    names_in = [variables[v.name] for v in system.inputs]
    names_out = [variables[v.name] for v in system.outputs]
    for ante, cons, conn, weight in iter_rule_codes(system):
        if any(k < 0 for k in cons):
            raise ConfigError(f"FuzzySystem({system.name!r}): a negated conclusion (MATLAB's "
                              "complement 1 - mu of the output term) has no .fll form "
                              "(fuzzylite's 'is not' negates the firing strength instead)")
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


# --- reading ----------------------------------------------------------------------------------
_SECTIONS = ("Engine", "InputVariable", "OutputVariable", "RuleBlock")
_KEYS = {
    "Engine": {"description"},
    "InputVariable": {"description", "enabled", "range", "lock-range", "term"},
    "OutputVariable": {"description", "enabled", "range", "lock-range", "aggregation",
                       "defuzzifier", "default", "lock-previous", "lock-valid", "term"},
    "RuleBlock": {"description", "enabled", "conjunction", "disjunction", "implication",
                  "activation", "rule"},
}
_TNORM_NAMES = {v: k for k, v in _TNORM.items()}
_SNORM_NAMES = {v: k for k, v in _SNORM.items()}
_INTEGRAL = {"Centroid": "centroid", "Bisector": "bisector", "MeanOfMaximum": "mom",
             "SmallestOfMaximum": "som", "LargestOfMaximum": "lom"}
_WEIGHTED = {"WeightedAverage": "wtaver", "WeightedSum": "wtsum"}
_HEDGES = ("very", "somewhat", "seldom", "extremely", "any")
_ACTIVATIONS = {"General": "general", "First": "first", "Last": "last", "Highest": "highest",
                "Lowest": "lowest", "Proportional": "proportional", "Threshold": "threshold"}


def _fll_term(name: str, kind: str, p: list[float], n_inputs: int
              ) -> tuple[Term | None, str]:
    """A fuzzysmc term from a fuzzylite term line, or (None, why not)."""
    arity = {"Triangle": 3, "Trapezoid": 4, "Rectangle": 2, "Gaussian": 2,
             "GaussianProduct": 4, "Bell": 3, "PiShape": 4, "SShape": 2, "ZShape": 2,
             "Sigmoid": 2, "SigmoidDifference": 4, "SigmoidProduct": 4, "Ramp": 2, "Binary": 2,
             "Spike": 2, "Cosine": 2, "Concave": 2, "SemiEllipse": 2, "Arc": 2, "Constant": 1}
    if kind == "Linear":
        if len(p) != n_inputs + 1:
            return None, (f"Linear needs {n_inputs + 1} coefficients (one per input, then the "
                          f"constant), got {len(p)}")
        return Linear(name, tuple(p)), ""
    if kind == "Discrete":
        if len(p) % 2 == 1:
            if p[-1] != 1.0:
                return None, f"Discrete height {p[-1]!r}: only height 1 is supported"
            p = p[:-1]
        try:
            return Discrete(name, tuple(zip(p[0::2], p[1::2], strict=True))), ""
        except ConfigError as exc:
            return None, str(exc)
    if kind == "Function":
        return None, "fuzzylite's Function term (a formula) is not supported"
    if kind not in arity:
        return None, f"unknown term type {kind!r}"
    n = arity[kind]
    if len(p) not in (n, n + 1):
        return None, f"{kind} needs {n} parameters (and an optional height), got {len(p)}"
    if len(p) == n + 1 and p[n] != 1.0:
        return None, f"{kind} height {p[n]!r}: only height 1 is supported"
    builders = {
        "Triangle": lambda: Triangle(name, p[0], p[1], p[2]),
        "Trapezoid": lambda: Trapezoid(name, p[0], p[1], p[2], p[3]),
        "Rectangle": lambda: Rectangle(name, p[0], p[1]),
        "Gaussian": lambda: Gaussian(name, p[0], p[1]),
        "GaussianProduct": lambda: Gaussian2(name, p[1], p[0], p[3], p[2]),
        "Bell": lambda: Bell(name, p[1], p[2], p[0]),
        "PiShape": lambda: PiShape(name, p[0], p[1], p[2], p[3]),
        "SShape": lambda: SShape(name, p[0], p[1]),
        "ZShape": lambda: ZShape(name, p[0], p[1]),
        "Sigmoid": lambda: Sigmoid(name, p[1], p[0]),
        "SigmoidDifference": lambda: DiffSigmoid(name, p[1], p[0], p[2], p[3]),
        "SigmoidProduct": lambda: ProdSigmoid(name, p[1], p[0], p[2], p[3]),
        "Ramp": lambda: ramp(name, p[0], p[1]),
        "Binary": lambda: Binary(name, p[0], p[1]),
        "Spike": lambda: Spike(name, p[0], p[1]),
        "Cosine": lambda: Cosine(name, p[0], p[1]),
        "Concave": lambda: Concave(name, p[0], p[1]),
        "SemiEllipse": lambda: SemiEllipse(name, p[0], p[1]),
        "Arc": lambda: Arc(name, p[0], p[1]),
        "Constant": lambda: Constant(name, p[0]),
    }
    try:
        return builders[kind](), ""
    except ConfigError as exc:
        return None, str(exc)


def from_fll(text: str, source: str = "<string>") -> FuzzySystem:
    """Parse fuzzylite ``.fll`` text (the FuzzyLite Language) into a :class:`FuzzySystem`;
    ``source`` names the file in error messages. Every construct fuzzysmc cannot reproduce
    exactly is one :class:`FileFormatError` naming the file, the line and the construct."""

    def fail(line: int, msg: str) -> FileFormatError:
        return FileFormatError(f"{source}, line {line}: {msg}")

    if text.startswith("\ufeff"):
        text = text[1:]
    if "\x00" in text:
        raise FileFormatError(f"{source}: not a text file (contains NUL bytes)")
    blocks: list[tuple[str, str, int, list[tuple[int, str, str]]]] = []
    for n, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        key, colon, value = line.partition(":")
        key, value = key.strip(), value.strip()
        if not colon:
            raise fail(n, f"expected 'key: value', got {quote_line(line)}")
        if key in _SECTIONS:
            blocks.append((key, value, n, []))
            continue
        if not blocks:
            raise fail(n, f"expected Engine:, InputVariable:, OutputVariable: or RuleBlock:, "
                          f"got {quote_line(line)}")
        section = blocks[-1][0]
        if key not in _KEYS[section]:
            raise fail(n, f"unknown key {quote_line(key)} in {section} (known: "
                          f"{', '.join(sorted(_KEYS[section]))})")
        blocks[-1][3].append((n, key, value))
    if not blocks:
        raise FileFormatError(f"{source}: empty file (no Engine, variables or rules)")

    def number(n: int, what: str, v: str) -> float:
        try:
            return float(v)
        except ValueError:
            raise fail(n, f"{what} {quote_line(v)}: expected a number") from None

    def boolean(n: int, key: str, v: str) -> bool:
        if v not in ("true", "false"):
            raise fail(n, f"{key}: {quote_line(v)}: expected true or false")
        return v == "true"

    name = "fis"
    n_inputs = sum(1 for b in blocks if b[0] == "InputVariable")
    inputs: list[InputVariable] = []
    outputs: list[OutputVariable] = []
    out_kind: list[tuple[int, str, str, str]] = []  # (line, kind, aggregation, defuzz)
    norms: dict[str, tuple[int, str]] = {}
    rule_lines: list[tuple[int, str]] = []
    grouped: list[tuple[int, str, str]] = []  # weighted outputs with an aggregation
    activations: list[tuple[int, str]] = []
    for section, value, n0, items in blocks:
        if section == "Engine":
            name = value or "fis"
            continue
        if section == "RuleBlock":
            for n, key, v in items:
                if key == "enabled" and not boolean(n, key, v):
                    raise fail(n, "a disabled rule block is not supported")
                if key == "activation":
                    words = v.split()
                    if not words or words[0] not in _ACTIVATIONS:
                        raise fail(n, f"activation: {quote_line(v)}: unknown activation method "
                                      f"(known: {', '.join(_ACTIVATIONS)})")
                    text_ = " ".join([_ACTIVATIONS[words[0]], *words[1:]])
                    try:
                        text_ = _activation_text("activation", text_)
                    except ConfigError as exc:
                        raise fail(n, f"activation: {quote_line(v)}: {exc}") from None
                    activations.append((n, text_))
                if key in ("conjunction", "disjunction", "implication") and v not in (
                        "none", ""):
                    table = _SNORM_NAMES if key == "disjunction" else _TNORM_NAMES
                    if v not in table:
                        raise fail(n, f"{key}: {quote_line(v)}: unknown operator (known: "
                                      f"{', '.join(table)})")
                    if key in norms and norms[key][1] != table[v]:
                        raise fail(n, f"{key}: {v} differs from line {norms[key][0]}: rule "
                                      "blocks with different operators are not supported")
                    norms[key] = (n, table[v])
                if key == "rule":
                    rule_lines.append((n, v))
            continue
        vname = value
        rng: tuple[float, float] | None = None
        terms: list[Term] = []
        clamp = False
        default = math.nan
        aggregation = defuzz = ""
        for n, key, v in items:
            if key == "enabled" and not boolean(n, key, v):
                raise fail(n, f"{section} {vname!r}: a disabled variable is not supported")
            elif key == "range":
                parts = v.split()
                if len(parts) != 2:
                    raise fail(n, f"range: {quote_line(v)}: expected two numbers")
                rng = (number(n, "range", parts[0]), number(n, "range", parts[1]))
            elif key == "lock-range":
                clamp = boolean(n, key, v)
                if clamp and section == "OutputVariable":
                    raise fail(n, f"OutputVariable {vname!r}: lock-range: true (clipping the "
                                  "output to its range) is not supported")
            elif key in ("lock-previous", "lock-valid") and boolean(n, key, v):
                raise fail(n, f"OutputVariable {vname!r}: {key}: true (the previous value "
                              "when nothing fires: state between evaluations) is not supported")
            elif key == "default":
                default = number(n, "default", v)
            elif key == "aggregation":
                if v != "none" and v not in _SNORM_NAMES:
                    raise fail(n, f"aggregation: {quote_line(v)}: unknown operator")
                aggregation = v
            elif key == "defuzzifier":
                defuzz = v
                kind = v.split()[0] if v.split() else ""
                if kind not in _INTEGRAL and kind not in _WEIGHTED:
                    raise fail(n, f"defuzzifier: {quote_line(v)}: unknown defuzzifier (known: "
                                  f"{', '.join([*_INTEGRAL, *_WEIGHTED])})")
            elif key == "term":
                parts = v.split()
                if len(parts) < 2:
                    raise fail(n, f"term: {quote_line(v)}: expected 'name Type parameters'")
                if parts[1] == "Function":
                    raise fail(n, f"term {parts[0]!r}: fuzzylite's {parts[1]} term is not "
                                  "supported")
                params = [number(n, f"term {parts[0]}", x) for x in parts[2:]]
                term, why = _fll_term(parts[0], parts[1], params, n_inputs)
                if term is None:
                    raise fail(n, f"term {parts[0]!r}: {why}")
                terms.append(term)
        if rng is None:
            raise fail(n0, f"{section} {vname!r} has no range")
        try:
            if section == "InputVariable":
                inputs.append(InputVariable(vname, rng, tuple(terms), clamp=clamp))
            else:
                outputs.append(OutputVariable(vname, rng, tuple(terms), default=default))
        except ConfigError as exc:
            raise fail(n0, str(exc)) from None
        if section == "OutputVariable":
            kind = defuzz.split()[0] if defuzz else ""
            if not kind:
                raise fail(n0, f"OutputVariable {vname!r} has no defuzzifier")
            if kind in _WEIGHTED:
                sub = defuzz.split()[1] if len(defuzz.split()) > 1 else "Automatic"
                level = all(t.sugeno for t in terms)
                out = "sugeno" if level else "tsukamoto"
                if sub == "Tsukamoto" and level or sub == "TakagiSugeno" and not level:
                    raise fail(n0, f"OutputVariable {vname!r}: defuzzifier {defuzz} does not "
                                   "match its terms")
                if aggregation not in ("none", "", "UnboundedSum"):
                    grouped.append((n0, vname, aggregation))
                out_kind.append((n0, out, "", _WEIGHTED[kind]))
            else:
                if aggregation in ("none", ""):
                    raise fail(n0, f"OutputVariable {vname!r}: {kind} needs an aggregation")
                out_kind.append((n0, "mamdani", _SNORM_NAMES[aggregation], _INTEGRAL[kind]))
    kinds = {k for _, k, _, _ in out_kind}
    if not outputs:
        raise FileFormatError(f"{source}: no OutputVariable")
    if kinds == {"mamdani"}:
        fis_type = "mamdani"
    elif kinds == {"sugeno"}:
        fis_type = "sugeno"
    elif kinds == {"tsukamoto"}:
        fis_type = "tsukamoto"
    elif kinds == {"mamdani", "sugeno"}:
        fis_type = "hybrid"
    else:
        raise fail(out_kind[-1][0], f"outputs of kinds {sorted(kinds)} in one system are not "
                                    "supported (hybrid: Mamdani and Takagi-Sugeno outputs)")
    options: dict[str, str] = {}
    for group in ("mamdani", "weighted"):
        members = [(n, a, d) for n, k, a, d in out_kind
                   if (k == "mamdani") == (group == "mamdani")]
        for n, a, d in members[1:]:
            if (a, d) != members[0][1:]:
                raise fail(n, "outputs with different aggregations or defuzzifiers are not "
                              f"supported (this one: {a or 'none'} / {d}; first: "
                              f"{members[0][1] or 'none'} / {members[0][2]})")
        if members and group == "mamdani":
            options["aggregation"] = members[0][1]
            options["defuzzification"] = members[0][2]
        elif members:
            key = "level_defuzzification" if fis_type == "hybrid" else "defuzzification"
            options[key] = members[0][2]
    methods = {a for _, a in activations}
    n_blocks = sum(1 for b in blocks if b[0] == "RuleBlock")
    if methods - {"general"}:
        if n_blocks > 1:
            raise fail(activations[-1][0], "an activation method other than General acts on "
                                           "its own rule block; several blocks with one are "
                                           "not supported")
        options["activation"] = activations[-1][1]
    for key, field in (("conjunction", "and_method"), ("disjunction", "or_method"),
                       ("implication", "implication")):
        if key in norms:
            options[field] = norms[key][1]
    if "implication" not in norms and "mamdani" in kinds:
        raise FileFormatError(f"{source}: the Mamdani outputs need an implication operator "
                              "in a RuleBlock")
    rules = [_fll_rule(n, text_, inputs, outputs, fail) for n, text_ in rule_lines]
    if not rules:
        raise FileFormatError(f"{source}: no rules")
    for n0, vname, aggregation in grouped:
        # fuzzylite merges the strengths of the rules concluding one term with the output's
        # aggregation before weighting; fuzzysmc sums w z over rules. They agree when no term
        # is concluded twice.
        concluded = [dict(r.conclusions)[vname] for r in rules if vname in dict(r.conclusions)]
        if len(set(concluded)) != len(concluded):
            raise fail(n0, f"OutputVariable {vname!r}: aggregation {aggregation} with a "
                           "weighted defuzzifier merges the rules that conclude the same term "
                           "(fuzzylite's grouping), which is not supported; use none")
    try:
        return FuzzySystem(tuple(inputs), tuple(outputs), tuple(rules), name=name,
                           fis_type=fis_type, **options)  # type: ignore[arg-type]
    except ConfigError as exc:
        raise FileFormatError(f"{source}: {exc}") from None


def _fll_rule(n: int, text: str, inputs: list[InputVariable], outputs: list[OutputVariable],
              fail: Callable[[int, str], FileFormatError]) -> Rule:
    """One fuzzylite rule; a repeated term name binds to the last term of that name
    (pyfuzzylite's lookup)."""
    m = re.match(r"^if\s+(.+?)\s+then\s+(.+?)(?:\s+with\s+(\S+))?$", text)
    if not m:
        raise fail(n, f"rule {quote_line(text)}: expected 'if ... then ... [with w]'")
    if "(" in text or ")" in text:
        raise fail(n, f"rule {quote_line(text)}: parentheses are not supported (one "
                      "connective per rule)")
    connectives = {w for w in m.group(1).split() if w in ("and", "or")}
    if len(connectives) > 1:
        raise fail(n, f"rule {quote_line(text)}: mixes 'and' and 'or' (one connective per "
                      "rule)")
    by_name = {v.name: v for v in [*inputs, *outputs]}

    def clauses(part: str, where: list[InputVariable] | list[OutputVariable], joiner: str
                ) -> dict[str, str]:
        out: dict[str, str] = {}
        for clause in re.split(rf"\s+(?:{joiner})\s+", part):
            toks = clause.split()
            if len(toks) < 3 or toks[1] != "is":
                raise fail(n, f"rule {quote_line(text)}: cannot read {quote_line(clause)}")
            var, mods, term = toks[0], toks[2:-1], toks[-1]
            hedges = [t for t in mods if t != "not"]
            if hedges or term in _HEDGES:
                raise fail(n, f"rule {quote_line(text)}: fuzzylite's hedge "
                              f"{(hedges or [term])[0]!r} is not supported")
            if var not in by_name or by_name[var] not in where:
                chained = var in by_name and where is inputs
                raise fail(n, f"rule {quote_line(text)}: "
                              + (f"output {var!r} used as a premise (chained rules) is not "
                                 "supported" if chained else
                                 f"unknown {'input' if where is inputs else 'output'} "
                                 f"variable {var!r}"))
            v = by_name[var]
            hits = [i for i, t in enumerate(v.terms) if t.name == term]
            if not hits:
                raise fail(n, f"rule {quote_line(text)}: variable {var!r} has no term {term!r}")
            if mods and where is outputs:
                raise fail(n, f"rule {quote_line(text)}: 'not' in a conclusion (fuzzylite "
                              "negates the firing strength) is not supported")
            if var in out:
                raise fail(n, f"rule {quote_line(text)}: variable {var!r} appears twice")
            # A repeated name binds to the last term of that name, as pyfuzzylite 8 does (its
            # reference outputs agree; the C++ fuzzylite 6 takes the first).
            out[var] = ("not " if len(mods) % 2 else "") + v.term_ref(hits[-1])
        return out

    ante = clauses(m.group(1), inputs, "and|or")
    cons = clauses(m.group(2), outputs, "and")
    weight = 1.0
    if m.group(3) is not None:
        try:
            weight = float(m.group(3))
        except ValueError:
            raise fail(n, f"rule {quote_line(text)}: weight {m.group(3)!r} is not a number"
                       ) from None
    try:
        return Rule(ante, cons, connective=connectives.pop() if connectives else "and",
                    weight=weight)
    except ConfigError as exc:
        raise fail(n, str(exc)) from None


def read_fll(path: str | Path) -> FuzzySystem:
    """Read a fuzzylite ``.fll`` file into a :class:`FuzzySystem` (see :func:`from_fll`)."""
    p = Path(path)
    return from_fll(read_text(p), source=str(p))
