"""Linguistic terms: every MATLAB membership function, left and right shoulders, and the Sugeno
output levels (constant, linear).

Each term is an immutable description; its numbers are evaluated by the compiled
:func:`fuzzysmc.fuzzy.inference.membership`, the single implementation of every shape. The
classes named after MATLAB functions take their parameters in MATLAB's order
(``Bell("B", a, b, c)`` is ``gbellmf [a b c]``); :data:`MATLAB_TERMS` maps each ``.fis`` type
name to its class.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ConfigError
from . import inference as _inf

# Any printable text without quotes or surrounding blanks: MATLAB writes names such as
# 'duration_(Min)' or 'error rate'. Only the text rule form needs identifiers.
_NAME = re.compile(r"^[^\s'\"\x00-\x1f\x7f](?:[^'\"\x00-\x1f\x7f]*[^\s'\"\x00-\x1f\x7f])?$")


def check_name(owner: str, name: object) -> str:
    """Validate a variable or term name: printable text without quotes or leading / trailing
    blanks (at most 200 characters), not a keyword of the rule language."""
    if not isinstance(name, str) or len(name) > 200 or not _NAME.match(name):
        raise ConfigError(f"{owner}.name = {str(name)[:60]!r}: must be printable text without "
                          "quotes or surrounding blanks (at most 200 characters)")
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
    #: MATLAB ``.fis`` type name ("" when the shape has none).
    matlab_type: ClassVar[str] = ""
    #: True for Sugeno output levels (constant, linear), which have no membership function.
    sugeno: ClassVar[bool] = False

    def params(self) -> tuple[float, ...]:
        """The shape's parameters in the order of its constructor (after the name)."""
        raise NotImplementedError

    def encoded(self) -> tuple[float, float, float, float]:
        """The four numbers the compiled kernel stores for this term."""
        raise NotImplementedError

    def vertices(self) -> tuple[float, ...]:
        """Abscissae where the shape changes slope (empty for smooth shapes)."""
        return ()

    def knots(self) -> tuple[float, ...]:
        """Abscissae where the shape changes character (vertices, centres, inflections): the
        adaptive quadrature of smooth outputs starts from pieces cut there."""
        return self.vertices()

    def matlab_params(self) -> tuple[float, ...]:
        """The parameters in MATLAB's order for :attr:`matlab_type`."""
        return self.params()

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
    matlab_type: ClassVar[str] = "trapmf"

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
    matlab_type: ClassVar[str] = "trimf"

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
    matlab_type: ClassVar[str] = "gaussmf"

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

    def knots(self) -> tuple[float, ...]:
        return (self.mean,)

    def matlab_params(self) -> tuple[float, ...]:
        return (self.sigma, self.mean)

    def mirrored(self, lo: float, hi: float) -> Gaussian:
        return Gaussian(self.name, lo + hi - self.mean, self.sigma)


@dataclass(frozen=True)
class _MatlabShape(Term):
    """A smooth or spline MATLAB shape: finite parameters in MATLAB's order, validated by
    :meth:`_check`, encoded in that order."""

    piecewise_linear: ClassVar[bool] = False
    fields: ClassVar[tuple[str, ...]] = ()

    def __post_init__(self) -> None:
        owner = f"{type(self).__name__}({self.name!r})"
        check_name(owner, self.name)
        for f in self.fields:
            object.__setattr__(self, f, _finite(owner, f, getattr(self, f)))
        problem = self._check()
        if problem:
            values = ", ".join(f"{f}={getattr(self, f)!r}" for f in self.fields)
            raise ConfigError(f"{owner} ({self.matlab_type} {values}): {problem}")

    def _check(self) -> str:
        return ""

    def params(self) -> tuple[float, ...]:
        return tuple(getattr(self, f) for f in self.fields)

    def encoded(self) -> tuple[float, float, float, float]:
        p = self.params() + (0.0, 0.0, 0.0)
        return (p[0], p[1], p[2], p[3])


