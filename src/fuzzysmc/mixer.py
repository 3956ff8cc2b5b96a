"""Rotor allocation, eq. (5): inputs from squared rotor speeds, its inverse, and saturation.

``u = A w^2`` with

.. code-block:: text

        [  b    b    b    b  ]
    A = [  0  -lb    0   lb  ]      u1 thrust (N), u2 roll, u3 pitch, u4 yaw torque (N m)
        [ -lb   0   lb    0  ]
        [  d   -d    d   -d  ]

The inverse is written in closed form (no ``np.linalg`` in the hot path). With rotor limits the
squared speeds are clipped to ``[w_min^2, w_max^2]`` and the plant receives the inputs the clipped
rotors really produce; the residual speed ``Omega_r = w1 - w2 + w3 - w4`` comes from those actual
speeds.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .params import P_B, P_D, P_L, P_ROTOR_LIMITS, P_W_MAX, P_W_MIN


def allocation_matrix(b: float, d: float, l: float) -> np.ndarray:
    """The (4, 4) matrix ``A`` of eq. (5): ``u = A @ w**2``.

    Parameters
    ----------
    b : float
        Thrust coefficient, N s^2/rad^2.
    d : float
        Drag (reaction torque) coefficient, N m s^2/rad^2.
    l : float
        Arm length, m.
    """
    lb = l * b
    return np.array([[b, b, b, b],
                     [0.0, -lb, 0.0, lb],
                     [-lb, 0.0, lb, 0.0],
                     [d, -d, d, -d]])


@njit(cache=True, nogil=True, inline="always")
def inverse_allocation(p, u, w2):
    """Squared rotor speeds ``w2 = A^-1 u`` (rad^2/s^2), closed form of the inverse of eq. (5);
    may be negative (an unrealisable command)."""
    b = p[P_B]
    d = p[P_D]
    lb = p[P_L] * b
    thrust = u[0] / (4.0 * b)
    roll = u[1] / (2.0 * lb)
    pitch = u[2] / (2.0 * lb)
    yaw = u[3] / (4.0 * d)
    w2[0] = thrust - pitch + yaw
    w2[1] = thrust - roll - yaw
    w2[2] = thrust + pitch + yaw
    w2[3] = thrust + roll - yaw


@njit(cache=True, nogil=True, inline="always")
def allocate(p, w2, u):
    """Inputs ``u = A w2`` of eq. (5) from squared rotor speeds ``w2`` (rad^2/s^2)."""
    b = p[P_B]
    d = p[P_D]
    lb = p[P_L] * b
    u[0] = b * (w2[0] + w2[1] + w2[2] + w2[3])
    u[1] = lb * (w2[3] - w2[1])
    u[2] = lb * (w2[2] - w2[0])
    u[3] = d * (w2[0] - w2[1] + w2[2] - w2[3])


@njit(cache=True, nogil=True, inline="always")
def mix(p, u_cmd, w, u_applied):
    """Turn commanded inputs into rotor speeds and the inputs the rotors really produce.

    Parameters
    ----------
    p : float64[N_PARAMS]
        ``QuadrotorParams.to_array()``.
    u_cmd : float64[4]
        Commanded inputs: u1 N, u2..u4 N m.
    w : float64[4]
        Output: rotor speeds, rad/s. Without rotor limits (ideal actuator) an unrealisable
        negative squared speed is reported as ``-sqrt(|w^2|)``.
    u_applied : float64[4]
        Output: inputs the rotors produce, ``A w^2`` of the clipped speeds; equal to ``u_cmd``
        (bit for bit) without rotor limits.

    Returns
    -------
    float
        Residual rotor speed ``Omega_r = w1 - w2 + w3 - w4`` of the reported speeds, rad/s.
    """
    # w doubles as the scratch array for the squared speeds: no allocation in the hot path.
    inverse_allocation(p, u_cmd, w)
    if p[P_ROTOR_LIMITS] == 1.0:
        lo = p[P_W_MIN] * p[P_W_MIN]
        hi = p[P_W_MAX] * p[P_W_MAX]
        for i in range(4):
            if w[i] < lo:
                w[i] = lo
            elif w[i] > hi:
                w[i] = hi
        allocate(p, w, u_applied)
        for i in range(4):
            w[i] = math.sqrt(w[i])
    else:
        for i in range(4):
            r = math.sqrt(abs(w[i]))
            w[i] = r if w[i] >= 0.0 else -r
            u_applied[i] = u_cmd[i]
    return w[0] - w[1] + w[2] - w[3]


def mix_inputs(params, u_cmd) -> tuple[np.ndarray, np.ndarray, float]:
    """Python convenience wrapper of :func:`mix` for one command.

    Parameters
    ----------
    params : QuadrotorParams
        The vehicle (rotor limits included).
    u_cmd : array_like, shape (4,)
        Commanded inputs: u1 N, u2..u4 N m.

    Returns
    -------
    w : numpy.ndarray, shape (4,)
        Rotor speeds, rad/s.
    u_applied : numpy.ndarray, shape (4,)
        Inputs the rotors produce (N, N m, N m, N m).
    omega_r : float
        Residual rotor speed ``w1 - w2 + w3 - w4``, rad/s.

    Examples
    --------
    >>> import fuzzysmc as fs
    >>> from fuzzysmc.mixer import mix_inputs
    >>> p = fs.QuadrotorParams()
    >>> w, u, omega_r = mix_inputs(p, [p.m * p.g, 0.0, 0.0, 0.0])
    >>> round(float(w[0]), 2), omega_r
    (300.68, 0.0)
    """
    from .errors import ConfigError

    u = np.ascontiguousarray(u_cmd, dtype=np.float64)
    if u.shape != (4,):
        raise ConfigError(f"u_cmd has shape {u.shape}: expected (4,) = (u1, u2, u3, u4)")
    w = np.zeros(4)
    u_applied = np.zeros(4)
    omega_r = mix(params.to_array(), u, w, u_applied)
    return w, u_applied, float(omega_r)
