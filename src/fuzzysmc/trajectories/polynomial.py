"""Polynomial building blocks: the septic speed ramp, the minimum-snap spline through points at
given times, the ninth-order Hermite segment of the approach, and peak search.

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

import numpy as np
from scipy.interpolate import BSpline, make_interp_spline
from scipy.optimize import minimize_scalar

from .base import ORDERS

# --- the septic smoothstep h(s) = 35 s^4 - 84 s^5 + 70 s^6 - 20 s^7 on [0, 1]: h(0) = 0,
# --- h(1) = 1 and h', h'', h''' vanish at both ends, so a speed that follows it makes the
# --- position C4 in time (jerk and snap continuous).
#: Peak of h'(s) = 140 s^3 (1 - s)^3, at s = 1/2. A speed ramp 0 -> v over T peaks at
#: acceleration RAMP_PEAK * v / T; a rest-to-rest septic move over d in T peaks at speed
#: RAMP_PEAK * d / T.
RAMP_PEAK = 35.0 / 16.0


def ramp_phase(t: np.ndarray, rate: float, ramp_time: float) -> np.ndarray:
    """A phase that starts at rest and reaches the constant ``rate`` smoothly.

    ``dphase/dt = rate * h(t / ramp_time)`` for ``0 <= t < ramp_time``, then ``rate``; the
    phase is ``rate * ramp_time * H(t / ramp_time)`` with ``H = int h``
    (``H(s) = 7 s^5 - 14 s^6 + 10 s^7 - 5 s^8 / 2``, ``H(1) = 1/2``), then
    ``rate * (t - ramp_time / 2)``. ``ramp_time = 0`` is a jump to full rate at t = 0.

    Parameters
    ----------
    t : (N,) ndarray
        Times >= 0, s.
    rate : float
        Final rate of the phase (rad/s for an angle).
    ramp_time : float
        Duration of the ramp, s (>= 0).

    Returns
    -------
    (5, N) ndarray
        The phase and its first four time derivatives; C4 in time.
    """
    out = np.zeros((ORDERS, t.size))
    if ramp_time <= 0.0:
        out[0] = rate * t
        out[1] = rate
        return out
    s = np.minimum(t / ramp_time, 1.0)
    in_ramp = t < ramp_time
    s2 = s * s
    s3 = s2 * s
    s4 = s2 * s2
    big_h = s4 * s * (7.0 + s * (-14.0 + s * (10.0 - 2.5 * s)))
    h = s4 * (35.0 + s * (-84.0 + s * (70.0 - 20.0 * s)))
    dh = 140.0 * s3 * (1.0 - s) ** 3
    d2h = 420.0 * s2 * (1.0 - s) ** 2 * (1.0 - 2.0 * s)
    d3h = 840.0 * s * (1.0 + s * (-6.0 + s * (10.0 - 5.0 * s)))
    out[0] = np.where(in_ramp, rate * ramp_time * big_h, rate * (t - 0.5 * ramp_time))
    out[1] = np.where(in_ramp, rate * h, rate)
    out[2] = np.where(in_ramp, rate * dh / ramp_time, 0.0)
    out[3] = np.where(in_ramp, rate * d2h / ramp_time**2, 0.0)
    out[4] = np.where(in_ramp, rate * d3h / ramp_time**3, 0.0)
    return out


# ================================================================================ minimum snap
_REST = [(1, 0.0), (2, 0.0), (3, 0.0)]


def minimum_snap_spline(times: np.ndarray, values: np.ndarray) -> BSpline:
    """The minimum-snap interpolant of ``values`` (n, C) at ``times`` (n,), at rest (zero
    velocity, acceleration and jerk) at both ends: degree 7, C6 at the interior times."""
    zeros = np.zeros(values.shape[1])
    bc = ([(k, zeros) for k, _ in _REST], [(k, zeros) for k, _ in _REST])
    return make_interp_spline(times, values, k=7, bc_type=bc)


def spline_derivatives(spline: BSpline, t: np.ndarray) -> np.ndarray:
    """Values and the first four derivatives of a spline at ``t``: shape (5, N, C)."""
    return np.stack([spline(t, nu) for nu in range(ORDERS)])


def peak_norm(f, knots: np.ndarray, per_segment: int = 64) -> float:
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


def hermite_coefficients(start: np.ndarray, end: np.ndarray, duration: np.ndarray | float
                         ) -> np.ndarray:
    """Monomial coefficients (in ``tau = t / duration``) of the degree-9 polynomials with the
    given value and first four derivatives at both ends.

    Parameters
    ----------
    start, end : (5, C) ndarray
        Derivatives k = 0..4 (per unit of time) at ``t = 0`` and at ``t = duration``.
    duration : float or (K,) ndarray
        Segment duration(s), s.

    Returns
    -------
    (10, C) or (10, K, C) ndarray
        ``c[p]`` multiplies ``tau**p``. It minimises the integral of the squared fifth
        derivative (crackle) among all curves with those end conditions.
    """
    d = np.asarray(duration, dtype=np.float64)
    scale = d[..., None, None] ** np.arange(ORDERS)[:, None]  # (…, 5, 1): d/dtau = T d/dt
    rhs = np.concatenate([start * scale, end * scale], axis=-2)
    coeffs = np.einsum("pq,...qc->...pc", _HERMITE_INVERSE, rhs)
    return np.moveaxis(coeffs, -2, 0)


def polynomial_derivatives(coeffs: np.ndarray, t: np.ndarray, duration: float,
                           orders: int = ORDERS) -> np.ndarray:
    """Derivatives k = 0 .. orders-1 in time of ``sum_p c[p] (t / duration)**p``.

    ``coeffs`` is (P, C); returns (orders, N, C).
    """
    tau = t / duration
    c = coeffs
    out = np.empty((orders, t.size, coeffs.shape[1]))
    for k in range(orders):
        acc = np.zeros((t.size, c.shape[1]))
        for p in range(c.shape[0] - 1, -1, -1):  # Horner
            acc = acc * tau[:, None] + c[p]
        out[k] = acc / duration**k
        c = c[1:] * np.arange(1, c.shape[0])[:, None]
    return out