@dataclass(frozen=True)
class Gaussian2(_MatlabShape):
    """Two-sided Gaussian (MATLAB ``gauss2mf [sigma1 c1 sigma2 c2]``): the left Gaussian
    (``sigma1``, ``c1``) for ``x <= c1``, the right one for ``x >= c2``, 1 between; their
    product where both apply (``c1 > c2``)."""

    sigma1: float = 1.0
    c1: float = 0.0
    sigma2: float = 1.0
    c2: float = 0.0
    kind: ClassVar[str] = "gaussian2"
    code: ClassVar[int] = _inf.TERM_GAUSS2
    matlab_type: ClassVar[str] = "gauss2mf"
    fields: ClassVar[tuple[str, ...]] = ("sigma1", "c1", "sigma2", "c2")

    def _check(self) -> str:
        return "" if self.sigma1 > 0 and self.sigma2 > 0 else "sigma1 and sigma2 must be > 0"

    def knots(self) -> tuple[float, ...]:
        return (self.c1, self.c2)


@dataclass(frozen=True)
class Bell(_MatlabShape):
    """Generalised bell ``1 / (1 + |(x - c) / a|^(2 b))`` (MATLAB ``gbellmf [a b c]``)."""

    a: float = 1.0
    b: float = 1.0
    c: float = 0.0
    kind: ClassVar[str] = "bell"
    code: ClassVar[int] = _inf.TERM_BELL
    matlab_type: ClassVar[str] = "gbellmf"
    fields: ClassVar[tuple[str, ...]] = ("a", "b", "c")

    def _check(self) -> str:
        if self.a == 0:
            return "the width a must not be 0"
        return "" if self.b > 0 else "the slope b must be > 0"

    def knots(self) -> tuple[float, ...]:
        return (self.c - abs(self.a), self.c, self.c + abs(self.a))


@dataclass(frozen=True)
class Sigmoid(_MatlabShape):
    """Sigmoid ``1 / (1 + exp(-a (x - c)))`` (MATLAB ``sigmf [a c]``)."""

    a: float = 1.0
    c: float = 0.0
    kind: ClassVar[str] = "sigmoid"
    code: ClassVar[int] = _inf.TERM_SIGMOID
    matlab_type: ClassVar[str] = "sigmf"
    fields: ClassVar[tuple[str, ...]] = ("a", "c")

    def knots(self) -> tuple[float, ...]:
        return (self.c,)


@dataclass(frozen=True)
class DiffSigmoid(_MatlabShape):
    """Difference of two sigmoids ``|sigmf(x, [a1 c1]) - sigmf(x, [a2 c2])|`` (MATLAB
    ``dsigmf [a1 c1 a2 c2]``)."""

    a1: float = 1.0
    c1: float = 0.0
    a2: float = 1.0
    c2: float = 1.0
    kind: ClassVar[str] = "diff_sigmoid"
    code: ClassVar[int] = _inf.TERM_DSIGMOID
    matlab_type: ClassVar[str] = "dsigmf"
    fields: ClassVar[tuple[str, ...]] = ("a1", "c1", "a2", "c2")

    def knots(self) -> tuple[float, ...]:
        return (self.c1, self.c2)


@dataclass(frozen=True)
class ProdSigmoid(_MatlabShape):
    """Product of two sigmoids ``sigmf(x, [a1 c1]) sigmf(x, [a2 c2])`` (MATLAB
    ``psigmf [a1 c1 a2 c2]``)."""

    a1: float = 1.0
    c1: float = 0.0
    a2: float = -1.0
    c2: float = 1.0
    kind: ClassVar[str] = "prod_sigmoid"
    code: ClassVar[int] = _inf.TERM_PSIGMOID
    matlab_type: ClassVar[str] = "psigmf"
    fields: ClassVar[tuple[str, ...]] = ("a1", "c1", "a2", "c2")

    def knots(self) -> tuple[float, ...]:
        return (self.c1, self.c2)


@dataclass(frozen=True)
class SShape(_MatlabShape):
    """Spline S-curve (MATLAB ``smf [a b]``): 0 up to ``a``, ``2 ((x - a) / (b - a))^2`` up to
    the middle, ``1 - 2 ((x - b) / (b - a))^2`` up to ``b``, 1 beyond; for ``a >= b`` a step
    to 1 at ``(a + b) / 2``, as MATLAB's ``smf``."""

    a: float = 0.0
    b: float = 1.0
    kind: ClassVar[str] = "s_shape"
    code: ClassVar[int] = _inf.TERM_S
    matlab_type: ClassVar[str] = "smf"
    fields: ClassVar[tuple[str, ...]] = ("a", "b")

    def knots(self) -> tuple[float, ...]:
        return (self.a, 0.5 * (self.a + self.b), self.b)


