"""Membership functions (linguistic terms): triangle, trapezoid, Gaussian, left and right shoulders.

Each term is an immutable description; its numbers are evaluated by the compiled
:func:`fuzzysmc.fuzzy.inference.membership`, the single implementation of every shape.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ConfigError
from . import inference as _inf

_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def check_name(owner: str, name: object) -> str:
    """Validate an identifier (variable or term name): letters, digits, ``_``; not a keyword
    of the rule language."""
    if not isinstance(name, str) or not _NAME.match(name):
        raise ConfigError(f"{owner}.name = {name!r}: must be an identifier (letters, digits, _)")
    if name.lower() in ("if", "is", "and", "or", "not", "then", "with"):
        raise ConfigError(f"{owner}.name = {name!r}: is a reserved word of the rule language")
    return name


def _finite(owner: str, field: str, value: object) -> float:
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ConfigError(f"{owner}.{field} = {value!r}: must be a number") from None
    if not math.isfinite(v):
        raise ConfigError(f"{owner}.{field} = {value!r}: must be finite")
    return v


@dataclass(frozen=True)
class Term:
    """Base class of a linguistic term: a name and a membership function ``mu(x)`` in [0, 1]."""

    name: str
    kind: ClassVar[str] = "term"
    code: ClassVar[int] = -1
    piecewise_linear: ClassVar[bool] = True

    def params(self) -> tuple[float, ...]:
        """The shape's parameters in the order of its constructor (after the name)."""
        raise NotImplementedError

    def encoded(self) -> tuple[float, float, float, float]:
        """The four numbers the compiled kernel stores for this term."""
        raise NotImplementedError

    def vertices(self) -> tuple[float, ...]:
        """Abscissae where the shape changes slope (empty for smooth shapes)."""
        return ()

    def membership(self, x: ArrayLike) -> np.ndarray:
        """Membership degrees of crisp values ``x`` (any shape), evaluated by the kernel."""
        xs = np.asarray(x, dtype=np.float64)
        flat = np.ascontiguousarray(xs.ravel())
        out = np.empty_like(flat)
        _inf.membership_array(self.code, np.asarray(self.encoded(), dtype=np.float64), flat, out)
        return out.reshape(xs.shape)

    def mirrored(self, lo: float, hi: float) -> Term:
        """The same shape reflected about the middle of ``[lo, hi]`` (x -> lo + hi - x)."""
        raise NotImplementedError


@dataclass(frozen=True)
class Trapezoid(Term):
    """Trapezoid: 0 at ``a``, rising to 1 at ``b``, 1 up to ``c``, falling to 0 at ``d``.

    ``a == b`` or ``c == d`` give vertical edges. Parameters in the variable's units.
    """

    a: float = 0.0
    b: float = 0.0
    c: float = 0.0
    d: float = 0.0
    kind: ClassVar[str] = "trapezoid"
    code: ClassVar[int] = _inf.TERM_TRAPEZOID

    def __post_init__(self) -> None:
        owner = f"{type(self).__name__}({self.name!r})"
        check_name(owner, self.name)
        vals = [_finite(owner, f, getattr(self, f)) for f in ("a", "b", "c", "d")]
        for f, v in zip(("a", "b", "c", "d"), vals, strict=True):
            object.__setattr__(self, f, v)
        if not vals[0] <= vals[1] <= vals[2] <= vals[3]:
            raise ConfigError(f"{owner}.(a, b, c, d) = {tuple(vals)}: must satisfy "
                              "a <= b <= c <= d")
        if vals[0] == vals[3]:
            raise ConfigError(f"{owner}.(a, d) = ({vals[0]}, {vals[3]}): the support is empty "
                              "(need a < d)")

    def params(self) -> tuple[float, ...]:
        return (self.a, self.b, self.c, self.d)

    def encoded(self) -> tuple[float, float, float, float]:
        return (self.a, self.b, self.c, self.d)

    def vertices(self) -> tuple[float, ...]:
        return (self.a, self.b, self.c, self.d)

    def mirrored(self, lo: float, hi: float) -> Trapezoid:
        s = lo + hi
        return Trapezoid(self.name, s - self.d, s - self.c, s - self.b, s - self.a)


