"""The paper's reduced quadrotor model, eq. (3)-(6), as one compiled kernel.

State, paper order: ``x = (phi, dphi, theta, dtheta, psi, dpsi, x, dx, y, dy, z, dz)`` in rad,
rad/s, m, m/s. Inputs: ``u1`` total thrust in N, ``u2, u3, u4`` roll, pitch and yaw torques in
N m (SI torques: eq. (5) already contains the arm length ``l``, so the input gains are
``b1 = 1/Ix``, ``b2 = 1/Iy``, ``b3 = 1/Iz``). Each correction of the printed equations is listed
in docs/paper-notes.md ("Model and parameters").

With ``p[P_GROUND] == 0`` the kernel is exactly ``f(x) + g(x) u`` (drift plus input gain times
input); the controllers evaluate it with ``u = 0`` and zero disturbance to obtain the drift terms
of their equivalent control.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .params import (
    P_FRICTION_ABS,
    P_G,
    P_GROUND,
    P_GYRO_PITCH_SIGN,
    P_IX,
    P_IY,
    P_IZ,
    P_JR,
    P_KAPPA1,
    P_KAPPA2,
    P_KAPPA3,
    P_KAPPA4,
    P_KAPPA5,
    P_KAPPA6,
    P_M,
)

# Indices of the state vector (paper order).
X_PHI, X_DPHI, X_THETA, X_DTHETA, X_PSI, X_DPSI = range(6)
X_X, X_DX, X_Y, X_DY, X_Z, X_DZ = range(6, 12)
N_STATES = 12
STATE_NAMES = ("phi", "dphi", "theta", "dtheta", "psi", "dpsi", "x", "dx", "y", "dy", "z", "dz")


@njit(cache=True, inline="always")
def _friction(rate, physical):
    # Eq. (4) prints kappa * rate**2; the physical variant always opposes the motion.
    if physical:
        return rate * abs(rate)
    return rate * rate


# Layout of the coefficient tuple returned by model_coefficients (the a_i, b_i of eq. (6)).
C_A1, C_A2, C_A3, C_A4, C_A5, C_A6, C_A7, C_A8, C_A9, C_A10, C_A11 = range(11)
C_B1, C_B2, C_B3, C_INV_M, C_G, C_FRICTION_ABS, C_GROUND = range(11, 18)


@njit(cache=True, nogil=True)
def model_coefficients(p):
    """The coefficients of eq. (6) from the parameter array, as a tuple of 18 floats.

    ``a1 = (Iy - Iz)/Ix, a2 = -kappa4/Ix, a3 = -Jr/Ix, a4 = (Iz - Ix)/Iy, a5 = -kappa5/Iy,
    a6 = +-Jr/Iy`` (sign from ``p[P_GYRO_PITCH_SIGN]``; the paper prints ``-``), ``a7 = (Ix -
    Iy)/Iz, a8 = -kappa6/Iz, a9..a11 = -kappa1..3/m``, ``b1 = 1/Ix, b2 = 1/Iy, b3 = 1/Iz``
    (the paper prints ``l/Ix, l/Iy, 1/I``), then ``1/m``, ``g`` and the friction and ground
    flags. Computing them once per flight keeps divisions out of the integration loop.
    """
    ix = p[P_IX]
    iy = p[P_IY]
    iz = p[P_IZ]
    m = p[P_M]
    jr = p[P_JR]
    return (
        (iy - iz) / ix, -p[P_KAPPA4] / ix, -jr / ix,
        (iz - ix) / iy, -p[P_KAPPA5] / iy, p[P_GYRO_PITCH_SIGN] * jr / iy,
        (ix - iy) / iz, -p[P_KAPPA6] / iz,
        -p[P_KAPPA1] / m, -p[P_KAPPA2] / m, -p[P_KAPPA3] / m,
        1.0 / ix, 1.0 / iy, 1.0 / iz, 1.0 / m, p[P_G],
        p[P_FRICTION_ABS], p[P_GROUND],
    )


@njit(cache=True, nogil=True, inline="always")
def rates(c, x, u1, u2, u3, u4, omega_r, d_z, d_phi, d_theta, d_psi):
    """The time derivative of the state as a 12-tuple: eq. (6) with the corrections of
    docs/paper-notes.md. This is the one implementation of the model; :func:`derivatives` wraps
    it for arrays.

    Scalars and tuples only (no arrays in or out): in numba's compiled loops this avoids the
    reference counting of array arguments, which cost as much as the physics itself.

    Parameters
    ----------
    c : tuple
        :func:`model_coefficients` of the vehicle.
    x : tuple or array of 12 floats
        State, paper order.
    u1, u2, u3, u4 : float
        Applied inputs: thrust N, roll, pitch, yaw torques N m.
    omega_r : float
        Residual rotor speed, rad/s.
    d_z, d_phi, d_theta, d_psi : float
        Disturbance: earth-frame vertical force N, body torques N m.
    """
    physical_friction = c[C_FRICTION_ABS] == 1.0
    phi = x[X_PHI]
    dphi = x[X_DPHI]
    theta = x[X_THETA]
    dtheta = x[X_DTHETA]
    psi = x[X_PSI]
    dpsi = x[X_DPSI]

    # Trigonometry once per call (the translational rows share it).
    cphi = math.cos(phi)
    sphi = math.sin(phi)
    cth = math.cos(theta)
    sth = math.sin(theta)
    cpsi = math.cos(psi)
    spsi = math.sin(psi)

    # Rotational dynamics, eq. (6) rows 2, 4, 6. Eq. (4) prints dphi*dpsi in roll; the
    # rigid-body term, and eq. (6), is dtheta*dpsi. Disturbance torques add to the inputs.
    ddphi = (c[C_A1] * dtheta * dpsi                        # a1 x4 x6
             + c[C_A3] * omega_r * dtheta                   # a3 Omega_r x4
             + c[C_A2] * _friction(dphi, physical_friction)  # a2 x2^2
             + c[C_B1] * (u2 + d_phi))                      # b1 u2
    ddtheta = (c[C_A4] * dphi * dpsi                        # a4 x2 x6
               + c[C_A6] * omega_r * dphi                   # a6 Omega_r x2
               + c[C_A5] * _friction(dtheta, physical_friction)  # a5 x4^2
               + c[C_B2] * (u3 + d_theta))                  # b2 u3
    ddpsi = (c[C_A7] * dphi * dtheta                        # a7 x2 x4
             + c[C_A8] * _friction(dpsi, physical_friction)  # a8 x6^2
             + c[C_B3] * (u4 + d_psi))                      # b3 u4

    # Translational dynamics, eq. (3) / eq. (6) rows 8, 10, 12; the vertical disturbance is an
    # earth-frame force.
    thrust = u1 * c[C_INV_M]
    vx = x[X_DX]
    vy = x[X_DY]
    vz = x[X_DZ]
    ddx = c[C_A9] * vx + (cphi * cpsi * sth + sphi * spsi) * thrust
    ddy = c[C_A10] * vy + (cphi * spsi * sth - sphi * cpsi) * thrust
    ddz = c[C_A11] * vz + cphi * cth * thrust - c[C_G] + d_z * c[C_INV_M]
    if c[C_GROUND] == 1.0 and x[X_Z] <= 0.0 and vz <= 0.0 and ddz < 0.0:
        # Normal force of the ground: it pushes, never pulls.
        ddz = 0.0
    return (dphi, ddphi, dtheta, ddtheta, dpsi, ddpsi, vx, ddx, vy, ddy, vz, ddz)


@njit(cache=True, nogil=True, inline="always")
def derivatives_from_coefficients(c, x, u, omega_r, dist, dx):
    """:func:`derivatives` with the coefficients of :func:`model_coefficients` precomputed;
    same arguments otherwise."""
    r = rates(c, x, u[0], u[1], u[2], u[3], omega_r, dist[0], dist[1], dist[2], dist[3])
    for i in range(N_STATES):
        dx[i] = r[i]


@njit(cache=True, nogil=True)
def derivatives(p, x, u, omega_r, dist, dx):
    """Time derivative of the 12-state, eq. (6) with the corrections of docs/paper-notes.md.

    Parameters
    ----------
    p : float64[N_PARAMS]
        ``QuadrotorParams.to_array()``.
    x : float64[12]
        State, paper order (rad, rad/s, m, m/s).
    u : float64[4]
        Inputs APPLIED to the plant: u1 thrust in N, u2..u4 body torques in N m.
    omega_r : float
        Residual rotor speed ``w1 - w2 + w3 - w4``, rad/s (gyroscopic terms).
    dist : float64[4]
        External disturbance in channel order (z, phi, theta, psi): an earth-frame vertical force
        in N (adds ``dist[0]/m`` to ``zdd``) and body torques in N m (add ``dist[i]/I_i``).
    dx : float64[12]
        Output: the derivative of ``x``.

    Notes
    -----
    With ``p[P_GROUND] == 0`` this is exactly drift ``f(x)`` plus input gain times ``u``.
    Ground contact (``p[P_GROUND] == 1``): while ``z <= 0`` and ``dz <= 0`` a downward net
    vertical acceleration is cancelled by the normal force, so a vehicle at rest stays at rest
    until the upward force exceeds its weight. The simulator also projects the state after each
    integration step (``z < 0 -> z = 0``, ``dz -> max(dz, 0)``). There is no ground friction on
    x and y and no ground reaction torque.
    """
    derivatives_from_coefficients(model_coefficients(p), x, u, omega_r, dist, dx)


@njit(cache=True, nogil=True, inline="always")
def ground_projection(c, x):
    """Keep the vehicle on or above the ground after an integration step: with ground contact
    (coefficients ``c`` of :func:`model_coefficients`), ``z < 0 -> z = 0`` and ``dz -> max(dz,
    0)`` (a fully inelastic touch-down). ``x`` is a 12-tuple; returns the projected tuple."""
    if c[C_GROUND] == 1.0 and x[X_Z] < 0.0:
        return x[:X_Z] + (0.0, max(x[X_DZ], 0.0))
    return x


def state_derivative(params, x, u, omega_r: float = 0.0, dist=None) -> np.ndarray:
    """Python convenience wrapper of :func:`derivatives` (one call, allocates its output).

    Parameters
    ----------
    params : QuadrotorParams
        The vehicle.
    x : array_like, shape (12,)
        State, paper order.
    u : array_like, shape (4,)
        Applied inputs (N, N m, N m, N m).
    omega_r : float
        Residual rotor speed, rad/s.
    dist : array_like, shape (4,), optional
        Disturbance in channel order (z force N, roll/pitch/yaw torques N m).

    Returns
    -------
    numpy.ndarray, shape (12,)
    """
    from .errors import ConfigError

    xs = np.ascontiguousarray(x, dtype=np.float64)
    us = np.ascontiguousarray(u, dtype=np.float64)
    ds = np.zeros(4) if dist is None else np.ascontiguousarray(dist, dtype=np.float64)
    if xs.shape != (N_STATES,):
        raise ConfigError(f"x has shape {xs.shape}: expected (12,) in paper order")
    if us.shape != (4,):
        raise ConfigError(f"u has shape {us.shape}: expected (4,) = (u1, u2, u3, u4)")
    if ds.shape != (4,):
        raise ConfigError(f"dist has shape {ds.shape}: expected (4,) in channel order")
    out = np.zeros(N_STATES)
    derivatives(params.to_array(), xs, us, float(omega_r), ds, out)
    return out
