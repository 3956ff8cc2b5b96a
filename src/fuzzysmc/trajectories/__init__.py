"""Trajectories with exact derivatives up to snap: what a position controller tracks.

Every trajectory gives the flat outputs of a quadrotor, position (x, y, z) in m and yaw in rad,
with their exact time derivatives (analytic, no finite differences):

>>> import fuzzysmc as fs
>>> from fuzzysmc.trajectories import Circle
>>> s = Circle(radius=2.0, speed=1.0).sample([0.0, 10.0, 20.0])
>>> s.position.shape, s.snap.shape, s.yaw_rate.shape
((3, 3), (3, 3), (3,))

Classes: :class:`Hover`, :class:`Waypoints` (minimum snap), :class:`Circle`,
:class:`Lemniscate`, :class:`Helix` (smooth speed ramp-up), :class:`Table` (CSV), and
:class:`Approach` / :func:`with_approach` (a smooth start from where the vehicle stands).
``to_dict()`` / :func:`trajectory_from_dict` round-trip every one through TOML or JSON.
See docs/trajectories.md.
"""

from __future__ import annotations

from .approach import Approach, with_approach
from .base import (
    DEFAULT_ACCELERATION,
    FLAT_OUTPUTS,
    Trajectory,
    TrajectorySample,
    as_trajectory,
    trajectory_from_dict,
    trajectory_types,
)
from .periodic import Circle, Helix, Lemniscate
from .table import Table, read_trajectory_csv
from .waypoints import Hover, Waypoints, allocate_durations

__all__ = [
    "DEFAULT_ACCELERATION",
    "FLAT_OUTPUTS",
    "Approach",
    "Circle",
    "Helix",
    "Hover",
    "Lemniscate",
    "Table",
    "Trajectory",
    "TrajectorySample",
    "Waypoints",
    "allocate_durations",
    "as_trajectory",
    "read_trajectory_csv",
    "trajectory_from_dict",
    "trajectory_types",
    "with_approach",
]
