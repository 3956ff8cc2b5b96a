"""Read and write MATLAB Fuzzy Logic Toolbox ``.fis`` files (Mamdani and Sugeno systems).

Supported: ``Type='mamdani'`` and ``'sugeno'``; every built-in membership function (``trimf``,
``trapmf``, ``gaussmf``, ``gauss2mf``, ``gbellmf``, ``sigmf``, ``dsigmf``, ``psigmf``, ``pimf``,
``smf``, ``zmf``, ``linsmf``, ``linzmf``) and the Sugeno output levels ``constant`` and
``linear``; ``AndMethod`` min / prod, ``OrMethod`` max / probor, ``ImpMethod`` min / prod,
``AggMethod`` max / sum / probor, ``DefuzzMethod`` centroid / bisector / mom / som / lom (Mamdani)
or wtaver / wtsum (Sugeno); rules with weights, ``not`` (negative indices), don't-care (0) and
connective 1 (and) / 2 (or). Files of old and new MATLAB releases are read: with or without
``Version``, names with spaces or parentheses inside the quotes, ``%`` comments, CRLF line ends
and a UTF-8 byte-order mark. The file is parsed as plain text (nothing in it is ever executed);
anything else (unknown keys or sections, wrong parameter counts, a rule naming a term that does
not exist, ``NumRules`` that disagrees with the rules) is one :class:`fuzzysmc.FileFormatError`
naming the file, the line and what is wrong.

Numbers are written with ``repr`` (shortest round-trip form), so writing and reading a system
gives back the same numbers and the same outputs. Left and right shoulders have no shape in old
MATLAB releases; they are written as ``trapmf`` with their open side moved one range width beyond
the range, which gives identical memberships inside the range (inputs are clamped to it,
outputs integrated over it).
"""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

from ..errors import ConfigError, FileFormatError
from . import inference as _inf
from ._io import atomic_write_text, quote_line, read_text
from .system import FuzzySystem, InputVariable, OutputVariable, Rule, iter_rule_codes
from .terms import (
    MATLAB_TERMS,
    Binary,
    Concave,
    Cosine,
    Discrete,
    LeftShoulder,
    Rectangle,
    RightShoulder,
    Spike,
    Term,
    _FuzzyliteShape,
    ramp,
)

_SECTION = re.compile(r"^\[([^\]]*)\]$")
_SECTION_NAME = re.compile(r"^(System|Input[1-9]\d*|Output[1-9]\d*|Rules)$")
_KEYVAL = re.compile(r"^(\w+)\s*=\s*(.*)$")
_MF = re.compile(r"^'([^']*)'\s*:\s*'(\w+)'\s*,\s*\[([^\]]*)\]$")
# A rule line: "i1 i2 ..., o1 o2 ... (weight) : connective", every field a number (other
# tools write 1.000); MATLAB reads the line as numbers, so the punctuation is optional.
_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_RULE = re.compile(rf"^((?:{_NUMBER}\s*)+),\s*((?:{_NUMBER}\s*)+)\(\s*({_NUMBER})\s*\)\s*:"
                   rf"\s*({_NUMBER})$")
_RULE_BARE = re.compile(rf"^(?:{_NUMBER}\s+)*{_NUMBER}$")


def _rule_numbers(line: str) -> list[float] | None:
    """The numbers of a rule line (inputs, outputs, weight, connective), or None if it is not
    one: the canonical ``1 2, 1 (1) : 1`` form or the bare numbers of old files."""
    m = _RULE.match(line)
    if m:
        return ([float(x) for x in m.group(1).split()] + [float(x) for x in m.group(2).split()]
                + [float(m.group(3)), float(m.group(4))])
    if _RULE_BARE.match(line):
        return [float(x) for x in line.split()]
    return None

_SYSTEM_KEYS = {"Name", "Type", "Version", "NumInputs", "NumOutputs", "NumRules", "AndMethod",
                "OrMethod", "ImpMethod", "AggMethod", "DefuzzMethod"}
