"""The paper's reduced quadrotor model, eq. (3)-(6), as one compiled kernel.

State, paper order: ``x = (phi, dphi, theta, dtheta, psi, dpsi, x, dx, y, dy, z, dz)`` in rad,
rad/s, m, m/s. Inputs: ``u1`` total thrust in N, ``u2, u3, u4`` roll, pitch and yaw torques in
N m (SI torques: eq. (5) already contains the arm length ``l``, so the input gains are
``b1 = 1/Ix``, ``b2 = 1/Iy``, ``b3 = 1/Iz``). Each correction of the printed equations is listed
in docs/paper-notes.md ("Model and parameters").

Without ground contact the kernel is exactly ``f(x) + g(x) u`` (drift plus input gain times
input); the controllers evaluate it with ``u = 0`` and zero disturbance, on coefficients built
with ``ground=False``, to obtain the drift terms of their equivalent control.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import numpy.typing as npt
from numba import njit

from .channels import (  # noqa: F401  (STATE_NAMES re-exported)
    N_STATES,
    STATE_NAMES,
    X_DPHI,
    X_DPSI,
    X_DTHETA,
    X_DX,
    X_DY,
    X_DZ,
    X_PHI,
    X_PSI,
    X_THETA,
    X_Z,
)

if TYPE_CHECKING:
    from .params import QuadrotorParams


@njit(cache=True, inline="always")
def _friction(rate, physical):
    # Eq. (4) prints kappa * rate**2; the physical variant always opposes the motion.
    if physical:
        return rate * abs(rate)
    return rate * rate


class ModelCoefficients(NamedTuple):
    """The coefficients of eq. (6) as the compiled model reads them (computed once per flight).

    ``a1 = (Iy - Iz)/Ix``, ``a2 = -kappa4/Ix``, ``a3 = -Jr/Ix``, ``a4 = (Iz - Ix)/Iy``,
    ``a5 = -kappa5/Iy``, ``a6 = +-Jr/Iy`` (the paper prints ``-``; docs/paper-notes.md M5),
    ``a7 = (Ix - Iy)/Iz``, ``a8 = -kappa6/Iz``, ``a9..a11 = -kappa1..3/m``, input gains
    ``b1 = 1/Ix``, ``b2 = 1/Iy``, ``b3 = 1/Iz`` (the paper prints ``l/Ix, l/Iy, 1/I``; M3, M4),
    then ``1/m`` (1/kg), ``g`` (m/s^2) and the friction and ground switches.
    """

    a1: float
    a2: float
    a3: float
    a4: float
    a5: float
    a6: float
    a7: float
    a8: float
    a9: float
    a10: float
    a11: float
    b1: float
    b2: float
    b3: float
    inv_m: float
    g: float
    physical_friction: bool
    ground: bool


def model_coefficients(params: QuadrotorParams, ground: bool | None = None
                       ) -> ModelCoefficients:
    """The :class:`ModelCoefficients` of a vehicle; ``ground`` overrides its ground contact (the
    controllers evaluate the drift without it)."""
    p = params
    return ModelCoefficients(
        a1=(p.Iy - p.Iz) / p.Ix, a2=-p.kappa4 / p.Ix, a3=-p.Jr / p.Ix,
        a4=(p.Iz - p.Ix) / p.Iy, a5=-p.kappa5 / p.Iy,
        a6=(1.0 if p.gyro_pitch == "physical" else -1.0) * p.Jr / p.Iy,
        a7=(p.Ix - p.Iy) / p.Iz, a8=-p.kappa6 / p.Iz,
        a9=-p.kappa1 / p.m, a10=-p.kappa2 / p.m, a11=-p.kappa3 / p.m,
        b1=1.0 / p.Ix, b2=1.0 / p.Iy, b3=1.0 / p.Iz, inv_m=1.0 / p.m, g=float(p.g),
        physical_friction=p.friction == "physical",
        ground=bool(p.ground if ground is None else ground))


@njit(cache=True, nogil=True, inline="always")
def rates(c, x, u1, u2, u3, u4, omega_r, d_z, d_phi, d_theta, d_psi, wind_x=0.0, wind_y=0.0,
          wind_z=0.0):
    """The time derivative of the state as a 12-tuple: eq. (6) with the corrections of
    docs/paper-notes.md. This is the one implementation of the model; :func:`derivatives` wraps
    it for arrays.

    Scalars and tuples only (no arrays in or out): in numba's compiled loops this avoids the
    reference counting of array arguments, which cost as much as the physics itself.

    Parameters
    ----------
    c : ModelCoefficients
        :func:`model_coefficients` of the vehicle.
    x : tuple or array of 12 floats
        State, paper order.
    u1, u2, u3, u4 : float
        Applied inputs: thrust N, roll, pitch, yaw torques N m.
    omega_r : float
        Residual rotor speed, rad/s.
    d_z, d_phi, d_theta, d_psi : float
        Disturbance: earth-frame vertical force N, body torques N m.
    wind_x, wind_y, wind_z : float
        Wind velocity in the earth frame, m/s: the drag of eq. (3) acts on the air-relative
        velocity (fuzzysmc.plants.wind).
    """
    physical_friction = c.physical_friction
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
    ddphi = (c.a1 * dtheta * dpsi                        # a1 x4 x6
             + c.a3 * omega_r * dtheta                   # a3 Omega_r x4
             + c.a2 * _friction(dphi, physical_friction)  # a2 x2^2
             + c.b1 * (u2 + d_phi))                      # b1 u2
    ddtheta = (c.a4 * dphi * dpsi                        # a4 x2 x6
               + c.a6 * omega_r * dphi                   # a6 Omega_r x2
               + c.a5 * _friction(dtheta, physical_friction)  # a5 x4^2
               + c.b2 * (u3 + d_theta))                  # b2 u3
    ddpsi = (c.a7 * dphi * dtheta                        # a7 x2 x4
             + c.a8 * _friction(dpsi, physical_friction)  # a8 x6^2
             + c.b3 * (u4 + d_psi))                      # b3 u4

    # Translational dynamics, eq. (3) / eq. (6) rows 8, 10, 12; the vertical disturbance is an
    # earth-frame force.
    thrust = u1 * c.inv_m
    vx = x[X_DX]
    vy = x[X_DY]
    vz = x[X_DZ]
    ddx = c.a9 * (vx - wind_x) + (cphi * cpsi * sth + sphi * spsi) * thrust
    ddy = c.a10 * (vy - wind_y) + (cphi * spsi * sth - sphi * cpsi) * thrust
    ddz = c.a11 * (vz - wind_z) + cphi * cth * thrust - c.g + d_z * c.inv_m
    if c.ground and x[X_Z] <= 0.0 and vz <= 0.0 and ddz < 0.0:
        # Normal force of the ground: it pushes, never pulls.
        ddz = 0.0
    return (dphi, ddphi, dtheta, ddtheta, dpsi, ddpsi, vx, ddx, vy, ddy, vz, ddz)


@njit(cache=True, nogil=True)
def derivatives(c, x, u, omega_r, dist, dx):
    """Time derivative of the 12-state, eq. (6) with the corrections of docs/paper-notes.md:
    the array form of :func:`rates`.

    Parameters
    ----------
    c : ModelCoefficients
        :func:`model_coefficients` of the vehicle.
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
    Without ground contact (``c.ground`` false) this is exactly drift ``f(x)`` plus input gain
    times ``u``. With it, while ``z <= 0`` and ``dz <= 0`` a downward net vertical acceleration
    is cancelled by the normal force, so a vehicle at rest stays at rest until the upward force
    exceeds its weight. The simulator also projects the state after each integration step
    (``z < 0 -> z = 0``, ``dz -> max(dz, 0)``). There is no ground friction on x and y and no
    ground reaction torque.
    """
    r = rates(c, x, u[0], u[1], u[2], u[3], omega_r, dist[0], dist[1], dist[2], dist[3])
    for i in range(N_STATES):
        dx[i] = r[i]


@njit(cache=True, nogil=True, inline="always")
def ground_projection(c, x):
    """Keep the vehicle on or above the ground after an integration step: with ground contact
    (coefficients ``c`` of :func:`model_coefficients`), ``z < 0 -> z = 0`` and ``dz -> max(dz,
    0)`` (a fully inelastic touch-down). ``x`` is a 12-tuple; returns the projected tuple."""
    if c.ground and x[X_Z] < 0.0:
        return x[:X_Z] + (0.0, max(x[X_DZ], 0.0))
    return x


def state_derivative(params: QuadrotorParams, x: npt.ArrayLike, u: npt.ArrayLike,
                     omega_r: float = 0.0, dist: npt.ArrayLike | None = None
                     ) -> np.ndarray:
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
    derivatives(model_coefficients(params), xs, us, float(omega_r), ds, out)
    return out
