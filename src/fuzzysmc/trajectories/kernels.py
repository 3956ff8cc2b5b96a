"""Compiled evaluation of piecewise polynomials and their derivatives (numba).

Every polynomial trajectory (minimum-snap waypoints, tables, the approach segment) is stored
the same way and evaluated by :func:`piecewise_derivatives`:

``breaks`` (M + 1,)
    Increasing times, s; piece ``i`` covers ``[breaks[i], breaks[i + 1])`` (the last one is
    closed, and times outside the breaks use the first or last piece).
``coefficients`` (M, P, C)
    ``coefficients[i, p, c]`` multiplies ``(t - breaks[i])**p`` in column ``c``.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def piecewise_derivatives(breaks: np.ndarray, coefficients: np.ndarray, t: np.ndarray,
                          out: np.ndarray) -> None:
    """Fill ``out[k, n, c]`` (shape (5, N, C)) with the k-th derivative at ``t[n]``, k = 0..4.

    One Horner pass gives the value and its derivatives together (the ``ddpoly`` scheme):
    ``d_j`` accumulates the j-th derivative divided by j!; starting from zeros, each ``d_j``
    picks up its first non-zero term after j steps, so no order needs a guard.
    """
    pieces = breaks.size - 1
    degree = coefficients.shape[1] - 1
    columns = coefficients.shape[2]
    piece = 0
    for n in range(t.size):
        tn = t[n]
        # The previous piece is the usual answer for sorted times; else bisect.
        if not (breaks[piece] <= tn < breaks[piece + 1]):
            lo, hi = 0, pieces - 1
            while lo < hi:
                mid = (lo + hi + 1) // 2
                if breaks[mid] <= tn:
                    lo = mid
                else:
                    hi = mid - 1
            piece = lo
        s = tn - breaks[piece]
        for c in range(columns):
            d0 = coefficients[piece, degree, c]
            d1 = d2 = d3 = d4 = 0.0
            for p in range(degree - 1, -1, -1):
                d4 = d4 * s + d3
                d3 = d3 * s + d2
                d2 = d2 * s + d1
                d1 = d1 * s + d0
                d0 = d0 * s + coefficients[piece, p, c]
            out[0, n, c] = d0
            out[1, n, c] = d1
            out[2, n, c] = 2.0 * d2
            out[3, n, c] = 6.0 * d3
            out[4, n, c] = 24.0 * d4


# --- paths flown after a smooth speed ramp (periodic.py) ------------------------------------
#: Path codes of :func:`ramped_path`.
PATH_CIRCLE = 0  # center + radius (cos theta, sin theta, 0) + (0, 0, climb theta)
PATH_GERONO = 1  # center + radius (sin theta, sin(2 theta) / 2, 0)


@njit(cache=True, nogil=True)
def ramped_path(path: int, radius: float, center: np.ndarray, climb: float, rate: float,
                ramp_time: float, yaw: float, t: np.ndarray, out: np.ndarray) -> None:
    """Fill ``out`` (5, N, 4) with ``p(theta(t))`` and its time derivatives k = 0..4 (columns
    x, y, z, yaw), for times ``t >= 0``.

    The phase ``theta`` starts at rest and reaches ``rate`` (rad/s) through the septic ramp
    ``theta_dot = rate h(t / ramp_time)``, ``h(s) = 35 s^4 - 84 s^5 + 70 s^6 - 20 s^7``
    (``h(1) = 1``, ``h', h'', h'''`` zero at both ends: the phase is C4 in time), so
    ``theta = rate ramp_time H(s)`` with ``H(s) = 7 s^5 - 14 s^6 + 10 s^7 - 5 s^8 / 2``, and
    after the ramp ``theta = rate (t - ramp_time / 2)`` (``H(1) = 1/2``). ``ramp_time = 0``
    starts at full rate. ``climb`` is the rise per radian of phase, m/rad (helix).
    """
    for n in range(t.size):
        tn = t[n]
        if tn < ramp_time:
            s = tn / ramp_time
            s2 = s * s
            s4 = s2 * s2
            u = 1.0 - s
            th0 = rate * ramp_time * s4 * s * (7.0 + s * (-14.0 + s * (10.0 - 2.5 * s)))
            th1 = rate * s4 * (35.0 + s * (-84.0 + s * (70.0 - 20.0 * s)))
            th2 = rate / ramp_time * 140.0 * s2 * s * u * u * u
            th3 = rate / ramp_time**2 * 420.0 * s2 * u * u * (1.0 - 2.0 * s)
            th4 = rate / ramp_time**3 * 840.0 * s * (1.0 + s * (-6.0 + s * (10.0 - 5.0 * s)))
        else:
            th0 = rate * (tn - 0.5 * ramp_time)
            th1 = rate
            th2 = th3 = th4 = 0.0
        # Faa di Bruno: d^k/dt^k p(theta(t)) from g_k = d^k p / dtheta^k.
        w1 = th1
        w2 = th1 * th1
        w3 = w2 * th1
        w4 = w2 * w2
        a2 = th2
        a3 = 3.0 * th1 * th2
        a4 = 6.0 * w2 * th2
        b3 = th3
        b4 = 3.0 * th2 * th2 + 4.0 * th1 * th3
        sn = np.sin(th0)
        cs = np.cos(th0)
        for c in range(3):
            if path == PATH_CIRCLE:
                if c == 0:  # radius cos theta
                    g0, g1, g2, g3, g4 = cs, -sn, -cs, sn, cs
                elif c == 1:  # radius sin theta
                    g0, g1, g2, g3, g4 = sn, cs, -sn, -cs, sn
                else:
                    g0 = g1 = g2 = g3 = g4 = 0.0
                g0, g1, g2, g3, g4 = (radius * g0, radius * g1, radius * g2, radius * g3,
                                      radius * g4)
                if c == 2:
                    g0 = climb * th0
                    g1 = climb
            else:
                if c == 0:  # radius sin theta
                    g0, g1, g2, g3, g4 = sn, cs, -sn, -cs, sn
                elif c == 1:  # radius sin(2 theta) / 2
                    s2t = 2.0 * sn * cs
                    c2t = cs * cs - sn * sn
                    g0, g1, g2, g3, g4 = 0.5 * s2t, c2t, -2.0 * s2t, -4.0 * c2t, 8.0 * s2t
                else:
                    g0 = g1 = g2 = g3 = g4 = 0.0
                g0, g1, g2, g3, g4 = (radius * g0, radius * g1, radius * g2, radius * g3,
                                      radius * g4)
            out[0, n, c] = center[c] + g0
            out[1, n, c] = g1 * w1
            out[2, n, c] = g2 * w2 + g1 * a2
            out[3, n, c] = g3 * w3 + g2 * a3 + g1 * b3
            out[4, n, c] = g4 * w4 + g3 * a4 + g2 * b4 + g1 * th4
        out[0, n, 3] = yaw
        for k in range(1, 5):
            out[k, n, 3] = 0.0
