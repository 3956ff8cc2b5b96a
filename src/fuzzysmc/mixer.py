"""Rotor allocation, eq. (5): inputs from squared rotor speeds, its inverse, and saturation.

``u = A w^2`` with

.. code-block:: text

        [  b    b    b    b  ]
    A = [  0  -lb    0   lb  ]      u1 thrust (N), u2 roll, u3 pitch, u4 yaw torque (N m)
        [ -lb   0   lb    0  ]
        [  d   -d    d   -d  ]

The inverse is written in closed form (no ``np.linalg`` in the hot path). With rotor limits the
squared speeds must lie in ``[w_min^2, w_max^2]`` and the plant receives the inputs the rotors
really produce; the residual speed ``Omega_r = w1 - w2 + w3 - w4`` comes from those actual speeds.

Saturation-aware allocation (``QuadrotorParams.allocation = "priority"``, the default)
--------------------------------------------------------------------------------------
Write the inverse of eq. (5) in squared-speed units: collective ``t = u1/(4b)``, roll and pitch
differentials ``r = u2/(2lb)``, ``p = u3/(2lb)``, yaw differential ``y = u4/(4d)``, so that

    w1^2 = t - p + y,   w2^2 = t - r - y,   w3^2 = t + p + y,   w4^2 = t + r - y.

When these do not fit in ``[lo, hi] = [w_min^2, w_max^2]``, the command is changed in a fixed
order of priority, each step exactly and without iteration (the order of PX4's sequential
desaturation and of Betaflight's mixer: yaw is given up first):

1. Roll and pitch before thrust. The rotors of each arm pair sit at ``t -+ r`` and ``t -+ p``;
   with ``a = max(|r|, |p|)`` they fit iff ``lo + a <= t <= hi - a``. The collective is moved
   by the least amount that makes them fit (``t -> clip(t, lo + a, hi - a)``: thrust is traded
   for attitude, down at full throttle and up at idle, PX4's "air mode" for roll and pitch). If
   the differential alone is wider than the speed range (``2 a > hi - lo``), ``r`` and ``p`` are
   scaled by the same factor (the torque keeps its direction) to ``a = (hi - lo)/2`` and the
   collective is the middle of the range.
2. Yaw gets what is left: rotors 1 and 3 take ``+y``, 2 and 4 ``-y``, so ``y`` is clipped to
   the interval in which all four stay in range. That interval always contains 0 after step 1,
   so thrust, roll and pitch are never changed for yaw.

``allocation = "clip"`` clips each squared speed on its own instead (no priority): a saturated
rotor can then change all four applied inputs; an unrealisable yaw command puts one diagonal
pair at ``w_max`` and the other at ``w_min``, i.e. twice the hover thrust whatever ``u1`` asks.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import numpy.typing as npt
from numba import njit

if TYPE_CHECKING:
    from .params import QuadrotorParams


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


class MixerCoefficients(NamedTuple):
    """The constants of the compiled mixer (computed once per flight).

    ``inv_4b = 1/(4b)``, ``inv_2lb = 1/(2lb)``, ``inv_4d = 1/(4d)`` turn thrust and torques into
    squared-speed units (rad^2/s^2); ``b``, ``lb``, ``d`` turn them back (eq. 5); ``s_min``,
    ``s_max`` are ``w_min^2``, ``w_max^2``; ``rotor_limits`` and ``priority`` select the
    saturation and its allocation (module docstring).
    """

    inv_4b: float
    inv_2lb: float
    inv_4d: float
    b: float
    lb: float
    d: float
    s_min: float
    s_max: float
    rotor_limits: bool
    priority: bool


def mixer_coefficients(params: QuadrotorParams) -> MixerCoefficients:
    """The :class:`MixerCoefficients` of a vehicle."""
    b = float(params.b)
    lb = float(params.l) * b
    return MixerCoefficients(inv_4b=0.25 / b, inv_2lb=0.5 / lb, inv_4d=0.25 / params.d, b=b,
                             lb=lb, d=float(params.d), s_min=float(params.w_min) ** 2,
                             s_max=float(params.w_max) ** 2,
                             rotor_limits=bool(params.rotor_limits),
                             priority=params.allocation == "priority")


@njit(cache=True, nogil=True, inline="always")
def squared_speeds(mc, u1, u2, u3, u4):
    """Inverse of eq. (5) in closed form: squared rotor speeds (rad^2/s^2) that produce the
    inputs ``u1..u4``; may be negative (an unrealisable command)."""
    thrust = u1 * mc.inv_4b
    roll = u2 * mc.inv_2lb
    pitch = u3 * mc.inv_2lb
    yaw = u4 * mc.inv_4d
    return thrust - pitch + yaw, thrust - roll - yaw, thrust + pitch + yaw, thrust + roll - yaw


@njit(cache=True, nogil=True, inline="always")
def inputs_from_squared_speeds(mc, s1, s2, s3, s4):
    """Eq. (5): thrust N and torques N m produced by squared rotor speeds ``s1..s4``."""
    return (mc.b * (s1 + s2 + s3 + s4), mc.lb * (s4 - s2), mc.lb * (s3 - s1),
            mc.d * (s1 - s2 + s3 - s4))


@njit(cache=True, nogil=True)
def inverse_allocation(mc, u, w2):
    """Array form of :func:`squared_speeds` (``mc``: :class:`MixerCoefficients`):
    ``w2 = A^-1 u``."""
    r = squared_speeds(mc, u[0], u[1], u[2], u[3])
    for i in range(4):
        w2[i] = r[i]


@njit(cache=True, nogil=True)
def allocate(mc, w2, u):
    """Array form of :func:`inputs_from_squared_speeds` (``mc``: :class:`MixerCoefficients`):
    ``u = A w2``."""
    r = inputs_from_squared_speeds(mc, w2[0], w2[1], w2[2], w2[3])
    for i in range(4):
        u[i] = r[i]


@njit(cache=True, nogil=True, inline="always")
def _signed_sqrt(v):
    r = math.sqrt(abs(v))
    return r if v >= 0.0 else -r


@njit(cache=True, nogil=True, inline="always")
def _fit_roll_pitch(lo, hi, t, r, p):
    """Step 1 of the priority allocation (module docstring): the collective ``t`` and the
    roll/pitch differentials ``r``, ``p`` (rad^2/s^2) moved so that ``t -+ r`` and ``t -+ p``
    lie in ``[lo, hi]``."""
    a = max(abs(r), abs(p))
    half_span = 0.5 * (hi - lo)
    if a > half_span:
        scale = half_span / a
        return 0.5 * (lo + hi), r * scale, p * scale
    return min(max(t, lo + a), hi - a), r, p


@njit(cache=True, nogil=True, inline="always")
def _yaw_interval(lo, hi, t, r, p):
    """Step 2: the yaw differentials ``y`` (rad^2/s^2) that keep all four rotors in ``[lo,
    hi]`` for a collective and roll/pitch that already fit; the interval contains 0."""
    ap = abs(p)
    ar = abs(r)
    # Rotors 1, 3 are t -+ p + y; rotors 2, 4 are t -+ r - y.
    y_hi = min(hi - t - ap, t - ar - lo)
    y_lo = -min(t - ap - lo, hi - t - ar)
    return y_lo, y_hi


@njit(cache=True, nogil=True, inline="always")
def yaw_limits(mc, u1, u2, u3):
    """The yaw torques ``(u4_min, u4_max)`` in N m the rotors can add to the command ``(u1, u2,
    u3)`` under the priority allocation (``(-inf, inf)`` without rotor limits). A controller that
    keeps its yaw command inside them never asks for more yaw torque than the rotors can give in
    that state."""
    if not mc.rotor_limits:
        return -math.inf, math.inf
    lo = mc.s_min
    hi = mc.s_max
    t, r, p = _fit_roll_pitch(lo, hi, u1 * mc.inv_4b, u2 * mc.inv_2lb, u3 * mc.inv_2lb)
    y_lo, y_hi = _yaw_interval(lo, hi, t, r, p)
    # y = u4 / (4 d), so u4 = 4 d y.
    return 4.0 * mc.d * y_lo, 4.0 * mc.d * y_hi


@njit(cache=True, nogil=True, inline="always")
def mix_rotors(mc, u1, u2, u3, u4):
    """Eq. (5) mixing on scalars (the one implementation; :func:`mix` wraps it for arrays).

    Parameters
    ----------
    mc : MixerCoefficients
        :func:`mixer_coefficients`.
    u1, u2, u3, u4 : float
        Commanded thrust N and torques N m.

    Returns
    -------
    tuple of 9 floats
        Rotor speeds ``w1..w4`` (rad/s), applied inputs ``u1..u4`` and ``Omega_r``.
    """
    if mc.rotor_limits:
        lo = mc.s_min
        hi = mc.s_max
        if mc.priority:
            # Priority allocation (module docstring): roll/pitch, then thrust, then yaw.
            t, r, p = _fit_roll_pitch(lo, hi, u1 * mc.inv_4b, u2 * mc.inv_2lb, u3 * mc.inv_2lb)
            y_lo, y_hi = _yaw_interval(lo, hi, t, r, p)
            y = min(max(u4 * mc.inv_4d, y_lo), y_hi)
            # Clipping only guards against rounding: the four values are in range already.
            s1 = min(max(t - p + y, lo), hi)
            s2 = min(max(t - r - y, lo), hi)
            s3 = min(max(t + p + y, lo), hi)
            s4 = min(max(t + r - y, lo), hi)
        else:
            s1, s2, s3, s4 = squared_speeds(mc, u1, u2, u3, u4)
            s1 = min(max(s1, lo), hi)
            s2 = min(max(s2, lo), hi)
            s3 = min(max(s3, lo), hi)
            s4 = min(max(s4, lo), hi)
        w1 = math.sqrt(s1)
        w2 = math.sqrt(s2)
        w3 = math.sqrt(s3)
        w4 = math.sqrt(s4)
        # What the rotors really produce, eq. (5).
        a1, a2, a3, a4 = inputs_from_squared_speeds(mc, s1, s2, s3, s4)
    else:
        # Ideal actuator: the command is applied exactly; unrealisable speeds keep their sign.
        s1, s2, s3, s4 = squared_speeds(mc, u1, u2, u3, u4)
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
def mix(mc, u_cmd, w, u_applied):
    """Turn commanded inputs into rotor speeds and the inputs the rotors really produce.

    Parameters
    ----------
    mc : MixerCoefficients
        :func:`mixer_coefficients` of the vehicle.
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
    r = mix_rotors(mc, u_cmd[0], u_cmd[1], u_cmd[2], u_cmd[3])
    for i in range(4):
        w[i] = r[i]
        u_applied[i] = r[4 + i]
    return r[8]


def mix_inputs(params: QuadrotorParams, u_cmd: npt.ArrayLike
               ) -> tuple[np.ndarray, np.ndarray, float]:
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
    omega_r = mix(mixer_coefficients(params), u, w, u_applied)
    return w, u_applied, float(omega_r)
