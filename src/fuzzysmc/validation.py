"""The checks every configuration class shares: real numbers, vectors, integers, known keys.

Each raises one :class:`fuzzysmc.ConfigError` whose message names the owner, the field and the
value (shortened when it is huge), e.g. ``Gust.start = 'abc': must be a real number``.

Examples
--------
>>> real("Gust", "start", 2)
2.0
>>> vector("Wind", "mean", [1, 0, 0], 3)
(1.0, 0.0, 0.0)
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from .errors import ConfigError, require

_SHOWN = 60


def shown(value: Any) -> str:
    """``repr(value)``, cut to about 60 characters (a typo can make a value enormous)."""
    text = repr(value)
    return text if len(text) <= _SHOWN else text[:_SHOWN] + "..."


def real(owner: str, name: str, value: Any, *, allow_inf: bool = False) -> float:
    """``value`` as a float: a real number (not a bool, a string or an integer too large for a
    float), not NaN, and finite unless ``allow_inf``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ConfigError(f"{owner}.{name} = {shown(value)}: must be a real number")
    try:
        v = float(value)
    except OverflowError:
        raise ConfigError(f"{owner}.{name} = {shown(value)}: too large for a float") from None
    if math.isnan(v):
        raise ConfigError(f"{owner}.{name} = {shown(value)}: must not be NaN")
    if not allow_inf and not math.isfinite(v):
        raise ConfigError(f"{owner}.{name} = {shown(value)}: must be finite")
    return v


def vector(owner: str, name: str, value: Any, length: int, *, what: str = "numbers"
           ) -> tuple[float, ...]:
    """``length`` finite real numbers as a tuple of floats."""
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, (Sequence, np.ndarray)) \
            or len(value) != length:
        raise ConfigError(f"{owner}.{name} = {shown(value)}: expected {length} {what}")
    return tuple(real(owner, f"{name}[{i}]", v) for i, v in enumerate(value))


def integer(owner: str, name: str, value: Any, lo: int, hi: int | None = None) -> int:
    """An integer (not a bool) in ``[lo, hi]``."""
    ok = isinstance(value, (int, np.integer)) and not isinstance(value, bool) and value >= lo \
        and (hi is None or value <= hi)
    bound = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
    require(bool(ok), owner, name, value, f"must be an integer {bound}")
    return int(value)


def check_keys(owner: str, data: Any, known: Iterable[str]) -> None:
    """``data`` is a mapping whose keys are all in ``known``."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"{owner}: expected a table/mapping, got {shown(data)}")
    names = set(known)
    for key in data:
        if key not in names:
            raise ConfigError(f"{owner}.{key}: unknown field (known: {sorted(names)})")
