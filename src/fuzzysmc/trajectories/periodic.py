"""Closed and endless paths flown at a constant phase rate after a smooth start: circle,
lemniscate (figure-eight) and helix.

Each is a geometric path ``p(theta)`` and a phase ``theta(t)`` that starts at rest and reaches
its constant rate through a septic ramp (C4 in time, so the jerk and snap are continuous and the
trajectory starts at rest with zero acceleration, jerk and snap). The time derivatives follow
exactly from the chain rule (Faa di Bruno's formula), evaluated by the compiled
:func:`~.kernels.ramped_path`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..errors import require
from .base import DEFAULT_ACCELERATION, ORDERS, Trajectory, positive, real, vector
from .kernels import PATH_CIRCLE, PATH_GERONO, ramped_path
from .polynomial import RAMP_PEAK

#: The shortest default ramp-up, s.
MIN_RAMP_TIME = 1.0
#: Default centre of the periodic paths, m: 2 m above the origin.
DEFAULT_CENTER = (0.0, 0.0, 2.0)


class _RampedPath(Trajectory):
    """Shared machinery: a path ``p(theta)`` (m) flown at ``theta_dot = rate`` after the ramp.

    Subclasses are dataclasses with the fields ``center``, ``yaw`` and ``ramp_time``.
    """

    center: tuple[float, float, float]
    yaw: float
    ramp_time: float | None

    def _validate_common(self) -> None:
        o = type(self).__name__
        object.__setattr__(self, "center", vector(o, "center", self.center))
        object.__setattr__(self, "yaw", real(o, "yaw", self.yaw))
        if self.ramp_time is not None:
            t = real(o, "ramp_time", self.ramp_time)
            require(t >= 0, o, "ramp_time", self.ramp_time, "must be >= 0 s (0: no ramp)")
            object.__setattr__(self, "ramp_time", t)

    # --- to implement ---------------------------------------------------------------------
    @property
    def rate(self) -> float:
        """Phase rate after the ramp, rad/s."""
        raise NotImplementedError

    @property
    def peak_speed(self) -> float:
        """Highest speed along the path at full rate, m/s."""
        raise NotImplementedError

    def _path(self) -> tuple[int, float, float]:
        """The kernel's path code, radius (m) and climb per radian of phase (m/rad)."""
        raise NotImplementedError

    # --- shared ---------------------------------------------------------------------------
    @property
    def full_speed_time(self) -> float:
        """The ramp-up duration actually used, s: ``ramp_time``, or when it is None
        ``RAMP_PEAK * peak_speed / DEFAULT_ACCELERATION``, at least ``MIN_RAMP_TIME`` (the
        peak tangential acceleration of the ramp is then ``DEFAULT_ACCELERATION`` on a circle
        or helix; the lemniscate's speed also varies along the path)."""
        if self.ramp_time is not None:
            return self.ramp_time
        return max(MIN_RAMP_TIME, RAMP_PEAK * self.peak_speed / DEFAULT_ACCELERATION)

    @property
    def duration(self) -> float:
        return math.inf

    @property
    def period(self) -> float:
        """Time of one lap at full rate, s."""
        return 2.0 * math.pi / self.rate

    def _evaluate(self, t: np.ndarray) -> np.ndarray:
        path, radius, climb = self._path()
        out = np.empty((ORDERS, t.size, 4))
        ramped_path(path, radius, np.array(self.center), climb, self.rate,
                    self.full_speed_time, self.yaw, t, out)
        return out


@dataclass(frozen=True, repr=True)
class Circle(_RampedPath):
    """A horizontal circle flown counter-clockwise (seen from above, z up) at constant speed.

    ``p = center + radius (cos theta, sin theta, 0)``, ``theta_dot = speed / radius`` after the
    ramp-up; it starts at ``center + (radius, 0, 0)``.

    Parameters
    ----------
    radius : float
        m, > 0.
    speed : float
        Path speed after the ramp-up, m/s, > 0.
    center : 3 floats
        m; default ``(0, 0, 2)``.
    yaw : float
        Constant yaw, rad.
    ramp_time : float or None
        Duration of the ramp-up of the speed from 0, s (0: start at full speed); None: the
        default rule of :attr:`full_speed_time`.

    Examples
    --------
    >>> from fuzzysmc.trajectories import Circle
    >>> c = Circle(radius=2.0, speed=1.0)
    >>> s = c.sample([0.0, 30.0])
    >>> s.position[0].tolist(), round(float((s.velocity[1] ** 2).sum()) ** 0.5, 12)
    ([2.0, 0.0, 2.0], 1.0)
    """

    radius: float
    speed: float
    center: tuple[float, float, float] = DEFAULT_CENTER
    yaw: float = 0.0
    ramp_time: float | None = None
    type_name: ClassVar[str] = "circle"

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", positive("Circle", "radius", self.radius, "m"))
        object.__setattr__(self, "speed", positive("Circle", "speed", self.speed, "m/s"))
        self._validate_common()

    @property
    def rate(self) -> float:
        return self.speed / self.radius

    @property
    def peak_speed(self) -> float:
        return self.speed

    def _path(self) -> tuple[int, float, float]:
        return PATH_CIRCLE, self.radius, 0.0