_VARIABLE_KEYS = {"Name", "Range", "NumMFs"}
# Older fuzzylite releases write these two into [OutputN] (the value when nothing fires and
# "lock the previous value").
_OUTPUT_KEYS = _VARIABLE_KEYS | {"Default", "Lock"}
_FIS_METHODS = {
    "AndMethod": "and_method",
    "OrMethod": "or_method",
    "ImpMethod": "implication",
    "AggMethod": "aggregation",
    "DefuzzMethod": "defuzzification",
}
# MATLAB's operators first, then fuzzylite's names for its others (its .fis extension).
_CHOICES = {
    "and_method": tuple(_inf.TNORM_CODES),
    "or_method": tuple(_inf.OR_CODES),
    "implication": tuple(_inf.TNORM_CODES),
    "aggregation": tuple(_inf.AGGREGATION_CODES),
}
_INTEGRAL = ("centroid", "bisector", "mom", "som", "lom")
_WEIGHTED = ("wtaver", "wtsum")
_DEFUZZ = {"mamdani": _INTEGRAL, "sugeno": _WEIGHTED, "tsukamoto": _WEIGHTED,
           "hybrid": _INTEGRAL + _WEIGHTED}
#: fuzzylite's names for its own terms in the .fis files it writes: name -> (count, builder).
FUZZYLITE_FIS_TERMS: dict[str, tuple[int, Callable[[str, tuple[float, ...]], Term]]] = {
    "rectmf": (2, lambda n, p: Rectangle(n, p[0], p[1])),
    "rampmf": (2, lambda n, p: ramp(n, p[0], p[1])),
    "binarymf": (2, lambda n, p: Binary(n, p[0], p[1])),
    "spikemf": (2, lambda n, p: Spike(n, p[0], p[1])),
    "cosinemf": (2, lambda n, p: Cosine(n, p[0], p[1])),
    "concavemf": (2, lambda n, p: Concave(n, p[0], p[1])),
}
# fuzzylite writes a hedge into a rule index as a fraction added to it.
_HEDGE_FRACTIONS = {0.2: "very", 0.3: "extremely", 0.05: "somewhat", 0.01: "seldom", 0.99: "any"}
# ... and, in fuzzylite 6, binarymf with its closing quote missing.
_MF_BINARY_BUG = re.compile(r"^'([^']*)'\s*:\s*'(binarymf)\s*,\s*\[([^\]]*)\]$")


def _num(v: float) -> str:
    return repr(float(v))


def _mf_text(term: Term, lo: float, hi: float, fuzzylite: bool = False) -> str:
    if fuzzylite and isinstance(term, LeftShoulder | RightShoulder):
        # A Tsukamoto term must stay a ramp (fuzzylite's rampmf), not become a trapezoid.
        start, end = (term.a, term.b) if isinstance(term, RightShoulder) else (term.b, term.a)
        return f"'{term.name}':'rampmf',[{_num(start)} {_num(end)}]"
    if isinstance(term, Discrete):
        p = " ".join(_num(v) for v in term.params())
        return f"'{term.name}':'discretemf',[{p}]"
    if isinstance(term, _FuzzyliteShape) and term.fis_name:
        p = " ".join(_num(v) for v in term.params())
        return f"'{term.name}':'{term.fis_name}',[{p}]"
    if term.matlab_type:
        p = " ".join(_num(v) for v in term.matlab_params())
        return f"'{term.name}':'{term.matlab_type}',[{p}]"
    width = hi - lo
    if isinstance(term, LeftShoulder):
        foot = min(term.a, lo) - width
        p = " ".join(_num(v) for v in (foot, foot, term.a, term.b))
        return f"'{term.name}':'trapmf',[{p}]"
    if isinstance(term, RightShoulder):
        foot = max(term.b, hi) + width
        p = " ".join(_num(v) for v in (term.a, term.b, foot, foot))
        return f"'{term.name}':'trapmf',[{p}]"
    raise ConfigError(f"term {term.name!r}: {type(term).__name__} has no .fis form (MATLAB's or "
                      "fuzzylite's); write a .fll file")


