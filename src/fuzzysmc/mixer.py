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


@njit(cache=True, nogil=True)
def mixer_coefficients(p):
    """The constants of :func:`mix_rotors` from the parameter array: ``(1/(4b), 1/(2lb),
    1/(4d), b, lb, d, w_min^2, w_max^2, rotor_limits)`` (computed once per flight)."""
    b = p[P_B]
    d = p[P_D]
    lb = p[P_L] * b
    return (0.25 / b, 0.5 / lb, 0.25 / d, b, lb, d, p[P_W_MIN] * p[P_W_MIN],
            p[P_W_MAX] * p[P_W_MAX], p[P_ROTOR_LIMITS])


@njit(cache=True, nogil=True, inline="always")
def squared_speeds(mc, u1, u2, u3, u4):
    """Inverse of eq. (5) in closed form: squared rotor speeds (rad^2/s^2) that produce the
    inputs ``u1..u4``; may be negative (an unrealisable command)."""
    thrust = u1 * mc[0]
    roll = u2 * mc[1]
    pitch = u3 * mc[1]
    yaw = u4 * mc[2]
    return thrust - pitch + yaw, thrust - roll - yaw, thrust + pitch + yaw, thrust + roll - yaw


@njit(cache=True, nogil=True, inline="always")
def inputs_from_squared_speeds(mc, s1, s2, s3, s4):
    """Eq. (5): thrust N and torques N m produced by squared rotor speeds ``s1..s4``."""
    return (mc[3] * (s1 + s2 + s3 + s4), mc[4] * (s4 - s2), mc[4] * (s3 - s1),
            mc[5] * (s1 - s2 + s3 - s4))


@njit(cache=True, nogil=True)
def inverse_allocation(p, u, w2):
    """Array form of :func:`squared_speeds`: ``w2 = A^-1 u``."""
    r = squared_speeds(mixer_coefficients(p), u[0], u[1], u[2], u[3])
    for i in range(4):
        w2[i] = r[i]


@njit(cache=True, nogil=True)
def allocate(p, w2, u):
    """Array form of :func:`inputs_from_squared_speeds`: ``u = A w2``."""
    r = inputs_from_squared_speeds(mixer_coefficients(p), w2[0], w2[1], w2[2], w2[3])
    for i in range(4):
        u[i] = r[i]


@njit(cache=True, nogil=True, inline="always")
def _signed_sqrt(v):
    r = math.sqrt(abs(v))
    return r if v >= 0.0 else -r


@njit(cache=True, nogil=True, inline="always")
def mix_rotors(mc, u1, u2, u3, u4):
    """Eq. (5) mixing on scalars (the one implementation; :func:`mix` wraps it for arrays).

    Parameters
    ----------
    mc : tuple
        :func:`mixer_coefficients`.
    u1, u2, u3, u4 : float
        Commanded thrust N and torques N m.

    Returns
    -------
    tuple of 9 floats
        Rotor speeds ``w1..w4`` (rad/s), applied inputs ``u1..u4`` and ``Omega_r``.
    """
    s1, s2, s3, s4 = squared_speeds(mc, u1, u2, u3, u4)
    if mc[8] == 1.0:
        lo = mc[6]
        hi = mc[7]
        s1 = min(max(s1, lo), hi)
        s2 = min(max(s2, lo), hi)
        s3 = min(max(s3, lo), hi)
        s4 = min(max(s4, lo), hi)
        w1 = math.sqrt(s1)
        w2 = math.sqrt(s2)
        w3 = math.sqrt(s3)
        w4 = math.sqrt(s4)
        # What the clipped rotors really produce, eq. (5).
        a1, a2, a3, a4 = inputs_from_squared_speeds(mc, s1, s2, s3, s4)
    else:
        # Ideal actuator: the command is applied exactly; unrealisable speeds keep their sign.
        w1 = _signed_sqrt(s1)
        w2 = _signed_sqrt(s2)
        w3 = _signed_sqrt(s3)
        w4 = _signed_sqrt(s4)
        a1 = u1
        a2 = u2
        a3 = u3
        a4 = u4
    return w1, w2, w3, w4, a1, a2, a3, a4, w1 - w2 + w3 - w4


@njit(cache=True, nogil=True)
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
    r = mix_rotors(mixer_coefficients(p), u_cmd[0], u_cmd[1], u_cmd[2], u_cmd[3])
    for i in range(4):
        w[i] = r[i]
        u_applied[i] = r[4 + i]
    return r[8]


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
