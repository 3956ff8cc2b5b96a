"""Read and write MATLAB Fuzzy Logic Toolbox ``.fis`` files (Mamdani systems).

Supported: ``Type='mamdani'``; membership functions ``trimf``, ``trapmf``, ``gaussmf``;
``AndMethod`` min / prod, ``OrMethod`` max / probor, ``ImpMethod`` min / prod, ``AggMethod``
max, ``DefuzzMethod`` centroid / bisector / mom. The file is parsed as plain text (nothing in it is
ever executed); any other content is rejected with a :class:`fuzzysmc.FileFormatError` that names
the file and the line.

Numbers are written with ``repr`` (shortest round-trip form), so writing and reading a system
gives back the same numbers and the same outputs. Left and right shoulders have no ``.fis`` shape;
they are written as ``trapmf`` with their open side moved one range width beyond the range, which
gives identical memberships inside the range (inputs are clamped to it, outputs integrated over it).
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path

from ..errors import ConfigError, FileFormatError
from .system import FuzzySystem, InputVariable, OutputVariable, Rule, iter_rule_codes
from .terms import Gaussian, LeftShoulder, RightShoulder, Term, Trapezoid, Triangle

_SECTION = re.compile(r"^\[(System|Input\d+|Output\d+|Rules)\]$")
_KEYVAL = re.compile(r"^(\w+)\s*=\s*(.*)$")
_MF = re.compile(r"^'([^']*)'\s*:\s*'(\w+)'\s*,\s*\[([^\]]*)\]$")
_RULE = re.compile(r"^([-\d\s.]+),([-\d\s.]+)\(\s*([-+\d.eE]+)\s*\)\s*:\s*(\d+)$")

_FIS_METHODS = {
    "AndMethod": ("and_method", {"min": "min", "prod": "prod"}),
    "OrMethod": ("or_method", {"max": "max", "probor": "probor"}),
    "ImpMethod": ("implication", {"min": "min", "prod": "prod"}),
    "AggMethod": ("aggregation", {"max": "max"}),
    "DefuzzMethod": ("defuzzification", {"centroid": "centroid", "bisector": "bisector",
                                         "mom": "mom"}),
}


def _num(v: float) -> str:
    return repr(float(v))


def _mf_text(term: Term, lo: float, hi: float) -> str:
    if isinstance(term, Triangle):
        return f"'{term.name}':'trimf',[{_num(term.a)} {_num(term.b)} {_num(term.d)}]"
    if isinstance(term, Trapezoid):
        p = " ".join(_num(v) for v in (term.a, term.b, term.c, term.d))
        return f"'{term.name}':'trapmf',[{p}]"
    if isinstance(term, Gaussian):
        return f"'{term.name}':'gaussmf',[{_num(term.sigma)} {_num(term.mean)}]"
    width = hi - lo
    if isinstance(term, LeftShoulder):
        foot = min(term.a, lo) - width
        p = " ".join(_num(v) for v in (foot, foot, term.a, term.b))
        return f"'{term.name}':'trapmf',[{p}]"
    if isinstance(term, RightShoulder):
        foot = max(term.b, hi) + width
        p = " ".join(_num(v) for v in (term.a, term.b, foot, foot))
        return f"'{term.name}':'trapmf',[{p}]"
    raise ConfigError(f"term {term.name!r}: {type(term).__name__} cannot be written to .fis")


def to_fis(system: FuzzySystem) -> str:
    """The ``.fis`` text of a system."""
    lines = [
        "[System]",
        f"Name='{system.name}'",
        "Type='mamdani'",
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
            lines += [f"MF{j}={_mf_text(t, v.lo, v.hi)}" for j, t in enumerate(v.terms, start=1)]
    lines += ["", "[Rules]"]
    for ante, cons, conn, weight in iter_rule_codes(system):
        lines.append(f"{' '.join(map(str, ante))}, {' '.join(map(str, cons))} "
                     f"({_num(weight)}) : {1 if conn == 'and' else 2}")
    return "\n".join(lines) + "\n"


def write_fis(system: FuzzySystem, path: str | Path) -> Path:
    """Write ``system`` to a MATLAB ``.fis`` file; return the path."""
    p = Path(path)
    try:
        p.write_text(to_fis(system), encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"cannot write {p}: {exc.strerror}") from None
    return p


def _lines(text: str) -> Iterator[tuple[int, str]]:
    for n, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if line and not line.startswith(("%", "#")):
            yield n, line


def from_fis(text: str, source: str = "<string>") -> FuzzySystem:
    """Parse ``.fis`` text; ``source`` names the file in error messages."""

    def fail(line: int, msg: str) -> FileFormatError:
        return FileFormatError(f"{source}, line {line}: {msg}")

    sections: dict[str, dict[str, tuple[int, str]]] = {}
    rule_lines: list[tuple[int, str]] = []
    current: str | None = None
    for n, line in _lines(text):
        m = _SECTION.match(line)
        if m:
            current = m.group(1)
            if current in sections or (current == "Rules" and rule_lines):
                raise fail(n, f"section [{current}] appears twice")
            sections[current] = {}
            continue
        if current is None:
            raise fail(n, f"expected a section header such as [System], got {line!r}")
        if current == "Rules":
            rule_lines.append((n, line))
            continue
        kv = _KEYVAL.match(line)
        if not kv:
            raise fail(n, f"expected Key=value, got {line!r}")
        key, val = kv.group(1), kv.group(2).strip()
        if key in sections[current]:
            raise fail(n, f"key {key!r} appears twice in [{current}]")
        sections[current][key] = (n, val)

    def get(sec: str, key: str, line_hint: int) -> tuple[int, str]:
        if sec not in sections:
            raise fail(line_hint, f"missing section [{sec}]")
        if key not in sections[sec]:
            first = min((ln for ln, _ in sections[sec].values()), default=line_hint)
            raise fail(first, f"section [{sec}] has no {key}=")
        return sections[sec][key]

    def string(sec: str, key: str) -> tuple[int, str]:
        n, v = get(sec, key, 1)
        if len(v) < 2 or v[0] != "'" or v[-1] != "'":
            raise fail(n, f"{key} = {v}: expected a quoted string")
        return n, v[1:-1]

    def integer(sec: str, key: str) -> tuple[int, int]:
        n, v = get(sec, key, 1)
        try:
            return n, int(v)
        except ValueError:
            raise fail(n, f"{key} = {v}: expected an integer") from None

    def numbers(n: int, what: str, v: str) -> list[float]:
        try:
            return [float(x) for x in v.replace(",", " ").split()]
        except ValueError:
            raise fail(n, f"{what} = [{v}]: expected numbers") from None

    if "System" not in sections:
        raise fail(1, "missing section [System]")
    n, fis_type = string("System", "Type")
    if fis_type.lower() != "mamdani":
        raise fail(n, f"Type = '{fis_type}': only 'mamdani' systems are supported")
    _, name = string("System", "Name")
    options = {}
    for key, (field, allowed) in _FIS_METHODS.items():
        if key not in sections["System"]:
            continue  # MATLAB's defaults = ours
        n, val = string("System", key)
        if val not in allowed:
            raise fail(n, f"{key} = '{val}': not supported (use one of "
                          f"{', '.join(allowed)})")
        options[field] = allowed[val]

    def variables(kind: str) -> list[tuple[str, tuple[float, float], list[Term]]]:
        key = "NumInputs" if kind == "Input" else "NumOutputs"
        n_count, count = integer("System", key)
        found = sorted(int(s[len(kind):]) for s in sections if s.startswith(kind)
                       and s[len(kind):].isdigit())
        if found != list(range(1, count + 1)):
            raise fail(n_count, f"{key}={count} but the file has sections "
                                f"{[f'{kind}{i}' for i in found]}")
        out = []
        for i in range(1, count + 1):
            sec = f"{kind}{i}"
            _, vname = string(sec, "Name")
            n_range, rng = get(sec, "Range", 1)
            if not (rng.startswith("[") and rng.endswith("]")):
                raise fail(n_range, f"Range = {rng}: expected [lo hi]")
            bounds = numbers(n_range, "Range", rng[1:-1])
            if len(bounds) != 2:
                raise fail(n_range, f"Range = {rng}: expected two numbers")
            n_mfs, n_terms = integer(sec, "NumMFs")
            terms: list[Term] = []
            for j in range(1, n_terms + 1):
                n_mf, mf = get(sec, f"MF{j}", n_mfs)
                m = _MF.match(mf)
                if not m:
                    raise fail(n_mf, f"MF{j} = {mf}: expected 'name':'type',[params]")
                tname, ttype, raw = m.group(1), m.group(2), m.group(3)
                p = numbers(n_mf, f"MF{j}", raw)
                expected = {"trimf": 3, "trapmf": 4, "gaussmf": 2}
                if ttype not in expected:
                    raise fail(n_mf, f"MF{j} type '{ttype}' is not supported "
                                     "(use trimf, trapmf or gaussmf)")
                if len(p) != expected[ttype]:
                    raise fail(n_mf, f"MF{j} '{ttype}' needs {expected[ttype]} parameters, "
                                     f"got {len(p)}")
                try:
                    if ttype == "trimf":
                        terms.append(Triangle(tname, *p))
                    elif ttype == "trapmf":
                        terms.append(Trapezoid(tname, *p))
                    else:
                        terms.append(Gaussian(tname, mean=p[1], sigma=p[0]))
                except ConfigError as exc:
                    raise fail(n_mf, str(exc)) from None
            extra = [k for k in sections[sec] if k.startswith("MF") and k[2:].isdigit()
                     and not 1 <= int(k[2:]) <= n_terms]
            if extra:
                raise fail(sections[sec][extra[0]][0], f"{extra[0]} beyond NumMFs={n_terms}")
            out.append((vname, (bounds[0], bounds[1]), terms))
        return out

    raw_inputs = variables("Input")
    raw_outputs = variables("Output")
    try:
        inputs = [InputVariable(nm, rg, tuple(ts)) for nm, rg, ts in raw_inputs]
        outputs = [OutputVariable(nm, rg, tuple(ts)) for nm, rg, ts in raw_outputs]
    except ConfigError as exc:
        raise FileFormatError(f"{source}: {exc}") from None

    n_rules_line, n_rules = integer("System", "NumRules")
    if len(rule_lines) != n_rules:
        at = rule_lines[-1][0] if rule_lines else n_rules_line
        raise fail(at, f"NumRules={n_rules} but [Rules] has {len(rule_lines)} rule lines")
    rules = []
    for n, line in rule_lines:
        m = _RULE.match(line)
        if not m:
            raise fail(n, f"rule {line!r}: expected 'i1 i2 ..., o1 ... (weight) : 1|2'")
        try:
            ante = [int(float(x)) for x in m.group(1).split()]
            cons = [int(float(x)) for x in m.group(2).split()]
        except ValueError:
            raise fail(n, f"rule {line!r}: term indices must be integers") from None
        if len(ante) != len(inputs) or len(cons) != len(outputs):
            raise fail(n, f"rule {line!r}: needs {len(inputs)} input and {len(outputs)} "
                          "output indices")
        conn = {"1": "and", "2": "or"}.get(m.group(4))
        if conn is None:
            raise fail(n, f"rule {line!r}: connective must be 1 (and) or 2 (or)")
        a_map = {}
        for v, k in zip(inputs, ante, strict=True):
            if k == 0:
                continue
            if abs(k) > len(v.terms):
                raise fail(n, f"rule {line!r}: input {v.name!r} has no term {abs(k)}")
            a_map[v.name] = ("not " if k < 0 else "") + v.terms[abs(k) - 1].name
        c_map = {}
        for v, k in zip(outputs, cons, strict=True):
            if k == 0:
                continue
            if k < 0:
                raise fail(n, f"rule {line!r}: negated conclusions are not supported")
            if k > len(v.terms):
                raise fail(n, f"rule {line!r}: output {v.name!r} has no term {k}")
            c_map[v.name] = v.terms[k - 1].name
        try:
            rules.append(Rule(a_map, c_map, connective=conn, weight=float(m.group(3))))
        except ConfigError as exc:
            raise fail(n, str(exc)) from None
    try:
        return FuzzySystem(inputs, outputs, rules, name=name or "fis", **options)
    except ConfigError as exc:
        raise FileFormatError(f"{source}: {exc}") from None


def read_fis(path: str | Path) -> FuzzySystem:
    """Read a MATLAB ``.fis`` file (Mamdani) into a :class:`FuzzySystem`."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8", errors="strict")
    except FileNotFoundError:
        raise FileFormatError(f"{p}: no such file") from None
    except UnicodeDecodeError:
        raise FileFormatError(f"{p}: not a text file (invalid UTF-8)") from None
    except OSError as exc:
        raise FileFormatError(f"{p}: cannot read: {exc.strerror}") from None
    return from_fis(text, source=str(p))