#: Length of one lap of the Gerono lemniscate of size 1: ``int_0^2pi sqrt(cos^2 t +
#: cos^2 2t) dt``. The integrand is smooth and periodic, so the trapezoidal rule converges
#: geometrically: 1024 points give it to machine precision (6.0972234701049...).
_THETA = np.arange(1024) * (2.0 * math.pi / 1024)
GERONO_LAP_LENGTH = float(2.0 * math.pi * np.mean(np.hypot(np.cos(_THETA),
                                                             np.cos(2.0 * _THETA))))
#: Extremes of ``|dp/dtheta| / size`` on the Gerono lemniscate: sqrt(7)/4 (where
#: cos^2 theta = 3/8) and sqrt(2) (at the crossing).
GERONO_SPEED_RANGE = (math.sqrt(7.0) / 4.0, math.sqrt(2.0))


@dataclass(frozen=True, repr=True)
class Lemniscate(_RampedPath):
    """A horizontal figure-eight: the lemniscate of Gerono, flown at a constant phase rate.

    ``p = center + size (sin theta, sin(2 theta) / 2, 0)``: it spans ``2 size`` along x and
    ``size`` along y, crosses itself at ``center`` (where it starts) and satisfies
    ``x^4 = size^2 (x^2 - y^2)`` relative to the centre. Gerono's rather than Bernoulli's
    lemniscate: it is the 1:2 Lissajous figure, so every derivative is a sine (exact and cheap
    to any order) and its curvature stays bounded and smooth, while Bernoulli's rational
    parametrisation makes the higher derivatives lengthy. It is also the figure-eight of
    RotorPy's Lissajous trajectory, which the benchmarks compare against.

    ``speed`` is the *mean* speed over a lap, ``theta_dot = 2 pi speed / (GERONO_LAP_LENGTH
    size)``; the instantaneous speed varies between 0.68 ``speed`` (on the way to the tips) and 1.46
    ``speed`` (at the crossing).

    Parameters
    ----------
    size : float
        Half the length of the figure along x, m, > 0.
    speed : float
        Mean path speed after the ramp-up, m/s, > 0.
    center : 3 floats
        The crossing point, m; default ``(0, 0, 2)``.
    yaw : float
        Constant yaw, rad.
    ramp_time : float or None
        As for :class:`Circle`.
    """

    size: float
    speed: float
    center: tuple[float, float, float] = DEFAULT_CENTER
    yaw: float = 0.0
    ramp_time: float | None = None
    type_name: ClassVar[str] = "lemniscate"

    def __post_init__(self) -> None:
        object.__setattr__(self, "size", positive("Lemniscate", "size", self.size, "m"))
        object.__setattr__(self, "speed", positive("Lemniscate", "speed", self.speed, "m/s"))
        self._validate_common()

    @property
    def rate(self) -> float:
        return 2.0 * math.pi * self.speed / (GERONO_LAP_LENGTH * self.size)

    @property
    def peak_speed(self) -> float:
        return self.rate * self.size * GERONO_SPEED_RANGE[1]

    def _path(self) -> tuple[int, float, float]:
        return PATH_GERONO, self.size, 0.0


@dataclass(frozen=True, repr=True)
class Helix(_RampedPath):
    """A circle that climbs (or descends) at a constant rate: a helix about a vertical axis.

    ``p = center + (radius cos theta, radius sin theta, climb_rate theta / theta_dot)`` with
    ``theta_dot = speed / radius`` after the ramp-up (the climb ramps up with the horizontal
    speed, so the pitch of the helix is constant: ``2 pi climb_rate radius / speed`` m per turn).
    It starts at ``center + (radius, 0, 0)`` and never ends (``duration = inf``).

    Parameters
    ----------
    radius : float
        m, > 0.
    speed : float
        Horizontal speed along the circle after the ramp-up, m/s, > 0.
    climb_rate : float
        Vertical speed after the ramp-up, m/s (negative: descend).
    center : 3 floats
        Centre of the first turn, m; default ``(0, 0, 2)``.
    yaw : float
        Constant yaw, rad.
    ramp_time : float or None
        As for :class:`Circle` (the rule uses the total speed ``hypot(speed, climb_rate)``).
    """

    radius: float
    speed: float
    climb_rate: float
    center: tuple[float, float, float] = DEFAULT_CENTER
    yaw: float = 0.0
    ramp_time: float | None = None
    type_name: ClassVar[str] = "helix"

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", positive("Helix", "radius", self.radius, "m"))
        object.__setattr__(self, "speed", positive("Helix", "speed", self.speed, "m/s"))
        object.__setattr__(self, "climb_rate", real("Helix", "climb_rate", self.climb_rate))
        self._validate_common()

    @property
    def rate(self) -> float:
        return self.speed / self.radius

    @property
    def peak_speed(self) -> float:
        return math.hypot(self.speed, self.climb_rate)

    def _path(self) -> tuple[int, float, float]:
        return PATH_CIRCLE, self.radius, self.climb_rate / self.rate
