"""Point-to-point trajectories: hover at a point, and minimum-snap flights through waypoints.

Time allocation (:func:`allocate_durations`)
--------------------------------------------
The minimum-snap curve depends on the segment durations; only their *ratios* shape the path, a
common factor only changes how fast it is flown. With ``v = speed``, ``a = acceleration`` and the
distances ``d_i`` between consecutive waypoints:

1. An interior segment gets ``max(d_i / v, sqrt(2 d_i / a))``: flown at the speed, but never
   shorter than covering it from rest at the acceleration bound.
2. The first and the last segment start or end at rest, so they are flown at half the speed on
   average: ``max(2 d_i / v, sqrt(4.375 d_i / a))``, the second term being the septic speed
   ramp (peak acceleration ``a``) that just covers ``d_i`` (``d = v' t / 2`` with
   ``t = RAMP_PEAK v' / a``). One polynomial per segment cannot cruise, so a shorter end
   segment would make the curve overshoot the speed inside it.
3. No segment is shorter than a third of a neighbour (raised until it holds): minimum-snap
   curves oscillate when a long segment follows a short one (measured: a 0.1 m - 4.9 m - 0.1 m
   straight mission at 0.5 m/s, 2 m/s^2 swings 4.9 m past both ends with the 21:1 durations of
   rules 1-2 alone; with the limit it stays between them, within 3e-7 m).
4. All durations are scaled by one factor so that the peak speed is ``speed`` or the peak
   acceleration is ``acceleration``, whichever binds first; neither is exceeded.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from ..errors import ConfigError, require
from .base import (
    DEFAULT_ACCELERATION,
    ORDERS,
    Trajectory,
    matrix,
    positive,
    real,
    vector,
)
from .polynomial import RAMP_PEAK, evaluate_pieces, minimum_snap_pieces, peak_norm

#: Consecutive waypoints closer than this (m) are rejected: the allocation would give the
#: segment (almost) no time.
MIN_WAYPOINT_SPACING = 1e-3
#: Largest ratio of the durations of neighbouring segments that the allocation allows.
MAX_NEIGHBOUR_RATIO = 3.0


@dataclass(frozen=True, repr=True)
class Hover(Trajectory):
    """Hold a position and a yaw: every derivative is zero, ``duration = 0``.

    Parameters
    ----------
    position : 3 floats
        m.
    yaw : float
        rad.
    """

    position: tuple[float, float, float]
    yaw: float = 0.0
    type_name: ClassVar[str] = "hover"

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", vector("Hover", "position", self.position))
        object.__setattr__(self, "yaw", real("Hover", "yaw", self.yaw))

    @property
    def duration(self) -> float:
        return 0.0

    def _evaluate(self, t: np.ndarray) -> np.ndarray:
        out = np.zeros((ORDERS, t.size, 4))
        out[0, :, :3] = self.position
        out[0, :, 3] = self.yaw
        return out


def allocate_durations(points: np.ndarray, speed: float,
                       acceleration: float = DEFAULT_ACCELERATION) -> np.ndarray:
    """Segment durations (s) for a minimum-snap flight through ``points`` (n, 3) (module doc).

    The result flies the trajectory with peak speed ``speed`` (m/s) or peak acceleration
    ``acceleration`` (m/s^2), whichever is reached first, and exceeds neither.
    """
    durations = _duration_ratios(points, speed, acceleration)
    knots = np.concatenate([[0.0], np.cumsum(durations)])
    breaks, pieces = minimum_snap_pieces(knots, points)
    peak_speed = peak_norm(lambda t: evaluate_pieces(breaks, pieces, t)[1], knots)
    peak_acc = peak_norm(lambda t: evaluate_pieces(breaks, pieces, t)[2], knots)
    # Scaling every time by k divides speeds by k and accelerations by k^2, shape unchanged.
    return durations * max(peak_speed / speed, math.sqrt(peak_acc / acceleration))


def _duration_ratios(points: np.ndarray, speed: float, acceleration: float) -> np.ndarray:
    d = np.linalg.norm(np.diff(points, axis=0), axis=1)
    v, a = speed, acceleration
    durations = np.maximum(d / v, np.sqrt(2.0 * d / a))
    for i in {0, len(d) - 1}:
        durations[i] = max(2.0 * d[i] / v, math.sqrt(2.0 * RAMP_PEAK * d[i] / a))
    for _ in range(len(d)):
        floor = np.maximum(np.r_[durations[1:], 0.0], np.r_[0.0, durations[:-1]])
        floor /= MAX_NEIGHBOUR_RATIO
        if np.all(durations >= floor):
            break
        durations = np.maximum(durations, floor)
    return durations


@dataclass(frozen=True, repr=True)
class Waypoints(Trajectory):
    """A minimum-snap flight through waypoints, at rest at the first and at the last.

    Piecewise polynomials of degree 7, one per segment, continuous up to the sixth derivative
    (so position to snap) at every waypoint, with zero velocity, acceleration and jerk at both
    ends; among all such curves through the waypoints at the same times, it has the least
    integral of squared snap (:mod:`.polynomial`). The snap does not vanish at the ends (a
    degree-7 curve has no freedom left for it): a hold before or after steps the snap, not the
    jerk.

    Parameters
    ----------
    points : (n, 3) floats
        Waypoints, m, n >= 2; consecutive ones at least ``MIN_WAYPOINT_SPACING`` apart.
    speed : float
        Peak speed bound of the time allocation, m/s, > 0.
    yaw : float or n floats
        Constant yaw, or the yaw at each waypoint (interpolated by the same minimum-snap rule
        on the same times), rad. Angles are taken as given: no wrapping to the shorter turn.
    acceleration : float
        Peak acceleration bound of the time allocation, m/s^2, > 0.
    durations : n - 1 floats or None
        Segment durations, s; None: :func:`allocate_durations`.

    Examples
    --------
    >>> from fuzzysmc.trajectories import Waypoints
    >>> w = Waypoints([(0, 0, 1), (2, 0, 1), (2, 2, 1)], speed=1.0)
    >>> s = w.sample([0.0, w.duration])
    >>> s.position.tolist(), s.velocity.tolist()
    ([[0.0, 0.0, 1.0], [2.0, 2.0, 1.0]], [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    """

    points: tuple[tuple[float, float, float], ...]
    speed: float
    yaw: float | tuple[float, ...] = 0.0
    acceleration: float = DEFAULT_ACCELERATION
    durations: tuple[float, ...] | None = None
    type_name: ClassVar[str] = "waypoints"
    _breaks: np.ndarray = field(init=False, repr=False, compare=False)
    _pieces: np.ndarray = field(init=False, repr=False, compare=False)
    _knots: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        o = "Waypoints"
        pts = matrix(o, "points", self.points, 3, min_rows=2)
        object.__setattr__(self, "points", tuple(tuple(float(v) for v in p) for p in pts))
        gaps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        for i, gap in enumerate(gaps):
            if gap < MIN_WAYPOINT_SPACING:
                raise ConfigError(
                    f"Waypoints.points[{i + 1}] = {list(self.points[i + 1])}: {gap:.3g} m from "
                    f"points[{i}] = {list(self.points[i])}; consecutive waypoints must be at "
                    f"least {MIN_WAYPOINT_SPACING} m apart (a zero-length segment gets no time "
                    "in the allocation)")
        object.__setattr__(self, "speed", positive(o, "speed", self.speed, "m/s"))
        object.__setattr__(self, "acceleration",
                           positive(o, "acceleration", self.acceleration, "m/s^2"))
        n = len(self.points)
        yaw: Any = self.yaw
        if isinstance(yaw, (Sequence, np.ndarray)) and not isinstance(yaw, (str, bytes)):
            require(len(yaw) == n, o, "yaw", yaw, f"expected one number or {n} (one per point)")
            yaw = vector(o, "yaw", yaw, n)
        else:
            yaw = real(o, "yaw", yaw)
        object.__setattr__(self, "yaw", yaw)
        if self.durations is None:
            durations = allocate_durations(pts, self.speed, self.acceleration)
        else:
            durations = np.array(vector(o, "durations", self.durations, n - 1))
            object.__setattr__(self, "durations", tuple(durations.tolist()))
            for i, d in enumerate(durations):
                require(d > 0, o, f"durations[{i}]", d, "must be > 0 s")
        knots = np.concatenate([[0.0], np.cumsum(durations)])
        values = np.column_stack([pts, np.broadcast_to(yaw, (n,))])
        object.__setattr__(self, "_knots", knots)
        breaks, pieces = minimum_snap_pieces(knots, values)
        object.__setattr__(self, "_breaks", breaks)
        object.__setattr__(self, "_pieces", pieces)

    @property
    def duration(self) -> float:
        return float(self._knots[-1])

    @property
    def times(self) -> np.ndarray:
        """Time at which each waypoint is passed, s, shape (n,)."""
        return self._knots.copy()

    @property
    def segment_durations(self) -> np.ndarray:
        """Duration of each segment, s (given or allocated), shape (n - 1,)."""
        return np.diff(self._knots)

    def _evaluate(self, t: np.ndarray) -> np.ndarray:
        out = evaluate_pieces(self._breaks, self._pieces, t)
        if not isinstance(self.yaw, tuple):  # a constant yaw exactly, not through the fit
            out[:, :, 3] = 0.0
            out[0, :, 3] = self.yaw
        return out
