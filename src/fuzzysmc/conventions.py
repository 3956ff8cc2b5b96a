"""State conventions of the standalone API: the paper's 12-state from a simulator's quaternion
state and back (docs/simulation.md, "State conventions").

The controllers read the paper's state: Z-Y-X Euler angles and their *rates* (not body rates),
earth-frame position and velocity, z up. Flight stacks and simulators keep a unit quaternion
and the gyro's body rates; :func:`state_from_quaternion` converts (scalar-last quaternions by
default, as ``scipy.spatial.transform.Rotation`` and most simulators write them) with the same
compiled conversion the rigid-body plant uses (:func:`fuzzysmc.plants.rigid_body.paper_state`),
and :func:`quaternion_from_state` goes back.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from .errors import ConfigError
from .plants.rigid_body import paper_state, rigid_state


def _vector(name: str, value: npt.ArrayLike, n: int) -> np.ndarray:
    v = np.asarray(value, dtype=np.float64)
    if v.shape != (n,):
        raise ConfigError(f"{name} has shape {v.shape}: expected ({n},)")
    if not np.all(np.isfinite(v)):
        raise ConfigError(f"{name} = {v.tolist()!r}: must be finite")
    return v


def state_from_quaternion(position: npt.ArrayLike, velocity: npt.ArrayLike,
                          quaternion: npt.ArrayLike, body_rates: npt.ArrayLike,
                          scalar_first: bool = False) -> np.ndarray:
    """The paper-order 12-state of a quaternion state.

    Parameters
    ----------
    position, velocity : array_like, shape (3,)
        Earth frame (z up), m and m/s.
    quaternion : array_like, shape (4,)
        Attitude, body to earth: ``(qx, qy, qz, qw)`` (default) or ``(qw, qx, qy, qz)`` with
        ``scalar_first``; normalised here (a zero quaternion is refused).
    body_rates : array_like, shape (3,)
        Gyro rates ``(p, q, r)`` about the body x, y, z axes, rad/s.
    scalar_first : bool
        The quaternion's scalar part comes first.

    Returns
    -------
    numpy.ndarray, shape (12,)
        ``(phi, dphi, theta, dtheta, psi, dpsi, x, dx, y, dy, z, dz)``: Z-Y-X Euler angles
        (psi in (-pi, pi]) and Euler-angle rates, rad and rad/s; singular at theta = +-pi/2.

    Examples
    --------
    >>> import numpy as np, fuzzysmc as fs
    >>> x = fs.state_from_quaternion([0, 0, 1], [0, 0, 0], [0, 0, np.sin(0.25), np.cos(0.25)],
    ...                              [0, 0, 0.1])
    >>> round(float(x[4]), 6), round(float(x[5]), 6), float(x[10])   # psi 0.5 rad, dpsi, z
    (0.5, 0.1, 1.0)
    """
    p = _vector("position", position, 3)
    v = _vector("velocity", velocity, 3)
    q = _vector("quaternion", quaternion, 4)
    w = _vector("body_rates", body_rates, 3)
    norm = float(np.linalg.norm(q))
    if norm < 1e-12:
        raise ConfigError(f"quaternion = {q.tolist()!r}: must not be zero")
    q = q / norm
    qw, qx, qy, qz = (q[0], q[1], q[2], q[3]) if scalar_first else (q[3], q[0], q[1], q[2])
    s = (p[0], p[1], p[2], v[0], v[1], v[2], qw, qx, qy, qz, w[0], w[1], w[2])
    return np.array(paper_state(s, 0.0))


def quaternion_from_state(x: npt.ArrayLike, scalar_first: bool = False
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The inverse of :func:`state_from_quaternion`: ``(position, velocity, quaternion,
    body_rates)`` of a paper-order 12-state (quaternion scalar-last unless ``scalar_first``).

    Examples
    --------
    >>> import numpy as np, fuzzysmc as fs
    >>> x = np.zeros(12); x[4] = 0.5
    >>> p, v, q, w = fs.quaternion_from_state(x)
    >>> np.round(q, 4).tolist()
    [0.0, 0.0, 0.2474, 0.9689]
    """
    xs = _vector("x", x, 12)
    s = rigid_state(xs)
    q = (s[6], s[7], s[8], s[9]) if scalar_first else (s[7], s[8], s[9], s[6])
    return np.array(s[0:3]), np.array(s[3:6]), np.array(q), np.array(s[10:13])
