"""Compiled outer loop of the position controller: from a trajectory sample to the attitude and
altitude references of the inner sliding mode law (docs/position.md derives every line).

:func:`position_update` is called by :func:`fuzzysmc.control.laws.controller_update` before
the inner law (:func:`fuzzysmc.control.sliding.sliding_mode_update`) of a
:class:`fuzzysmc.PositionController`; its data are named here, where it reads them:
:class:`PositionConfig` and the memory :data:`POSITION_MEMORY`.

Conventions
-----------
* ``traj`` is a (5, 4) trajectory sample: row ``k`` the k-th time derivative (position,
  velocity, acceleration, jerk, snap) of the flat outputs ``(x, y, z, yaw)``
  (:meth:`fuzzysmc.trajectories.Trajectory.flat_outputs`).
* Errors ``e = p - p_ref`` (the sign of eq. 16). Horizontal law, per axis:
  ``a_fb = -kp e - kd de - ki integral(e dt)``.
* Desired specific thrust (thrust per unit mass, earth frame), from eq. (3) solved for the
  thrust: ``f = a_ref + a_fb - D v + g e_z`` with ``D = diag(a9, a10, a11)`` (translational
  drag of the nominal model, on the measured velocity). There is no outer z feedback: the inner
  altitude law tracks ``z_ref`` itself.
* Its first and second time derivatives from the trajectory's jerk ``j`` and snap ``s``
  (differential flatness): those of the feed-forward, ``f' = j - D a_ref``, ``f'' = s - D j``.
  The feedback part of ``f`` is not differentiated: the outer loop is kept slow next to the
  inner one (time-scale separation, docs/position.md "Gains").
* Tilt limit: the horizontal part of ``f`` is scaled down to ``|f_h| = f_z tan(max_tilt)``
  (its direction and the vertical part kept: altitude first), derivatives through the same map;
  ``f_z`` is floored at ``f_z_min``.
* Attitude from the thrust direction for the reference yaw (ZYX Euler angles of eq. 1):
  ``f1 = cos(psi) fx + sin(psi) fy = T cos(phi) sin(theta)``, ``f2 = sin(psi) fx - cos(psi) fy
  = T sin(phi)``, ``f3 = fz = T cos(phi) cos(theta)``, hence ``theta_d = atan2(f1, f3)``,
  ``phi_d = atan2(f2, sqrt(f1^2 + f3^2))``, and their first two derivatives exactly.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from ..channels import X_DX, X_DY, X_DZ, X_X, X_Y

#: What the outer loop remembers between samples (one record).
POSITION_MEMORY = np.dtype([
    ("started", np.bool_),          # a first sample has been processed
    ("t_prev", np.float64),         # its time, s
    ("integral_x", np.float64),     # integral of the x error, m s
    ("integral_y", np.float64),     # integral of the y error, m s
    ("limited", np.bool_),          # the tilt limit bound at the previous sample
], align=True)


class PositionConfig(NamedTuple):
    """The configuration of :func:`position_update` (built by
    :meth:`fuzzysmc.PositionController.position_config`)."""

    kp: float                       # 1/s^2
    kd: float                       # 1/s
    ki: float                       # 1/s^3
    tan_max_tilt: float             # tan of the tilt limit
    fz_min: float                   # floor of the vertical specific thrust, m/s^2
    anti_windup: bool               # hold the integral while the tilt limit binds
    drag_x: float                   # a9, a10, a11 of eq. (6), 1/s
    drag_y: float
    drag_z: float
    g: float                        # m/s^2


def unused_position_config() -> PositionConfig:
    """A neutral placeholder for controllers without an outer loop."""
    return PositionConfig(0.0, 0.0, 0.0, 1.0, 1.0, False, 0.0, 0.0, 0.0, 0.0)


@njit(cache=True, nogil=True, inline="always")
def _limit_tilt(tanm, fx, fy, fz, dfx, dfy, dfz, ddfx, ddfy, ddfz):
    """Scale the horizontal part of (f, f', f'') to the cone ``|f_h| <= fz tanm``; returns the
    limited nine values and whether the limit bound."""
    h = math.sqrt(fx * fx + fy * fy)
    if h <= fz * tanm:
        return fx, fy, dfx, dfy, ddfx, ddfy, False
    # f_h = fz tanm u with the unit vector u = f_h / h; u' and u'' by the quotient rule.
    ux = fx / h
    uy = fy / h
    hd = ux * dfx + uy * dfy                        # h'
    dux = (dfx - ux * hd) / h
    duy = (dfy - uy * hd) / h
    # h'' = u' . f_h' + u . f_h''
    hdd = dux * dfx + duy * dfy + ux * ddfx + uy * ddfy
    ddux = (ddfx - dux * hd - ux * hdd) / h - dux * hd / h
    dduy = (ddfy - duy * hd - uy * hdd) / h - duy * hd / h
    return (fz * tanm * ux, fz * tanm * uy,
            tanm * (dfz * ux + fz * dux), tanm * (dfz * uy + fz * duy),
            tanm * (ddfz * ux + 2.0 * dfz * dux + fz * ddux),
            tanm * (ddfz * uy + 2.0 * dfz * duy + fz * dduy), True)


@njit(cache=True, nogil=True, inline="always")
def attitude_from_thrust(fx, fy, fz, dfx, dfy, dfz, ddfx, ddfy, ddfz, psi, dpsi, ddpsi):
    """Roll and pitch that point the thrust along ``f`` at yaw ``psi``, with their first two
    time derivatives from those of ``f`` and ``psi`` (docs/position.md, "Differential
    flatness"). Returns ``(phi, dphi, ddphi, theta, dtheta, ddtheta)``; needs ``fz > 0``."""
    c = math.cos(psi)
    s = math.sin(psi)
    # f in the frame turned by psi about z (f1 forward, f2 to the left reversed).
    f1 = c * fx + s * fy
    f2 = s * fx - c * fy
    g1 = c * dfx + s * dfy                          # the same rotation of f' and f''
    g2 = s * dfx - c * dfy
    h1 = c * ddfx + s * ddfy
    h2 = s * ddfx - c * ddfy
    df1 = g1 - dpsi * f2
    df2 = g2 + dpsi * f1
    ddf1 = h1 - dpsi * g2 - ddpsi * f2 - dpsi * df2
    ddf2 = h2 + dpsi * g1 + ddpsi * f1 + dpsi * df1
    f3 = fz
    df3 = dfz
    ddf3 = ddfz

    # theta = atan2(f1, f3)
    rho2 = f1 * f1 + f3 * f3
    num = f3 * df1 - f1 * df3
    drho2 = 2.0 * (f1 * df1 + f3 * df3)
    theta = math.atan2(f1, f3)
    dtheta = num / rho2
    ddtheta = (f3 * ddf1 - f1 * ddf3) / rho2 - num * drho2 / (rho2 * rho2)

    # phi = atan2(f2, rho), rho = sqrt(f1^2 + f3^2)
    rho = math.sqrt(rho2)
    drho = 0.5 * drho2 / rho
    ddrho = (df1 * df1 + f1 * ddf1 + df3 * df3 + f3 * ddf3 - drho * drho) / rho
    t2 = rho2 + f2 * f2
    m = rho * df2 - f2 * drho
    dt2 = drho2 + 2.0 * f2 * df2
    phi = math.atan2(f2, rho)
    dphi = m / t2
    ddphi = (rho * ddf2 - f2 * ddrho) / t2 - m * dt2 / (t2 * t2)
    return phi, dphi, ddphi, theta, dtheta, ddtheta


@njit(cache=True, nogil=True, inline="always")
def position_update(cfg, memory, t, x, traj, inner_ref):
    """One sample of the outer loop: write the inner law's references.

    Parameters
    ----------
    cfg : PositionConfig
        Gains, tilt limit, nominal drag.
    memory : POSITION_MEMORY[1]
        Integrals and the previous sample, updated in place.
    t : float
        Sample time, s.
    x : float64[12]
        Measured state, paper order.
    traj : float64[5, 4]
        Trajectory sample: derivatives 0..4 of (x, y, z, yaw).
    inner_ref : float64[3, 4]
        Output: (phi_d, theta_d, psi_d, z_d) with first and second derivatives (the ``ref``
        layout of :func:`fuzzysmc.control.laws.controller_update`).

    Returns
    -------
    bool
        Whether the tilt limit bound.
    """
    mem = memory[0]
    dt = t - mem.t_prev if mem.started else 0.0
    ex = x[X_X] - traj[0, 0]
    ey = x[X_Y] - traj[0, 1]
    dex = x[X_DX] - traj[1, 0]
    dey = x[X_DY] - traj[1, 1]
    if cfg.ki != 0.0 and not (cfg.anti_windup and mem.limited):
        mem.integral_x += ex * dt                   # backward Euler, as the inner integrals
        mem.integral_y += ey * dt
    ix = mem.integral_x
    iy = mem.integral_y

    # Horizontal PID with the trajectory's acceleration as feed-forward.
    afx = -cfg.kp * ex - cfg.kd * dex - cfg.ki * ix
    afy = -cfg.kp * ey - cfg.kd * dey - cfg.ki * iy
    adx = traj[2, 0] + afx
    ady = traj[2, 1] + afy
    adz = traj[2, 2]

    # Specific thrust from eq. (3): f = a_d - D v + g e_z. Its derivatives are those of the
    # feed-forward a_ref - D v_ref + g e_z, from the trajectory's jerk and snap (flatness).
    fx = adx - cfg.drag_x * x[X_DX]
    fy = ady - cfg.drag_y * x[X_DY]
    fz = adz - cfg.drag_z * x[X_DZ] + cfg.g
    dfx = traj[3, 0] - cfg.drag_x * traj[2, 0]
    dfy = traj[3, 1] - cfg.drag_y * traj[2, 1]
    dfz = traj[3, 2] - cfg.drag_z * traj[2, 2]
    ddfx = traj[4, 0] - cfg.drag_x * traj[3, 0]
    ddfy = traj[4, 1] - cfg.drag_y * traj[3, 1]
    ddfz = traj[4, 2] - cfg.drag_z * traj[3, 2]
    if fz < cfg.fz_min:
        fz = cfg.fz_min
        dfz = 0.0
        ddfz = 0.0
    fx, fy, dfx, dfy, ddfx, ddfy, limited = _limit_tilt(cfg.tan_max_tilt, fx, fy, fz, dfx, dfy,
                                                        dfz, ddfx, ddfy, ddfz)
    phi, dphi, ddphi, theta, dtheta, ddtheta = attitude_from_thrust(
        fx, fy, fz, dfx, dfy, dfz, ddfx, ddfy, ddfz, traj[0, 3], traj[1, 3], traj[2, 3])

    # Reference order (phi, theta, psi, z) of fuzzysmc.channels.
    inner_ref[0, 0] = phi
    inner_ref[1, 0] = dphi
    inner_ref[2, 0] = ddphi
    inner_ref[0, 1] = theta
    inner_ref[1, 1] = dtheta
    inner_ref[2, 1] = ddtheta
    for row in range(3):
        inner_ref[row, 2] = traj[row, 3]
        inner_ref[row, 3] = traj[row, 2]
    mem.limited = limited
    mem.started = True
    mem.t_prev = t
    return limited