@dataclass(frozen=True)
class ZShape(_MatlabShape):
    """Spline Z-curve (MATLAB ``zmf [a b]``), the mirror image of :class:`SShape`: 1 up to
    ``a``, 0 from ``b``; for ``a >= b`` a step to 0 after ``(a + b) / 2``."""

    a: float = 0.0
    b: float = 1.0
    kind: ClassVar[str] = "z_shape"
    code: ClassVar[int] = _inf.TERM_Z
    matlab_type: ClassVar[str] = "zmf"
    fields: ClassVar[tuple[str, ...]] = ("a", "b")

    def knots(self) -> tuple[float, ...]:
        return (self.a, 0.5 * (self.a + self.b), self.b)


@dataclass(frozen=True)
class PiShape(_MatlabShape):
    """Pi-curve ``smf(x, [a b]) zmf(x, [c d])`` (MATLAB ``pimf [a b c d]``)."""

    a: float = 0.0
    b: float = 1.0
    c: float = 2.0
    d: float = 3.0
    kind: ClassVar[str] = "pi_shape"
    code: ClassVar[int] = _inf.TERM_PI
    matlab_type: ClassVar[str] = "pimf"
    fields: ClassVar[tuple[str, ...]] = ("a", "b", "c", "d")

    def knots(self) -> tuple[float, ...]:
        return (self.a, 0.5 * (self.a + self.b), self.b, self.c, 0.5 * (self.c + self.d),
                self.d)


@dataclass(frozen=True)
class _LinearRamp(_MatlabShape):
    """A straight ramp between ``a`` and ``b`` (``a <= b``; ``a == b`` is a crisp step): the
    common part of MATLAB's ``linsmf`` and ``linzmf``."""

    a: float = 0.0
    b: float = 1.0
    piecewise_linear: ClassVar[bool] = True
    fields: ClassVar[tuple[str, ...]] = ("a", "b")

    def _check(self) -> str:
        return "" if self.a <= self.b else "must satisfy a <= b"

    def vertices(self) -> tuple[float, ...]:
        return (self.a, self.b)


@dataclass(frozen=True)
class LinearS(_LinearRamp):
    """Linear S (MATLAB ``linsmf [a b]``): 0 below ``a``, linear up to 1 at ``b``, 1 beyond;
    ``a == b`` is a crisp step (1 from ``a`` on)."""

    kind: ClassVar[str] = "linear_s"
    code: ClassVar[int] = _inf.TERM_LINS
    matlab_type: ClassVar[str] = "linsmf"


@dataclass(frozen=True)
class LinearZ(_LinearRamp):
    """Linear Z (MATLAB ``linzmf [a b]``): 1 below ``a``, linear down to 0 at ``b``, 0 beyond;
    ``a == b`` is a crisp step (0 from ``a`` on)."""

    kind: ClassVar[str] = "linear_z"
    code: ClassVar[int] = _inf.TERM_LINZ
    matlab_type: ClassVar[str] = "linzmf"


# --- fuzzylite's terms -------------------------------------------------------------------------
@dataclass(frozen=True)
class Rectangle(Trapezoid):
    """1 on ``[start, end]``, 0 elsewhere (fuzzylite ``Rectangle``; a trapezoid with vertical
    edges, integrated exactly)."""

    kind: ClassVar[str] = "rectangle"

    def __init__(self, name: str, start: float, end: float) -> None:
        lo, hi = sorted((_finite(f"Rectangle({name!r})", "start", start),
                         _finite(f"Rectangle({name!r})", "end", end)))
        super().__init__(name, lo, lo, hi, hi)

    def params(self) -> tuple[float, ...]:
        return (self.a, self.d)

    def matlab_params(self) -> tuple[float, ...]:
        return (self.a, self.b, self.c, self.d)

    def mirrored(self, lo: float, hi: float) -> Rectangle:
        s = lo + hi
        return Rectangle(self.name, s - self.d, s - self.a)

    def __repr__(self) -> str:
        return f"Rectangle({self.name!r}, {self.a!r}, {self.d!r})"


