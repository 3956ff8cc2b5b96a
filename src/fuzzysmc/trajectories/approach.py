"""The smooth approach: from rest where the vehicle stands to the start of a trajectory.

The approach is one polynomial segment of degree 9 per flat output (x, y, z, yaw) that starts at
rest (zero velocity, acceleration, jerk and snap) at the vehicle's position and yaw and ends
with the trajectory's own position, velocity, acceleration, jerk and snap at its ``t = 0``;
after it the trajectory follows, shifted in time by the approach duration. The joins are
therefore continuous up to snap on both sides. Degree 9 rather than 7 (minimum snap) because a
degree-7 segment can match only up to the jerk at each end, and the snap would step at the
join; the degree-9 segment is the one with the least integral of the squared fifth derivative
among all curves with those ten end conditions.

Duration rule
-------------
With ``duration=None`` the approach takes the shortest time (at least ``MIN_APPROACH_TIME``)
for which its peak speed, peak acceleration and peak yaw rate stay within ``speed``,
``acceleration`` and ``yaw_rate``, each raised to the trajectory's own value at the join (a
trajectory that starts moving may need more); the search runs over a 2 % geometric grid of
durations and is refined by bisection. For a trajectory that starts at rest this is
``max(2.4609 D / speed, sqrt(9.372 D / acceleration), 2.4609 |dyaw| / yaw_rate, 1 s)`` for a
distance ``D`` and a turn ``dyaw`` (the peaks of the degree-9 rest-to-rest profile). If no
duration meets the bounds, the one closest to them is taken.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from ..errors import ConfigError
from .base import (
    DEFAULT_ACCELERATION,
    ORDERS,
    Trajectory,
    as_trajectory,
    optional_positive,
    positive,
    real,
    vector,
)
from .polynomial import evaluate_pieces, hermite_pieces, peak_norm

#: Shortest automatic approach, s.
MIN_APPROACH_TIME = 1.0
#: Default bounds of the automatic duration: m/s, rad/s.
DEFAULT_APPROACH_SPEED = 1.0
DEFAULT_YAW_RATE = 1.0
_GRID_STEP = 1.02
_SAMPLES = 512
#: The joined trajectory counts as already reached when the vehicle is this close (m, rad) and
#: the trajectory's velocity, acceleration and jerk at t = 0 are below 1e-12.
_AT_START = 1e-9


@dataclass(frozen=True, repr=True)
class Approach(Trajectory):
    """A smooth approach from rest at ``start_position`` to ``trajectory``, then the trajectory.

    Parameters
    ----------
    trajectory : Trajectory or mapping
        The trajectory to join at its ``t = 0``.
    start_position : 3 floats
        Where the vehicle is at rest, m.
    start_yaw : float
        Its yaw, rad; the approach turns to the trajectory's yaw exactly as given (no
        wrapping to the shorter turn).
    approach_duration : float or None
        Duration of the approach segment, s; None: the duration rule of the module.
    speed, acceleration, yaw_rate : float
        Bounds of the duration rule: m/s, m/s^2, rad/s.

    Attributes
    ----------
    join_time : float
        When the trajectory is joined, s: its ``t = 0`` is this trajectory's ``join_time``.

    Examples
    --------
    >>> from fuzzysmc.trajectories import Circle, with_approach
    >>> c = Circle(radius=2.0, speed=1.0)
    >>> a = with_approach(c, start_position=(0.0, 0.0, 0.0))
    >>> round(a.join_time, 3), a.sample(a.join_time).position.round(12).tolist()
    (6.961, [[2.0, 0.0, 2.0]])
    """

    trajectory: Trajectory
    start_position: tuple[float, float, float]
    start_yaw: float = 0.0
    approach_duration: float | None = None
    speed: float = DEFAULT_APPROACH_SPEED
    acceleration: float = DEFAULT_ACCELERATION
    yaw_rate: float = DEFAULT_YAW_RATE
    type_name: ClassVar[str] = "approach"
    _pieces: np.ndarray = field(init=False, repr=False, compare=False)
    _join: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        o = "Approach"
        object.__setattr__(self, "trajectory", as_trajectory(self.trajectory,
                                                             "Approach.trajectory"))
        object.__setattr__(self, "start_position",
                           vector(o, "start_position", self.start_position))
        object.__setattr__(self, "start_yaw", real(o, "start_yaw", self.start_yaw))
        object.__setattr__(self, "approach_duration",
                           optional_positive(o, "approach_duration", self.approach_duration, "s"))
        object.__setattr__(self, "speed", positive(o, "speed", self.speed, "m/s"))
        object.__setattr__(self, "acceleration",
                           positive(o, "acceleration", self.acceleration, "m/s^2"))
        object.__setattr__(self, "yaw_rate", positive(o, "yaw_rate", self.yaw_rate, "rad/s"))
        start = np.zeros((ORDERS, 4))
        start[0] = (*self.start_position, self.start_yaw)
        join = self.trajectory.flat_outputs(0.0)[:, 0, :]
        duration = self.approach_duration
        if duration is None:
            duration = _automatic_duration(start, join, self.speed, self.acceleration,
                                           self.yaw_rate)
        object.__setattr__(self, "_join", float(duration))
        object.__setattr__(self, "_pieces", hermite_pieces(start, join, duration))

    @property
    def join_time(self) -> float:
        """When the trajectory is joined (the approach's duration), s."""
        return self._join

    @property
    def duration(self) -> float:
        return self._join + self.trajectory.duration

    def _evaluate(self, t: np.ndarray) -> np.ndarray:
        breaks = np.array([0.0, self._join])
        before = t < self._join
        if before.all():
            return evaluate_pieces(breaks, self._pieces, t)
        out = np.empty((ORDERS, t.size, 4))
        out[:, before] = evaluate_pieces(breaks, self._pieces, t[before])
        out[:, ~before] = self.trajectory.flat_outputs(t[~before] - self._join)
        return out

    @classmethod
    def _from_plain(cls, values: dict[str, Any], where: str) -> dict[str, Any]:
        inner = values.get("trajectory")
        if isinstance(inner, Mapping):
            values = {**values, "trajectory": as_trajectory(inner, f"{where}.trajectory")}
        return values


def _automatic_duration(start: np.ndarray, join: np.ndarray, speed: float, acceleration: float,
                        yaw_rate: float) -> float:
    bounds = (max(speed, float(np.linalg.norm(join[1, :3]))),
              max(acceleration, float(np.linalg.norm(join[2, :3]))),
              max(yaw_rate, abs(float(join[1, 3]))))
    distance = float(np.linalg.norm(join[0, :3] - start[0, :3]))
    turn = abs(float(join[0, 3] - start[0, 3]))
    # The rest-to-rest need sets the span of the grid; a moving join may need more or less.
    need = max(MIN_APPROACH_TIME, 2.4609375 * distance / bounds[0],
               math.sqrt(9.372 * distance / bounds[1]), 2.4609375 * turn / bounds[2])
    count = int(math.ceil(math.log(4.0 * need / MIN_APPROACH_TIME + 100.0)
                          / math.log(_GRID_STEP))) + 1
    grid = MIN_APPROACH_TIME * _GRID_STEP ** np.arange(count)
    ratios = _bound_ratios(start, join, grid, bounds)
    ok = np.flatnonzero(ratios <= 1.0)
    if ok.size == 0:
        return float(grid[int(np.argmin(ratios))])
    k = int(ok[0])
    if k == 0:
        duration = float(grid[0])
    else:
        lo, hi = float(grid[k - 1]), float(grid[k])
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            if _bound_ratios(start, join, np.array([mid]), bounds)[0] <= 1.0:
                hi = mid
            else:
                lo = mid
        duration = hi
    # The grid samples the peaks; stretch by the exact excess (exact for a join at rest,
    # where every peak scales like 1 / duration).
    for _ in range(3):
        excess = _exact_ratio(start, join, duration, bounds)
        if excess <= 1.0:
            break
        duration *= excess
    return duration


def _exact_ratio(start: np.ndarray, join: np.ndarray, duration: float,
                 bounds: tuple[float, float, float]) -> float:
    pieces = hermite_pieces(start, join, duration)
    breaks = np.array([0.0, duration])

    def peak(order: int, cols: slice, samples: int = 64) -> float:
        return peak_norm(lambda t: evaluate_pieces(breaks, pieces, t)[order][:, cols],
                         breaks, samples)

    return max(peak(1, slice(0, 3)) / bounds[0], math.sqrt(peak(2, slice(0, 3)) / bounds[1]),
               peak(1, slice(3, 4)) / bounds[2])


def _bound_ratios(start: np.ndarray, join: np.ndarray, durations: np.ndarray,
                  bounds: tuple[float, float, float]) -> np.ndarray:
    """For each candidate duration, the largest ratio of a sampled peak (speed, acceleration,
    yaw rate) to its bound; the acceleration enters as a square root so that every ratio scales
    like 1 / duration."""
    out = np.empty(durations.size)
    tau = np.linspace(0.0, 1.0, _SAMPLES)
    for i, duration in enumerate(durations):
        d = evaluate_pieces(np.array([0.0, duration]), hermite_pieces(start, join, duration),
                            tau * duration)
        out[i] = max(np.linalg.norm(d[1, :, :3], axis=1).max() / bounds[0],
                     math.sqrt(np.linalg.norm(d[2, :, :3], axis=1).max() / bounds[1]),
                     np.abs(d[1, :, 3]).max() / bounds[2])
    return out


def with_approach(trajectory: Trajectory, start_position: Any, start_yaw: float = 0.0,
                  duration: float | None = None, *, speed: float = DEFAULT_APPROACH_SPEED,
                  acceleration: float = DEFAULT_ACCELERATION,
                  yaw_rate: float = DEFAULT_YAW_RATE) -> Trajectory:
    """``trajectory`` preceded by a smooth approach from rest at ``start_position``.

    Parameters
    ----------
    trajectory : Trajectory
        The trajectory to fly.
    start_position : 3 floats
        Where the vehicle is at rest, m.
    start_yaw : float
        Its yaw, rad.
    duration : float or None
        Duration of the approach segment, s; None: the rule of :mod:`.approach`.
    speed, acceleration, yaw_rate : float
        Bounds of that rule: m/s, m/s^2, rad/s.

    Returns
    -------
    Trajectory
        An :class:`Approach`; or ``trajectory`` itself when ``duration`` is None and the
        trajectory already starts at rest (zero velocity, acceleration and jerk) at this
        position and yaw.
    """
    if not isinstance(trajectory, Trajectory):
        raise ConfigError(f"with_approach: trajectory = {trajectory!r}: expected a trajectory")
    if duration is None:
        here = np.array([*vector("with_approach", "start_position", start_position),
                         real("with_approach", "start_yaw", start_yaw)])
        state = trajectory.flat_outputs(0.0)[:, 0, :]
        if np.all(np.abs(state[0] - here) <= _AT_START) \
                and np.all(np.abs(state[1:4]) <= 1e-12):
            return trajectory
    return Approach(trajectory, start_position, start_yaw, duration, speed, acceleration,
                    yaw_rate)
