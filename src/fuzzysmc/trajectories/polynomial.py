"""Polynomial building blocks: the septic ramp constant, the minimum-snap spline through points at
given times, the ninth-order Hermite segment of the approach, their evaluation (through the
compiled kernel of :mod:`.kernels`) and peak search.

Minimum snap
------------
Among all functions through the values ``y_i`` at the times ``t_i`` with zero velocity,
acceleration and jerk at both ends, the one that minimises the integral of the squared snap is
the *complete* interpolating spline of degree 7 with simple knots at the ``t_i`` (Holladay's
theorem for order m = 4; de Boor, *A Practical Guide to Splines*, ch. XIII): a polynomial of
degree 7 on each segment, continuous up to the sixth derivative at the joins. The Euler-Lagrange
equation gives degree 7; the free jerk, acceleration and velocity at the joins give continuity of
the fourth to sixth derivatives. It is the piecewise polynomial of Mellinger and Kumar's
minimum-snap trajectories (ICRA 2011) with the derivatives at the waypoints left free, and
scipy's :func:`~scipy.interpolate.make_interp_spline` with ``k = 7`` computes it by a banded,
well-conditioned B-spline collocation.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy.interpolate import make_interp_spline
from scipy.optimize import minimize_scalar

from .base import ORDERS
from .kernels import piecewise_derivatives

# --- the septic smoothstep h(s) = 35 s^4 - 84 s^5 + 70 s^6 - 20 s^7 on [0, 1]: h(0) = 0,
# --- h(1) = 1 and h', h'', h''' vanish at both ends, so a speed that follows it makes the
# --- position C4 in time (jerk and snap continuous).
#: Peak of h'(s) = 140 s^3 (1 - s)^3, at s = 1/2. A speed ramp 0 -> v over T peaks at
#: acceleration RAMP_PEAK * v / T; a rest-to-rest septic move over d in T peaks at speed
#: RAMP_PEAK * d / T.
RAMP_PEAK = 35.0 / 16.0


# ================================================================================ minimum snap
_REST = (1, 2, 3)  # derivative orders that vanish at both ends


def minimum_snap_pieces(times: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The minimum-snap interpolant of ``values`` (n, C) at ``times`` (n,), at rest (zero
    velocity, acceleration and jerk) at both ends: degree 7, C6 at the interior times.

    Returns ``(breaks, pieces)`` for :func:`evaluate_pieces`: the n - 1 septic pieces and a
    last, constant piece from ``times[-1]`` on that holds the end (so the end and every time
    after it give the last value exactly, with zero derivatives).
    """
    zeros = np.zeros(values.shape[1])
    bc = ([(k, zeros) for k in _REST], [(k, zeros) for k in _REST])
    spline = make_interp_spline(times, values, k=7, bc_type=bc)
    # Taylor coefficients at each piece's left break: exact, the spline being a polynomial of
    # degree 7 on every piece (BSpline evaluates a break from the piece to its right).
    left = times[:-1]
    pieces = np.zeros((times.size, 8, values.shape[1]))
    for p in range(8):
        pieces[:-1, p] = spline(left, p) / math.factorial(p)
    # What holds exactly in exact arithmetic, without the solver's last-bit noise: the
    # values at the breaks, rest at the start, and the hold.
    pieces[:, 0] = values
    pieces[0, 1:4] = 0.0
    return np.append(times, times[-1] + 1.0), pieces


def evaluate_pieces(breaks: np.ndarray, coefficients: np.ndarray, t: np.ndarray
                    ) -> np.ndarray:
    """Derivatives k = 0..4 of a piecewise polynomial at ``t``: (5, N, C)."""
    out = np.empty((ORDERS, t.size, coefficients.shape[2]))
    piecewise_derivatives(breaks, coefficients, np.ascontiguousarray(t, dtype=np.float64), out)
    return out


def peak_norm(f: Callable[[np.ndarray], np.ndarray], knots: np.ndarray,
              per_segment: int = 64) -> float:
    """Maximum over ``[knots[0], knots[-1]]`` of the Euclidean norm of ``f(t)`` (N, C).

    The norm is sampled ``per_segment`` times per knot interval, then the best sample is
    refined by a bounded scalar search between its neighbours (relative accuracy ~1e-10 when
    the sampling resolves the peaks, as it does for the low-degree polynomials used here).
    """
    grid = np.concatenate([np.linspace(a, b, per_segment, endpoint=False)
                           for a, b in zip(knots[:-1], knots[1:], strict=True)]
                          + [knots[-1:]])
    norms = np.linalg.norm(f(grid), axis=1)
    i = int(np.argmax(norms))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    if hi <= lo:
        return float(norms[i])
    res = minimize_scalar(lambda x: -np.linalg.norm(f(np.array([x]))[0]), bounds=(lo, hi),
                          method="bounded", options={"xatol": 1e-12 * max(1.0, abs(hi))})
    return float(max(norms[i], -res.fun))


# ============================================================================ ninth-order Hermite
HERMITE_DEGREE = 9


def _hermite_matrix() -> np.ndarray:
    # Rows: d^k/dtau^k of tau^n at tau = 0 (k = 0..4), then at tau = 1 (k = 0..4).
    n = HERMITE_DEGREE + 1
    m = np.zeros((n, n))
    for k in range(ORDERS):
        m[k, k] = math.factorial(k)
        for p in range(k, n):
            m[ORDERS + k, p] = math.factorial(p) / math.factorial(p - k)
    return m


_HERMITE_INVERSE = np.linalg.inv(_hermite_matrix())


def hermite_pieces(start: np.ndarray, end: np.ndarray, duration: float) -> np.ndarray:
    """The degree-9 polynomials with the given value and first four derivatives at both ends
    of ``[0, duration]``, as one piece for :func:`evaluate_pieces` with ``breaks = [0,
    duration]``.

    Parameters
    ----------
    start, end : (5, C) ndarray
        Derivatives k = 0..4 (per unit of time) at ``t = 0`` and at ``t = duration``.
    duration : float
        s, > 0.

    Returns
    -------
    (1, 10, C) ndarray
        ``[0, p, c]`` multiplies ``t**p``. Among all curves with those ten end conditions it
        has the least integral of the squared fifth derivative (crackle).
    """
    # Solved in tau = t / duration, where the system is well conditioned: d/dtau = T d/dt.
    scale = duration ** np.arange(ORDERS)[:, None]
    in_tau = _HERMITE_INVERSE @ np.concatenate([start * scale, end * scale])
    pieces = (in_tau / duration ** np.arange(HERMITE_DEGREE + 1)[:, None])[None]
    # The start exactly (the inverse's first rows are the identity up to rounding).
    pieces[0, :ORDERS] = start / np.array([math.factorial(k) for k in range(ORDERS)])[:, None]
    return pieces