@dataclass(frozen=True)
class _FuzzyliteShape(_MatlabShape):
    """A fuzzylite term: parameters in fuzzylite's order, validated by :meth:`_check`."""

    #: The type name fuzzylite writes into .fis files (its extension of MATLAB's format).
    fis_name: ClassVar[str] = ""


@dataclass(frozen=True)
class Binary(_FuzzyliteShape):
    """1 from ``start`` on in the direction of ``direction`` (``direction > start``: for
    ``x >= start``; ``direction < start``: for ``x <= start``), 0 elsewhere (fuzzylite
    ``Binary``; piecewise constant, integrated exactly)."""

    start: float = 0.0
    direction: float = 1.0
    kind: ClassVar[str] = "binary"
    code: ClassVar[int] = _inf.TERM_BINARY
    piecewise_linear: ClassVar[bool] = True
    fis_name: ClassVar[str] = "binarymf"
    fields: ClassVar[tuple[str, ...]] = ("start", "direction")

    def __post_init__(self) -> None:
        # The direction only matters by its side of start: fuzzylite writes -inf / inf.
        d = self.direction
        if isinstance(d, int | float) and math.isinf(d):
            object.__setattr__(self, "direction", float(
                _finite(f"Binary({self.name!r})", "start", self.start) + (1.0 if d > 0 else -1.0)))
        super().__post_init__()

    def _check(self) -> str:
        return "" if self.direction != self.start else "direction must differ from start"

    def vertices(self) -> tuple[float, ...]:
        return (self.start,)


@dataclass(frozen=True)
class Spike(_FuzzyliteShape):
    """``exp(-|10 (x - center) / width|)`` (fuzzylite ``Spike``)."""

    center: float = 0.0
    width: float = 1.0
    kind: ClassVar[str] = "spike"
    code: ClassVar[int] = _inf.TERM_SPIKE
    fis_name: ClassVar[str] = "spikemf"
    fields: ClassVar[tuple[str, ...]] = ("center", "width")

    def _check(self) -> str:
        return "" if self.width > 0 else "width must be > 0"

    def knots(self) -> tuple[float, ...]:
        return (self.center,)


@dataclass(frozen=True)
class Cosine(_FuzzyliteShape):
    """``(1 + cos(2 pi (x - center) / width)) / 2`` on ``[center - width / 2, center +
    width / 2]``, 0 elsewhere (fuzzylite ``Cosine``)."""

    center: float = 0.0
    width: float = 1.0
    kind: ClassVar[str] = "cosine"
    code: ClassVar[int] = _inf.TERM_COSINE
    fis_name: ClassVar[str] = "cosinemf"
    fields: ClassVar[tuple[str, ...]] = ("center", "width")

    def _check(self) -> str:
        return "" if self.width > 0 else "width must be > 0"

    def knots(self) -> tuple[float, ...]:
        h = 0.5 * self.width
        return (self.center - h, self.center, self.center + h)


@dataclass(frozen=True)
class Concave(_FuzzyliteShape):
    """fuzzylite ``Concave``: for ``inflection <= end``, ``(end - inflection) / (2 end -
    inflection - x)`` below ``end`` and 1 from ``end`` on (0.5 at the inflection); mirrored
    for ``inflection > end``. Monotonic (a Tsukamoto term)."""

    inflection: float = 0.0
    end: float = 1.0
    kind: ClassVar[str] = "concave"
    code: ClassVar[int] = _inf.TERM_CONCAVE
    fis_name: ClassVar[str] = "concavemf"
    fields: ClassVar[tuple[str, ...]] = ("inflection", "end")

    def knots(self) -> tuple[float, ...]:
        return (self.end,)


@dataclass(frozen=True)
class SemiEllipse(_FuzzyliteShape):
    """The upper half of an ellipse over ``[start, end]``, height 1 (fuzzylite
    ``SemiEllipse``)."""

    start: float = 0.0
    end: float = 1.0
    kind: ClassVar[str] = "semi_ellipse"
    code: ClassVar[int] = _inf.TERM_SEMIELLIPSE
    fields: ClassVar[tuple[str, ...]] = ("start", "end")

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.start > self.end:  # fuzzylite takes the smaller one as the start
            start, end = self.end, self.start
            object.__setattr__(self, "start", start)
            object.__setattr__(self, "end", end)

    def _check(self) -> str:
        return "" if self.end != self.start else "start and end must differ"

    def knots(self) -> tuple[float, ...]:
        return (self.start, 0.5 * (self.start + self.end), self.end)