def to_fis(system: FuzzySystem) -> str:
    """The ``.fis`` text of a system."""
    if system.activation != "general":
        raise ConfigError(f"FuzzySystem({system.name!r}): activation {system.activation!r} "
                          "has no .fis form (write a .fll file)")
    lines = [
        "[System]",
        f"Name='{system.name}'",
        f"Type='{system.fis_type}'",
        "Version=2.0",
        f"NumInputs={len(system.inputs)}",
        f"NumOutputs={len(system.outputs)}",
        f"NumRules={len(system.rules)}",
        f"AndMethod='{system.and_method}'",
        f"OrMethod='{system.or_method}'",
        f"ImpMethod='{system.implication}'",
        f"AggMethod='{system.aggregation}'",
        f"DefuzzMethod='{system.defuzzification}'",
    ]
    for kind, variables in (("Input", system.inputs), ("Output", system.outputs)):
        for i, v in enumerate(variables, start=1):
            lines += ["", f"[{kind}{i}]", f"Name='{v.name}'",
                      f"Range=[{_num(v.lo)} {_num(v.hi)}]", f"NumMFs={len(v.terms)}"]
            lines += [f"MF{j}={_mf_text(t, v.lo, v.hi, system.fis_type == 'tsukamoto')}"
                      for j, t in enumerate(v.terms, start=1)]
    lines += ["", "[Rules]"]
    for ante, cons, conn, weight in iter_rule_codes(system):
        lines.append(f"{' '.join(map(str, ante))}, {' '.join(map(str, cons))} "
                     f"({_num(weight)}) : {1 if conn == 'and' else 2}")
    return "\n".join(lines) + "\n"


def write_fis(system: FuzzySystem, path: str | Path) -> Path:
    """Write ``system`` to a MATLAB ``.fis`` file (atomically); return the path."""
    return atomic_write_text(path, to_fis(system))


