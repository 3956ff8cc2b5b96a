"""A minimal TOML writer for the plain descriptions fuzzysmc writes (``campaign.toml``, presets).

Python reads TOML (:mod:`tomllib`) but does not write it. The values written here are nested
dicts of strings, booleans, integers, floats (``repr``, so they read back bit for bit; ``inf``
and ``nan`` as TOML spells them), lists of those, and lists of tables (``[[name]]``).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from typing import Any

__all__ = ["dumps"]


def _key(k: str) -> str:
    if k and k.isascii() and all(c.isalnum() or c in "-_" for c in k):  # TOML's bare keys
        return k
    return json.dumps(k)


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, Mapping):
        return "{ " + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + " }"
    if isinstance(v, Sequence):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if hasattr(v, "item"):  # numpy scalars
        return _value(v.item())
    raise TypeError(f"cannot write {v!r} ({type(v).__name__}) to TOML")


def _is_table_list(v: Any) -> bool:
    return (isinstance(v, Sequence) and not isinstance(v, str) and len(v) > 0
            and all(isinstance(x, Mapping) for x in v))


def _table(lines: list[str], prefix: str, data: Mapping[str, Any]) -> None:
    plain = [(k, v) for k, v in data.items()
             if v is not None and not isinstance(v, Mapping) and not _is_table_list(v)]
    for k, v in plain:
        lines.append(f"{_key(k)} = {_value(v)}")
    for k, v in data.items():
        name = f"{prefix}.{_key(k)}" if prefix else _key(k)
        if isinstance(v, Mapping):
            lines.append("")
            lines.append(f"[{name}]")
            _table(lines, name, v)
        elif _is_table_list(v):
            for item in v:
                lines.append("")
                lines.append(f"[[{name}]]")
                _table(lines, name, item)


def dumps(data: Mapping[str, Any], header: str = "") -> str:
    """``data`` as TOML text (``None`` values are left out); ``header`` lines become comments.

    Examples
    --------
    >>> print(dumps({"a": 1.5, "t": {"b": [1, 2]}, "rows": [{"x": "y"}]}))
    a = 1.5
    <BLANKLINE>
    [t]
    b = [1, 2]
    <BLANKLINE>
    [[rows]]
    x = "y"
    <BLANKLINE>
    """
    lines = [f"# {h}" if h else "#" for h in header.splitlines()] if header else []
    body: list[str] = []
    _table(body, "", data)
    while body and body[0] == "":
        body.pop(0)
    if lines and body:
        lines.append("")
    return "\n".join(lines + body) + "\n"