@dataclass(frozen=True)
class Arc(_FuzzyliteShape):
    """A quarter circle from 0 at ``start`` to 1 at ``end``, 1 beyond ``end`` (fuzzylite
    ``Arc``; monotonic, a Tsukamoto term)."""

    start: float = 0.0
    end: float = 1.0
    kind: ClassVar[str] = "arc"
    code: ClassVar[int] = _inf.TERM_ARC
    fields: ClassVar[tuple[str, ...]] = ("start", "end")

    def _check(self) -> str:
        return "" if self.end != self.start else "start and end must differ"

    def knots(self) -> tuple[float, ...]:
        return (self.start, self.end)


@dataclass(frozen=True)
class Discrete(Term):
    """fuzzylite's ``Discrete``: the points ``((x1, y1), ..., (xn, yn))`` (x increasing, y in
    [0, 1]) joined by straight lines, ``y1`` before ``x1`` and ``yn`` after ``xn``
    (``numpy.interp``); piecewise linear, integrated exactly."""

    points: tuple[tuple[float, float], ...] = ()
    kind: ClassVar[str] = "discrete"
    code: ClassVar[int] = _inf.TERM_DISCRETE
    fis_name: ClassVar[str] = "discretemf"

    def __post_init__(self) -> None:
        owner = f"Discrete({self.name!r})"
        check_name(owner, self.name)
        try:
            pts = tuple((_finite(owner, "x", x), _finite(owner, "y", y)) for x, y in self.points)
        except (TypeError, ValueError):
            raise ConfigError(f"{owner}.points = {self.points!r}: must be (x, y) pairs"
                              ) from None
        if len(pts) < 2:
            raise ConfigError(f"{owner}.points: needs at least 2 points, got {len(pts)}")
        xs = [x for x, _ in pts]
        if any(b <= a for a, b in zip(xs, xs[1:], strict=False)):
            raise ConfigError(f"{owner}.points: x must increase strictly, got {xs[:8]}")
        if any(not 0.0 <= y <= 1.0 for _, y in pts):
            raise ConfigError(f"{owner}.points: y must lie in [0, 1]")
        object.__setattr__(self, "points", pts)

    def params(self) -> tuple[float, ...]:
        return tuple(v for xy in self.points for v in xy)

    def encoded(self) -> tuple[float, ...]:  # type: ignore[override]
        return (float(len(self.points)),) + self.params()

    def vertices(self) -> tuple[float, ...]:
        return tuple(x for x, _ in self.points)

    def membership(self, x: ArrayLike) -> np.ndarray:
        xs = np.asarray(x, dtype=np.float64)
        flat = np.ascontiguousarray(xs.ravel())
        out = np.empty_like(flat)
        _inf.discrete_array(np.asarray(self.encoded(), dtype=np.float64), flat, out)
        return out.reshape(xs.shape)

    def mirrored(self, lo: float, hi: float) -> Discrete:
        s = lo + hi
        return Discrete(self.name, tuple((s - x, y) for x, y in reversed(self.points)))


def ramp(name: str, start: float, end: float) -> Term:
    """fuzzylite's ``Ramp``: 0 at ``start`` rising (or falling) linearly to 1 at ``end``;
    a :class:`RightShoulder` when ``start < end``, a :class:`LeftShoulder` otherwise (the same
    memberships)."""
    owner = f"Ramp({name!r})"
    s, e = _finite(owner, "start", start), _finite(owner, "end", end)
    if s == e:
        raise ConfigError(f"{owner}: start = end = {s!r}: the ramp is undefined")
    return RightShoulder(name, s, e) if s < e else LeftShoulder(name, e, s)


# --- Sugeno output levels --------------------------------------------------------------------
@dataclass(frozen=True)
class Constant(Term):
    """Sugeno output level ``z = value`` (MATLAB ``constant [value]``)."""

    value: float = 0.0
    kind: ClassVar[str] = "constant"
    code: ClassVar[int] = _inf.TERM_CONSTANT
    matlab_type: ClassVar[str] = "constant"
    sugeno: ClassVar[bool] = True

    def __post_init__(self) -> None:
        owner = f"Constant({self.name!r})"
        check_name(owner, self.name)
        object.__setattr__(self, "value", _finite(owner, "value", self.value))

    def params(self) -> tuple[float, ...]:
        return (self.value,)

    def encoded(self) -> tuple[float, ...]:  # type: ignore[override]
        return (self.value,)

    def level(self, inputs: ArrayLike) -> float:
        """The output level (independent of the inputs)."""
        return self.value

    def membership(self, x: ArrayLike) -> np.ndarray:
        raise ConfigError(f"Constant({self.name!r}) is a Sugeno output level, not a membership "
                          "function")


