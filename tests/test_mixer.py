"""Rotor allocation eq. (5), its inverse, saturation and the residual rotor speed."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from fuzzysmc import QuadrotorParams
from fuzzysmc.mixer import (
    allocate,
    allocation_matrix,
    inverse_allocation,
    mix,
    mix_inputs,
    mixer_coefficients,
    yaw_limits,
)


def test_allocation_matrix_is_eq5():
    a = allocation_matrix(2.0, 3.0, 0.5)
    np.testing.assert_array_equal(a, [[2, 2, 2, 2], [0, -1, 0, 1], [-1, 0, 1, 0], [3, -3, 3, -3]])


@settings(max_examples=100, deadline=None)
@given(w=st.lists(st.floats(0.0, 800.0), min_size=4, max_size=4))
def test_inverse_allocation_round_trip(w):
    params = QuadrotorParams()
    w2 = np.array(w) ** 2
    u = allocation_matrix(params.b, params.d, params.l) @ w2
    back = np.zeros(4)
    inverse_allocation(mixer_coefficients(params), u, back)
    np.testing.assert_allclose(back, w2, rtol=1e-9, atol=1e-7 * max(1.0, w2.max()))


@settings(max_examples=100, deadline=None)
@given(w2=st.lists(st.floats(-1e5, 8e5), min_size=4, max_size=4))
def test_allocate_is_the_matrix_of_eq5(w2):
    # Each squared speed has its own place in eq. (5): four different values, any sign (an
    # ideal actuator's negative squared speed).
    params = QuadrotorParams()
    u = np.full(4, np.nan)
    allocate(mixer_coefficients(params), np.array(w2), u)
    want = allocation_matrix(params.b, params.d, params.l) @ np.array(w2)
    # The absolute floor (1e-15 N per rad^2/s^2, at least 1e-300) keeps subnormal inputs, where
    # one rounding is a whole relative 1e-7, from failing a product that is exact to the ulp.
    np.testing.assert_allclose(u, want, rtol=1e-12,
                               atol=max(1e-300, 1e-15 * np.abs(w2).max()))


def test_inverse_matches_linalg():
    params = QuadrotorParams()
    a = allocation_matrix(params.b, params.d, params.l)
    u = np.array([12.0, 0.3, -0.2, 0.04])
    back = np.zeros(4)
    inverse_allocation(mixer_coefficients(params), u, back)
    np.testing.assert_allclose(back, np.linalg.solve(a, u), rtol=1e-13)


def test_hover_speeds_and_zero_residual():
    p = QuadrotorParams()
    w, u, omega_r = mix_inputs(p, [p.m * p.g, 0, 0, 0])
    np.testing.assert_allclose(w, p.hover_rotor_speed, rtol=1e-15)
    np.testing.assert_allclose(u, [p.m * p.g, 0, 0, 0], rtol=1e-15, atol=1e-18)
    assert omega_r == 0.0


@settings(max_examples=100, deadline=None)
@given(u=st.tuples(st.floats(-5.0, 60.0), st.floats(-8.0, 8.0), st.floats(-8.0, 8.0),
                   st.floats(-0.5, 0.5)))
def test_clip_allocation_applies_what_clipped_rotors_produce(u):
    params = QuadrotorParams(w_min=50.0, allocation="clip")
    w, u_applied, omega_r = mix_inputs(params, u)
    assert np.all(w >= params.w_min - 1e-9) and np.all(w <= params.w_max + 1e-9)
    a = allocation_matrix(params.b, params.d, params.l)
    np.testing.assert_allclose(u_applied, a @ w**2, rtol=1e-9, atol=1e-12)
    assert omega_r == w[0] - w[1] + w[2] - w[3]
    # The clipped squared speeds are the unclipped ones pushed into the box.
    w2 = np.linalg.solve(a, np.array(u))
    np.testing.assert_allclose(w**2, np.clip(w2, params.w_min**2, params.w_max**2),
                               rtol=1e-9, atol=1e-6)


def test_saturation_limits_thrust():
    p = QuadrotorParams()
    _, u_applied, _ = mix_inputs(p, [100.0, 0, 0, 0])
    assert u_applied[0] == pytest.approx(4 * p.b * p.w_max**2, rel=1e-12)
    assert u_applied[0] == pytest.approx(4 * p.m * p.g, rel=1e-12)  # thrust-to-weight 4


def test_residual_speed_from_actual_speeds_under_saturation():
    # A yaw command that drives rotors 2 and 4 below zero: they stop at w_min = 0, so the
    # residual speed is w1 + w3 of the actual speeds, not of the command.
    p = QuadrotorParams(allocation="clip")
    w, u_applied, omega_r = mix_inputs(p, [2.0, 0, 0, 0.5])
    assert w[1] == 0.0 and w[3] == 0.0
    assert omega_r == pytest.approx(w[0] + w[2])
    assert u_applied[3] < 0.5


def test_unlimited_actuator_is_ideal():
    p = QuadrotorParams().unlimited()
    u_cmd = np.array([-3.0, 0.7, -0.9, 0.5])
    w, u_applied, omega_r = mix_inputs(p, u_cmd)
    np.testing.assert_array_equal(u_applied, u_cmd)
    a = allocation_matrix(p.b, p.d, p.l)
    w2 = np.linalg.solve(a, u_cmd)
    np.testing.assert_allclose(w, np.sign(w2) * np.sqrt(np.abs(w2)), rtol=1e-12)
    assert omega_r == pytest.approx(w[0] - w[1] + w[2] - w[3])


def test_kernel_writes_outputs_in_place():
    mc = mixer_coefficients(QuadrotorParams())
    w = np.full(4, np.nan)
    u = np.full(4, np.nan)
    r = mix(mc, np.array([10.0, 0.0, 0.0, 0.0]), w, u)
    assert np.all(np.isfinite(w)) and np.all(np.isfinite(u)) and math.isfinite(r)


# --- priority allocation (the default): roll/pitch, then thrust, then yaw --------------------
#: HiGHS's primal and dual feasibility tolerances (its defaults, passed explicitly so that the
#: oracles' tolerances below are the solver's). They are absolute, in the units of the rows: N
#: for the thrust rows, N m for the torque rows.
HIGHS_TOL = 1e-7
_HIGHS = {"primal_feasibility_tolerance": HIGHS_TOL, "dual_feasibility_tolerance": HIGHS_TOL}


def _thrust_tol() -> float:
    """How far the thrust oracle may be from the exact optimum, N: the thrust rows' primal
    tolerance plus the optimality (dual) tolerance on the slack, both in N."""
    return 2 * HIGHS_TOL


def _yaw_tol(params) -> float:
    """How far the yaw oracle's interval ends may be, N m: a thrust row violated by the
    tolerance (N) moves the yaw torque by d / b times as much; the torque rows' tolerance is
    already in N m. Never tighter than 1e-10 N m."""
    return max(1e-10, 2 * HIGHS_TOL * max(1.0, params.d / params.b))


def _lp_oracle_thrust(params, u):
    """Independent oracle of step 1: with roll and pitch exact and no yaw torque, the realisable
    thrust closest to the command (scipy linprog over the squared speeds in their box). Yaw is
    held at zero here because the allocation never uses yaw to help thrust (that would put an
    uncommanded yaw torque on the vehicle). Returns None when roll/pitch cannot be realised at
    any thrust."""
    a = allocation_matrix(params.b, params.d, params.l)
    bounds = [(params.w_min**2, params.w_max**2)] * 4 + [(0, None)]
    # Variables: w^2 (4) and the slack z >= |u1(w^2) - u1_cmd|; minimise z.
    c = np.array([0, 0, 0, 0, 1.0])
    a_ub = np.array([list(a[0]) + [-1.0], list(-a[0]) + [-1.0]])
    b_ub = np.array([u[0], -u[0]])
    a_eq = np.array([list(a[1]) + [0.0], list(a[2]) + [0.0], list(a[3]) + [0.0]])
    res = linprog(c, A_ub=a_ub, b_ub=b_ub, A_eq=a_eq, b_eq=np.array([u[1], u[2], 0.0]),
                  bounds=bounds, method="highs", options=_HIGHS)
    return None if res.status != 0 else a[0] @ res.x[:4]


def _lp_oracle_yaw_range(params, u123):
    """The yaw torques realisable together with exactly (u1, u2, u3) (linprog, both ways)."""
    a = allocation_matrix(params.b, params.d, params.l)
    bounds = [(params.w_min**2, params.w_max**2)] * 4
    out = []
    for sign in (1.0, -1.0):
        res = linprog(sign * a[3], A_eq=a[:3], b_eq=np.array(u123), bounds=bounds,
                      method="highs", options=_HIGHS)
        assert res.status == 0
        out.append(a[3] @ res.x)
    return out[0], out[1]


@settings(max_examples=150, deadline=None)
@given(u=st.tuples(st.floats(-5.0, 60.0), st.floats(-8.0, 8.0), st.floats(-8.0, 8.0),
                   st.floats(-0.5, 0.5)),
       w_min=st.sampled_from([0.0, 50.0]))
# Found with random seeds (issue 27): the allocator applies 5.96e-08 N, HiGHS answers 0 within
# its feasibility tolerance.
@example(u=(5.96e-08, 0.0, 0.0, 0.0), w_min=0.0)
def test_priority_allocation_against_lp_oracles(u, w_min):
    params = QuadrotorParams(w_min=w_min)
    w, applied, omega_r = mix_inputs(params, u)
    a = allocation_matrix(params.b, params.d, params.l)
    # Applied = what realisable rotor speeds produce.
    assert np.all(w >= params.w_min - 1e-9) and np.all(w <= params.w_max + 1e-9)
    np.testing.assert_allclose(applied, a @ w**2, rtol=1e-9, atol=1e-12)
    assert omega_r == w[0] - w[1] + w[2] - w[3]
    thrust = _lp_oracle_thrust(params, u)
    scale_rp = 1e-9 * (1.0 + abs(u[1]) + abs(u[2]))
    if thrust is not None:
        # Roll and pitch exact, thrust the closest realisable one.
        np.testing.assert_allclose(applied[1:3], u[1:3], rtol=0, atol=scale_rp)
        # HiGHS solves to its feasibility tolerances (absolute, in N here), not to rounding.
        assert applied[0] == pytest.approx(thrust, rel=1e-7, abs=_thrust_tol())
    else:
        # Roll/pitch beyond the rotors at any thrust: same direction, scaled down.
        assert abs(applied[1]) < abs(u[1]) + scale_rp and abs(applied[2]) < abs(u[2]) + scale_rp
        # The scale factor from the larger component (a tiny one carries only rounding).
        big = 1 if abs(u[1]) >= abs(u[2]) else 2
        k = abs(applied[big]) / abs(u[big])
        np.testing.assert_allclose(applied[1:3], k * np.array(u[1:3]), rtol=1e-9,
                                   atol=1e-9 * abs(applied[big]))
        assert applied[0] == pytest.approx(2 * params.b * (params.w_min**2 + params.w_max**2),
                                           rel=1e-12)
    # Yaw gets what is left with thrust, roll and pitch as applied: the command clipped to the
    # realisable interval (it never changes the other three).
    y_lo, y_hi = _lp_oracle_yaw_range(params, applied[:3])
    yaw_tol = _yaw_tol(params)
    assert y_lo <= yaw_tol and y_hi >= -yaw_tol
    assert applied[3] == pytest.approx(min(max(u[3], y_lo), y_hi), rel=1e-7, abs=yaw_tol)
    # The kernel's own yaw limits are the same interval.
    lo, hi = yaw_limits(mixer_coefficients(params), *u[:3])
    assert (lo, hi) == pytest.approx((y_lo, y_hi), rel=1e-7, abs=yaw_tol)


def test_priority_gives_up_yaw_first():
    # The failure: an unrealisable yaw command. Clipping each rotor puts one diagonal pair
    # at w_max and the other at 0 -- twice the hover thrust whatever u1 asks; the priority
    # allocation keeps the thrust and gives the yaw what is left.
    p = QuadrotorParams()
    hover = p.m * p.g
    u = [hover, 0.0, 0.0, -1.2]
    _, clipped, _ = mix_inputs(p.replace(allocation="clip"), u)
    _, applied, _ = mix_inputs(p, u)
    assert clipped[0] == pytest.approx(2 * hover, rel=1e-12)
    assert applied[0] == pytest.approx(hover, rel=1e-12)
    assert applied[1:3] == pytest.approx([0.0, 0.0], abs=1e-15)
    # At hover each rotor sits at a quarter of the weight: yaw can take the slow pair to 0.
    assert applied[3] == pytest.approx(-p.d * hover / p.b, rel=1e-12)


def test_priority_trades_thrust_for_roll_at_full_throttle():
    p = QuadrotorParams()
    max_thrust = 4 * p.b * p.w_max**2
    roll = 0.3  # N m
    _, applied, _ = mix_inputs(p, [max_thrust, roll, 0.0, 0.0])
    assert applied[1] == pytest.approx(roll, rel=1e-12)
    # Rotors 2 and 4 at t -+ r with t + r = w_max^2: thrust reduced by exactly 4 b r.
    r = roll / (2 * p.l * p.b)
    assert applied[0] == pytest.approx(max_thrust - 4 * p.b * r, rel=1e-12)


def test_priority_equals_the_plain_inverse_when_realisable():
    p = QuadrotorParams()
    u = [p.m * p.g * 1.3, 0.05, -0.08, 0.01]
    w_prio, a_prio, r_prio = mix_inputs(p, u)
    w_clip, a_clip, r_clip = mix_inputs(p.replace(allocation="clip"), u)
    np.testing.assert_array_equal(w_prio, w_clip)
    np.testing.assert_array_equal(a_prio, a_clip)
    assert r_prio == r_clip


def test_yaw_limits_without_rotor_limits_are_infinite():
    lo, hi = yaw_limits(mixer_coefficients(QuadrotorParams().unlimited()), 10, 0, 0)
    assert lo == -math.inf and hi == math.inf