@dataclass(frozen=True)
class Triangle(Trapezoid):
    """Triangle with feet ``a``, ``c`` and peak ``b`` (MATLAB ``trimf [a b c]``)."""

    kind: ClassVar[str] = "triangle"

    def __init__(self, name: str, a: float, b: float, c: float) -> None:
        super().__init__(name, a, b, b, c)

    @property
    def peak(self) -> float:
        return self.b

    def params(self) -> tuple[float, ...]:
        return (self.a, self.b, self.d)

    def mirrored(self, lo: float, hi: float) -> Triangle:
        s = lo + hi
        return Triangle(self.name, s - self.d, s - self.b, s - self.a)

    def __repr__(self) -> str:
        return f"Triangle({self.name!r}, {self.a!r}, {self.b!r}, {self.d!r})"


@dataclass(frozen=True)
class _Shoulder(Term):
    a: float = 0.0
    b: float = 1.0

    def __post_init__(self) -> None:
        owner = f"{type(self).__name__}({self.name!r})"
        check_name(owner, self.name)
        a = _finite(owner, "a", self.a)
        b = _finite(owner, "b", self.b)
        if not a < b:
            raise ConfigError(f"{owner}.(a, b) = ({a}, {b}): must satisfy a < b")
        object.__setattr__(self, "a", a)
        object.__setattr__(self, "b", b)

    def params(self) -> tuple[float, ...]:
        return (self.a, self.b)

    def encoded(self) -> tuple[float, float, float, float]:
        return (self.a, self.b, 0.0, 0.0)

    def vertices(self) -> tuple[float, ...]:
        return (self.a, self.b)


@dataclass(frozen=True)
class LeftShoulder(_Shoulder):
    """1 for ``x <= a``, falling linearly to 0 at ``b``, 0 beyond (open to the left)."""

    kind: ClassVar[str] = "left_shoulder"
    code: ClassVar[int] = _inf.TERM_LEFT

    def mirrored(self, lo: float, hi: float) -> RightShoulder:
        s = lo + hi
        return RightShoulder(self.name, s - self.b, s - self.a)


@dataclass(frozen=True)
class RightShoulder(_Shoulder):
    """0 for ``x <= a``, rising linearly to 1 at ``b``, 1 beyond (open to the right)."""

    kind: ClassVar[str] = "right_shoulder"
    code: ClassVar[int] = _inf.TERM_RIGHT

    def mirrored(self, lo: float, hi: float) -> LeftShoulder:
        s = lo + hi
        return LeftShoulder(self.name, s - self.b, s - self.a)


@dataclass(frozen=True)
class Gaussian(Term):
    """Gaussian ``exp(-(x - mean)^2 / (2 sigma^2))`` (MATLAB ``gaussmf [sigma mean]``)."""

    mean: float = 0.0
    sigma: float = 1.0
    kind: ClassVar[str] = "gaussian"
    code: ClassVar[int] = _inf.TERM_GAUSS
    piecewise_linear: ClassVar[bool] = False

    def __post_init__(self) -> None:
        owner = f"Gaussian({self.name!r})"
        check_name(owner, self.name)
        mean = _finite(owner, "mean", self.mean)
        sigma = _finite(owner, "sigma", self.sigma)
        if not sigma > 0.0:
            raise ConfigError(f"{owner}.sigma = {sigma}: must be > 0")
        object.__setattr__(self, "mean", mean)
        object.__setattr__(self, "sigma", sigma)

    def params(self) -> tuple[float, ...]:
        return (self.mean, self.sigma)

    def encoded(self) -> tuple[float, float, float, float]:
        return (self.mean, self.sigma, 0.0, 0.0)

    def mirrored(self, lo: float, hi: float) -> Gaussian:
        return Gaussian(self.name, lo + hi - self.mean, self.sigma)


def uniform_triangles(names: tuple[str, ...] | list[str], lo: float, hi: float
                      ) -> tuple[Triangle, ...]:
    """``len(names)`` triangles with peaks evenly spaced from ``lo`` to ``hi`` and feet at the
    neighbouring peaks; the outer terms' outer feet lie one spacing outside the range, so every
    point of ``[lo, hi]`` has memberships summing to 1 (a uniform partition)."""
    n = len(names)
    if n < 2:
        raise ConfigError(f"uniform_triangles.names = {names!r}: need at least 2 terms")
    step = (hi - lo) / (n - 1)
    peaks = [lo + i * step for i in range(n)]
    peaks[-1] = hi
    return tuple(Triangle(nm, p - step, p, p + step) for nm, p in zip(names, peaks, strict=True))
