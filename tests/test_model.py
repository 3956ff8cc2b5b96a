"""Plant kernel eq. (3)-(6): checked against an independent rigid-body formulation and against
equilibria and analytic limits."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzysmc import QuadrotorParams
from fuzzysmc.model import derivatives, model_coefficients, state_derivative


def rigid_body_oracle(params: QuadrotorParams, x, u, omega_r, dist):
    """The reduced model written independently in vector form: Euler's equations with the Euler
    rates standing in for the body rates, the rotor gyroscopic torque -omega x (0, 0, Jr Omega_r),
    thrust along the third column of R (eq. (1)), linear drag, gravity."""
    phi, theta, psi = x[0], x[2], x[4]
    omega = np.array([x[1], x[3], x[5]])
    inertia = np.diag([params.Ix, params.Iy, params.Iz])
    friction_kappa = np.array([params.kappa4, params.kappa5, params.kappa6])
    if params.friction == "physical":
        friction = friction_kappa * omega * np.abs(omega)
    else:
        friction = friction_kappa * omega**2
    gyro = -np.cross(omega, np.array([0.0, 0.0, params.Jr * omega_r]))
    if params.gyro_pitch == "paper":
        gyro[1] = -gyro[1]
    torque = np.array(u[1:4]) + np.array(dist[1:4])
    domega = np.linalg.solve(inertia, -np.cross(omega, inertia @ omega) + gyro - friction + torque)
    c, s = math.cos, math.sin
    r3 = np.array([c(phi) * s(theta) * c(psi) + s(psi) * s(phi),
                   c(phi) * s(theta) * s(psi) - s(phi) * c(psi),
                   c(phi) * c(theta)])
    vel = np.array([x[7], x[9], x[11]])
    kappa = np.array([params.kappa1, params.kappa2, params.kappa3])
    acc = (r3 * u[0] - kappa * vel + np.array([0.0, 0.0, dist[0]])) / params.m
    acc[2] -= params.g
    out = np.zeros(12)
    out[0:6:2] = omega
    out[1:6:2] = domega
    out[6::2] = vel
    out[7::2] = acc
    return out


finite = st.floats(-3.0, 3.0, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(x=st.lists(finite, min_size=12, max_size=12),
       u=st.lists(st.floats(-20.0, 20.0), min_size=4, max_size=4),
       omega_r=st.floats(-300.0, 300.0),
       dist=st.lists(st.floats(-2.0, 2.0), min_size=4, max_size=4),
       gyro=st.sampled_from(["physical", "paper"]),
       friction=st.sampled_from(["paper", "physical"]),
       inertia=st.tuples(st.floats(0.002, 0.02), st.floats(0.002, 0.02), st.floats(0.002, 0.02)))
def test_derivatives_match_rigid_body_oracle(x, u, omega_r, dist, gyro, friction, inertia):
    # Three different inertias: with Ix = Iy (Table IV) the yaw coupling (Ix - Iy)/Iz vanishes
    # and a wrong coupling term in it would go unseen.
    ix, iy, iz = inertia
    params = QuadrotorParams(gyro_pitch=gyro, friction=friction, ground=False, Ix=ix, Iy=iy,
                             Iz=iz)
    got = state_derivative(params, x, u, omega_r, dist)
    want = rigid_body_oracle(params, np.array(x), u, omega_r, dist)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-9)


def test_hover_is_an_equilibrium():
    p = QuadrotorParams()
    x = np.zeros(12)
    x[10] = 1.0
    dx = state_derivative(p, x, [p.m * p.g, 0.0, 0.0, 0.0])
    # Rounding level only: the coefficients 1/m, 1/I are precomputed (eq. (6) a_i, b_i).
    np.testing.assert_allclose(dx, 0.0, rtol=0, atol=1e-14)


def test_pure_yaw_torque_gives_psi_ddot_u4_over_iz():
    p = QuadrotorParams()
    x = np.zeros(12)
    x[10] = 2.0
    u4 = 0.013
    dx = state_derivative(p, x, [p.m * p.g, 0.0, 0.0, u4], omega_r=37.0)
    assert dx[5] == pytest.approx(u4 / p.Iz, rel=1e-15)
    np.testing.assert_allclose(np.delete(dx, 5), 0.0, rtol=0, atol=1e-14)


def test_disturbance_scaling_per_channel():
    p = QuadrotorParams(ground=False)
    x = np.zeros(12)
    base = state_derivative(p, x, [p.m * p.g, 0, 0, 0])
    dist = np.array([-2.0, 0.05, 0.05, 0.02])
    dx = state_derivative(p, x, [p.m * p.g, 0, 0, 0], dist=dist)
    diff = dx - base
    np.testing.assert_allclose(diff[[11, 1, 3, 5]],
                               dist / np.array([p.m, p.Ix, p.Iy, p.Iz]), rtol=1e-14)
    assert np.all(np.delete(diff, [11, 1, 3, 5]) == 0.0)


def test_gyroscopic_pitch_sign_options():
    x = np.zeros(12)
    x[1] = 2.0  # dphi
    phys = state_derivative(QuadrotorParams(gyro_pitch="physical"), x, [0, 0, 0, 0], 100.0)
    paper = state_derivative(QuadrotorParams(gyro_pitch="paper"), x, [0, 0, 0, 0], 100.0)
    p = QuadrotorParams()
    assert phys[3] == pytest.approx(+p.Jr / p.Iy * 100.0 * 2.0)
    assert paper[3] == pytest.approx(-p.Jr / p.Iy * 100.0 * 2.0)


def test_friction_options_differ_only_for_negative_rates():
    x = np.zeros(12)
    x[10] = 1.0
    x[5] = -3.0  # dpsi < 0
    printed = state_derivative(QuadrotorParams(friction="paper"), x, [0, 0, 0, 0])
    physical = state_derivative(QuadrotorParams(friction="physical"), x, [0, 0, 0, 0])
    p = QuadrotorParams()
    assert printed[5] == pytest.approx(-p.kappa6 / p.Iz * 9.0)    # speeds the spin up
    assert physical[5] == pytest.approx(+p.kappa6 / p.Iz * 9.0)   # opposes the motion


class TestGroundContact:
    def test_resting_below_weight_has_no_vertical_acceleration(self):
        p = QuadrotorParams()
        dx = state_derivative(p, np.zeros(12), [0.5 * p.m * p.g, 0, 0, 0])
        assert dx[10] == 0.0 and dx[11] == 0.0

    def test_above_weight_lifts_off(self):
        p = QuadrotorParams()
        u1 = 1.2 * p.m * p.g
        dx = state_derivative(p, np.zeros(12), [u1, 0, 0, 0])
        assert dx[11] == pytest.approx(u1 / p.m - p.g, rel=1e-14)

    def test_in_the_air_falls(self):
        p = QuadrotorParams()
        x = np.zeros(12)
        x[10] = 1e-6
        dx = state_derivative(p, x, [0, 0, 0, 0])
        assert dx[11] == -p.g

    def test_ground_off_gives_the_pure_model(self):
        # The controllers rely on ground = 0 meaning "nothing hidden": drift + gain * u.
        c = model_coefficients(QuadrotorParams(), ground=False)
        dx = np.zeros(12)
        derivatives(c, np.zeros(12), np.zeros(4), 0.0, np.zeros(4), dx)
        assert dx[11] == -9.81