def from_fis(text: str, source: str = "<string>") -> FuzzySystem:
    """Parse ``.fis`` text; ``source`` names the file in error messages."""

    def fail(line: int, msg: str) -> FileFormatError:
        return FileFormatError(f"{source}, line {line}: {msg}")

    if text.startswith("\ufeff"):
        text = text[1:]
    if "\x00" in text:
        raise FileFormatError(f"{source}: not a text file (contains NUL bytes)")
    sections: dict[str, dict[str, tuple[int, str]]] = {}
    section_line: dict[str, int] = {}
    rule_lines: list[tuple[int, str]] = []
    current: str | None = None
    last_line = 0
    for n, raw in enumerate(text.splitlines(), start=1):
        last_line = n
        line = raw.strip()
        if not line or line.startswith(("%", "#")):
            continue
        m = _SECTION.match(line)
        if m:
            name = m.group(1).strip()
            if not _SECTION_NAME.match(name):
                raise fail(n, f"unknown section [{quote_line(name)}] (expected [System], "
                              "[InputN], [OutputN] or [Rules])")
            if name in sections:
                raise fail(n, f"section [{name}] appears twice")
            current = name
            sections[name] = {}
            section_line[name] = n
            continue
        if current is None:
            raise fail(n, f"expected a section header such as [System], got {quote_line(line)}")
        if current == "Rules":
            rule_lines.append((n, line))
            continue
        kv = _KEYVAL.match(line)
        if not kv:
            raise fail(n, f"expected Key=value in [{current}], got {quote_line(line)}")
        key, val = kv.group(1), kv.group(2).strip()
        known = (_SYSTEM_KEYS if current == "System" else
                 _OUTPUT_KEYS if current.startswith("Output") else _VARIABLE_KEYS)
        if key not in known and not (current != "System" and re.fullmatch(r"MF[1-9]\d*", key)):
            raise fail(n, f"unknown key {quote_line(key)} in [{current}] (known: "
                          f"{', '.join(sorted(known))}{', MF1..' if current != 'System' else ''})")
        if key in sections[current] and current != "System":
            raise fail(n, f"key {key!r} appears twice in [{current}] (first on line "
                          f"{sections[current][key][0]})")
        # [System]: MATLAB's readfis evaluates each line, so a repeated key takes the last value.
        sections[current][key] = (n, val)
    end = max(last_line, 1)

    def get(sec: str, key: str) -> tuple[int, str]:
        if key not in sections[sec]:
            raise fail(section_line.get(sec, end), f"section [{sec}] has no {key}= "
                       f"(file truncated?)" if sec in sections else f"missing section [{sec}]")
        return sections[sec][key]

    def string(sec: str, key: str) -> tuple[int, str]:
        n, v = get(sec, key)
        if len(v) < 2 or v[0] != "'" or v[-1] != "'" or "'" in v[1:-1]:
            raise fail(n, f"{key}={quote_line(v)}: expected a quoted string")
        return n, v[1:-1]

    def integer(sec: str, key: str) -> tuple[int, int]:
        n, v = get(sec, key)
        if not re.fullmatch(r"\d{1,6}", v):
            raise fail(n, f"{key}={quote_line(v)}: expected a non-negative integer")
        return n, int(v)

    def numbers(n: int, what: str, v: str) -> list[float]:
        try:
            return [float(x) for x in v.replace(",", " ").split()]
        except ValueError:
            raise fail(n, f"{what}=[{quote_line(v)}]: expected numbers") from None

    if "System" not in sections:
        raise fail(1, "missing section [System]")
    n, fis_type = string("System", "Type")
    fis_type = fis_type.lower()
    if fis_type not in ("mamdani", "sugeno", "tsukamoto", "hybrid"):
        hint = {"inversetsukamoto": "fuzzylite's inverse Tsukamoto systems are not supported",
                "type-2": "interval type-2 systems are not supported",
                "mamdanitype2": "interval type-2 systems are not supported",
                "sugenotype2": "interval type-2 systems are not supported"}.get(
                    fis_type.replace(" ", ""), "unknown system type")
        raise fail(n, f"Type={quote_line(fis_type)}: expected 'mamdani' or 'sugeno' (or "
                      f"fuzzylite's 'tsukamoto', 'hybrid'): {hint}")
    _, name = string("System", "Name")
    options: dict[str, str] = {}
    for key, field in _FIS_METHODS.items():
        if key not in sections["System"]:
            continue  # MATLAB's defaults = ours
        n, val = string("System", key)
        allowed = _DEFUZZ[fis_type] if field == "defuzzification" else _CHOICES[field]
        if val not in allowed:
            raise fail(n, f"{key}={quote_line(val)}: not supported for a {fis_type} system "
                          f"(use one of {', '.join(allowed)})")
        if fis_type in ("sugeno", "tsukamoto") and field in ("implication", "aggregation"):
            continue  # MATLAB ignores them for Sugeno systems (product and sum by definition)
        if fis_type == "hybrid" and field == "defuzzification" and val in _WEIGHTED:
            field = "level_defuzzification"  # fuzzylite writes the first output's defuzzifier
        options[field] = val

    _, n_inputs = integer("System", "NumInputs")

    def variables(kind: str) -> list[InputVariable] | list[OutputVariable]:
        key = "NumInputs" if kind == "Input" else "NumOutputs"
        n_count, count = integer("System", key)
        found = sorted(int(s[len(kind):]) for s in sections if s.startswith(kind))
        if found != list(range(1, count + 1)):
            raise fail(n_count, f"{key}={count} but the file has sections "
                                f"{[f'{kind}{i}' for i in found] or 'none'}")
        out: list = []
        for i in range(1, count + 1):
            sec = f"{kind}{i}"
            n_name, vname = string(sec, "Name")
            n_range, rng = get(sec, "Range")
            if not (rng.startswith("[") and rng.endswith("]")):
                raise fail(n_range, f"Range={quote_line(rng)}: expected [lo hi]")
            bounds = numbers(n_range, "Range", rng[1:-1])
            if len(bounds) != 2:
                raise fail(n_range, f"Range={quote_line(rng)}: expected two numbers")
            n_mfs, n_terms = integer(sec, "NumMFs")
            if n_terms == 0 and kind == "Output":
                raise fail(n_mfs, f"[{sec}] NumMFs=0: an output needs at least one term")
            terms: list[Term] = []
            for j in range(1, n_terms + 1):
                n_mf, mf = get(sec, f"MF{j}")
                m = _MF.match(mf) or _MF_BINARY_BUG.match(mf)
                if not m:
                    raise fail(n_mf, f"MF{j}={quote_line(mf)}: expected 'name':'type',[params]")
                tname, ttype, raw = m.group(1), m.group(2), m.group(3)
                p = numbers(n_mf, f"MF{j}", raw)
                if ttype == "function":
                    raise fail(n_mf, f"MF{j} type 'function': fuzzylite's Function term (a "
                                     "formula) is not supported")
                if ttype == "discretemf":
                    pairs = numbers(n_mf, f"MF{j}", raw)
                    if len(pairs) < 4 or len(pairs) % 2:
                        raise fail(n_mf, f"MF{j} 'discretemf' needs x y pairs (at least two), "
                                         f"got {len(pairs)} numbers")
                    try:
                        terms.append(Discrete(tname, tuple(zip(pairs[0::2], pairs[1::2],
                                                                strict=True))))
                    except ConfigError as exc:
                        raise fail(n_mf, f"MF{j}: {exc}") from None
                    continue
                if ttype not in MATLAB_TERMS and ttype not in FUZZYLITE_FIS_TERMS:
                    raise fail(n_mf, f"MF{j} type {quote_line(ttype)} is not a MATLAB "
                                     f"membership function (known: {', '.join(MATLAB_TERMS)}; "
                                     f"fuzzylite's {', '.join(FUZZYLITE_FIS_TERMS)})")
                count_p, build = (MATLAB_TERMS.get(ttype) or FUZZYLITE_FIS_TERMS[ttype])
                if kind == "Input" and ttype in ("constant", "linear"):
                    raise fail(n_mf, f"MF{j} '{ttype}' is a Sugeno output level, not allowed "
                                     "on an input")
                level = ttype in ("constant", "linear")
                if kind == "Output" and fis_type != "hybrid" and (fis_type == "sugeno") != level:
                    raise fail(n_mf, f"MF{j} '{ttype}' on an output of a {fis_type} system "
                                     "(Sugeno outputs take constant or linear, Mamdani "
                                     "outputs membership functions)")
                if count_p == -1:
                    count_p = n_inputs + 1
                if len(p) < count_p:
                    raise fail(n_mf, f"MF{j} '{ttype}' needs {count_p} parameters, got {len(p)}")
                # Extra parameters (old files pad every list to the longest one with zeros)
                # are ignored, as MATLAB's membership functions ignore them.
                p = p[:count_p]
                try:
                    terms.append(build(tname, tuple(p)))
                except ConfigError as exc:
                    raise fail(n_mf, f"MF{j}: {exc}") from None
            extra = [k for k in sections[sec] if k.startswith("MF")
                     and not 1 <= int(k[2:]) <= n_terms]
            if extra:
                raise fail(sections[sec][extra[0]][0], f"{extra[0]} beyond NumMFs={n_terms}")
            extra_kw: dict[str, float] = {}
            if kind == "Output" and "Default" in sections[sec]:
                n_def, raw_default = sections[sec]["Default"]
                try:
                    extra_kw["default"] = float(raw_default)
                except ValueError:
                    raise fail(n_def, f"Default={quote_line(raw_default)}: expected a number "
                                      "(or nan)") from None
            if kind == "Output" and "Lock" in sections[sec]:
                n_lock, lock = sections[sec]["Lock"]
                if lock.strip() not in ("0", "false"):
                    raise fail(n_lock, f"Lock={quote_line(lock)}: fuzzylite's lock of the "
                                       "previous value (state between evaluations) is not "
                                       "supported")
            try:
                if kind == "Input":
                    out.append(InputVariable(vname, (bounds[0], bounds[1]), tuple(terms)))
                else:
                    out.append(OutputVariable(vname, (bounds[0], bounds[1]), tuple(terms),
                                              **extra_kw))
            except ConfigError as exc:
                at = n_range if "range" in str(exc) else n_name
                raise fail(at, f"[{sec}]: {exc}") from None
        return out

    inputs: list[InputVariable] = variables("Input")  # type: ignore[assignment]
    outputs: list[OutputVariable] = variables("Output")  # type: ignore[assignment]

    n_rules_line, n_rules = integer("System", "NumRules")
    if "Rules" not in sections:
        raise fail(end, "missing section [Rules] (file truncated?)")
    if len(rule_lines) != n_rules:
        at = rule_lines[-1][0] if rule_lines else n_rules_line
        raise fail(at, f"NumRules={n_rules} but [Rules] has {len(rule_lines)} rule lines")
    rules = []
    n_fields = len(inputs) + len(outputs) + 2
    for n, line in rule_lines:
        values = _rule_numbers(line)
        if values is None:
            raise fail(n, f"rule {quote_line(line)}: expected 'i1 i2 ..., o1 ... (weight) : 1|2'")
        if len(values) != n_fields:
            raise fail(n, f"rule {quote_line(line)}: needs {len(inputs)} input and "
                          f"{len(outputs)} output indices, a weight and a connective "
                          f"({n_fields} numbers), got {len(values)}")
        weight = values[-2]
        indices = values[:-2] + [values[-1]]
        bad = next((x for x in indices if x != int(x)), None)
        if bad is not None:
            hedge = _HEDGE_FRACTIONS.get(round(abs(bad) - int(abs(bad)), 6))
            raise fail(n, f"rule {quote_line(line)}: index {bad!r} is not a whole number"
                          + (f" (fuzzylite's hedge '{hedge}' written into the index, which is "
                             "not supported)" if hedge else ""))
        ante = [int(x) for x in values[:len(inputs)]]
        cons = [int(x) for x in values[len(inputs):len(inputs) + len(outputs)]]
        conn = {1: "and", 2: "or"}.get(int(values[-1]))
        if conn is None:
            raise fail(n, f"rule {quote_line(line)}: connective must be 1 (and) or 2 (or)")
        a_map = {}
        for v, k in zip(inputs, ante, strict=True):
            if k == 0:
                continue
            if abs(k) > len(v.terms):
                raise fail(n, f"rule {quote_line(line)}: input {v.name!r} has no term {abs(k)} "
                              f"(it has {len(v.terms)})")
            a_map[v.name] = ("not " if k < 0 else "") + v.term_ref(abs(k) - 1)
        c_map = {}
        for out_var, k in zip(outputs, cons, strict=True):
            if k == 0:
                continue
            if abs(k) > len(out_var.terms):
                raise fail(n, f"rule {quote_line(line)}: output {out_var.name!r} has no term "
                              f"{abs(k)} (it has {len(out_var.terms)})")
            if k < 0 and fis_type == "sugeno":
                raise fail(n, f"rule {quote_line(line)}: a Sugeno conclusion cannot be negated "
                              f"(output {out_var.name!r})")
            c_map[out_var.name] = ("not " if k < 0 else "") + out_var.term_ref(abs(k) - 1)
        if not a_map or not c_map:
            raise fail(n, f"rule {quote_line(line)}: has no "
                          f"{'premise' if not a_map else 'conclusion'} (all indices 0)")
        try:
            rules.append(Rule(a_map, c_map, connective=conn, weight=weight))
        except ConfigError as exc:
            raise fail(n, str(exc)) from None
    try:
        return FuzzySystem(tuple(inputs), tuple(outputs), tuple(rules), name=name or "fis",
                           fis_type=fis_type, **options)  # type: ignore[arg-type]
    except ConfigError as exc:
        raise FileFormatError(f"{source}: {exc}") from None


def read_fis(path: str | Path) -> FuzzySystem:
    """Read a MATLAB ``.fis`` file (Mamdani or Sugeno) into a :class:`FuzzySystem`."""
    p = Path(path)
    return from_fis(read_text(p), source=str(p))