@dataclass(frozen=True)
class Linear(Term):
    """Sugeno output level ``z = p1 x1 + ... + pn xn + c`` (MATLAB ``linear [p1 ... pn c]``),
    with the inputs in the system's order, clamped to their ranges.

    Parameters
    ----------
    coefficients : sequence of float
        ``(p1, ..., pn, c)``: one per input of the system, then the constant.
    """

    coefficients: tuple[float, ...] = ()
    kind: ClassVar[str] = "linear"
    code: ClassVar[int] = _inf.TERM_LINEAR
    matlab_type: ClassVar[str] = "linear"
    sugeno: ClassVar[bool] = True

    def __post_init__(self) -> None:
        owner = f"Linear({self.name!r})"
        check_name(owner, self.name)
        try:
            raw = tuple(self.coefficients)
        except TypeError:
            raise ConfigError(f"{owner}.coefficients = {self.coefficients!r}: must be a "
                              "sequence of numbers") from None
        if len(raw) < 2:
            raise ConfigError(f"{owner}.coefficients = {raw!r}: needs one per input and a "
                              "constant (at least 2)")
        object.__setattr__(self, "coefficients",
                           tuple(_finite(owner, f"coefficients[{i}]", v)
                                 for i, v in enumerate(raw)))

    def params(self) -> tuple[float, ...]:
        return self.coefficients

    def encoded(self) -> tuple[float, ...]:  # type: ignore[override]
        return self.coefficients

    def level(self, inputs: ArrayLike) -> float:
        """The output level at crisp ``inputs`` (already clamped)."""
        x = np.asarray(inputs, dtype=np.float64)
        return float(np.dot(self.coefficients[:-1], x) + self.coefficients[-1])

    def membership(self, x: ArrayLike) -> np.ndarray:
        raise ConfigError(f"Linear({self.name!r}) is a Sugeno output level, not a membership "
                          "function")


def _from_gauss(name: str, p: tuple[float, ...]) -> Term:
    return Gaussian(name, mean=p[1], sigma=p[0])


#: MATLAB ``.fis`` type name -> (number of parameters, or -1 for "one per input plus one";
#: constructor from the name and the parameters in MATLAB's order).
MATLAB_TERMS: dict[str, tuple[int, Callable[[str, tuple[float, ...]], Term]]] = {
    "trimf": (3, lambda n, p: Triangle(n, *p)),
    "trapmf": (4, lambda n, p: Trapezoid(n, *p)),
    "gaussmf": (2, _from_gauss),
    "gauss2mf": (4, lambda n, p: Gaussian2(n, *p)),
    "gbellmf": (3, lambda n, p: Bell(n, *p)),
    "sigmf": (2, lambda n, p: Sigmoid(n, *p)),
    "dsigmf": (4, lambda n, p: DiffSigmoid(n, *p)),
    "psigmf": (4, lambda n, p: ProdSigmoid(n, *p)),
    "pimf": (4, lambda n, p: PiShape(n, *p)),
    "smf": (2, lambda n, p: SShape(n, *p)),
    "zmf": (2, lambda n, p: ZShape(n, *p)),
    "linsmf": (2, lambda n, p: LinearS(n, *p)),
    "linzmf": (2, lambda n, p: LinearZ(n, *p)),
    "constant": (1, lambda n, p: Constant(n, *p)),
    "linear": (-1, lambda n, p: Linear(n, p)),
}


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
    # Each inner foot is exactly the neighbouring peak (not p -/+ step, which can differ from it
    # in the last bit), so the memberships sum to 1 and the kernel's fast path applies.
    feet = [lo - step] + peaks + [hi + step]
    return tuple(Triangle(nm, feet[i], feet[i + 1], feet[i + 2])
                 for i, nm in enumerate(names))
