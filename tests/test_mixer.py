"""Rotor allocation eq. (5), its inverse, saturation and the residual rotor speed."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzysmc import QuadrotorParams
from fuzzysmc.mixer import allocation_matrix, inverse_allocation, mix, mix_inputs


def test_allocation_matrix_is_eq5():
    a = allocation_matrix(2.0, 3.0, 0.5)
    np.testing.assert_array_equal(a, [[2, 2, 2, 2], [0, -1, 0, 1], [-1, 0, 1, 0], [3, -3, 3, -3]])


@settings(max_examples=100, deadline=None)
@given(w=st.lists(st.floats(0.0, 800.0), min_size=4, max_size=4))
def test_inverse_allocation_round_trip(w):
    params = QuadrotorParams()
    p = params.to_array()
    w2 = np.array(w) ** 2
    u = allocation_matrix(params.b, params.d, params.l) @ w2
    back = np.zeros(4)
    inverse_allocation(p, u, back)
    np.testing.assert_allclose(back, w2, rtol=1e-9, atol=1e-7 * max(1.0, w2.max()))


def test_inverse_matches_linalg():
    params = QuadrotorParams()
    a = allocation_matrix(params.b, params.d, params.l)
    u = np.array([12.0, 0.3, -0.2, 0.04])
    back = np.zeros(4)
    inverse_allocation(params.to_array(), u, back)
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
def test_saturation_applies_what_clipped_rotors_produce(u):
    params = QuadrotorParams(w_min=50.0)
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
    p = QuadrotorParams()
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
    p = QuadrotorParams().to_array()
    w = np.full(4, np.nan)
    u = np.full(4, np.nan)
    r = mix(p, np.array([10.0, 0.0, 0.0, 0.0]), w, u)
    assert np.all(np.isfinite(w)) and np.all(np.isfinite(u)) and math.isfinite(r)
