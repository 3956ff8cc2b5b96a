"""Compiled control laws: the only place where the controllers' equations are written.

Every controller, in :func:`fuzzysmc.simulate` and in the standalone ``ctrl.update()`` API, runs
through :func:`controller_update`. A controller is described to the kernel by an integer kind, a
flat ``float64`` configuration array ``cfg``, the compiled fuzzy supervisors (empty arrays when
unused) and a mutable ``state`` array that holds its memory (integrals, previous samples).

Array conventions shared with the simulator
-------------------------------------------
x : (12,)
    Plant state in the paper's order (phi, dphi, theta, dtheta, psi, dpsi, x, dx, y, dy, z, dz).
ref : (3, 4)
    References; row 0 value, row 1 first and row 2 second time derivative; columns in the public
    order (phi_d, theta_d, psi_d, z_d).
u_cmd : (4,)
    Commanded inputs (u1 thrust in N, u2..u4 torques in N m), written by the kernel.
signals : (4, N_SIGNALS)
    Rows are channels in input order (z, phi, theta, psi), columns s, ds, lambda, beta, K;
    written by the kernel (NaN where a controller has no such quantity).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .sliding import KIND_AFGS, KIND_ISMC, KIND_SMC, sliding_mode_update

# Controller kinds understood by controller_update.
KIND_OPEN_LOOP = 0
__all__ = ["KIND_AFGS", "KIND_ISMC", "KIND_OPEN_LOOP", "KIND_SMC", "controller_update"]

# Channels, in the order of the inputs u1..u4 they drive.
CH_Z, CH_PHI, CH_THETA, CH_PSI = 0, 1, 2, 3
CHANNELS = ("z", "phi", "theta", "psi")
# Column of each channel in the reference array (public order phi, theta, psi, z).
REF_COLUMN = np.array([3, 0, 1, 2], dtype=np.int64)

# Columns of the signals array.
SIG_S, SIG_DS, SIG_LAMBDA, SIG_BETA, SIG_K = 0, 1, 2, 3, 4
N_SIGNALS = 5
SIGNAL_NAMES = ("s", "ds", "lambda", "beta", "K")

# Open-loop configuration layout: u = u0 + amplitude * sin(2 pi frequency t + phase).
OL_U0, OL_AMPLITUDE, OL_FREQUENCY, OL_PHASE = 0, 4, 8, 12
OL_SIZE = 16


@njit(cache=True, nogil=True, inline="always")
def _open_loop(cfg, t, u_cmd):
    for i in range(4):
        u_cmd[i] = cfg[OL_U0 + i] + cfg[OL_AMPLITUDE + i] * math.sin(
            2.0 * math.pi * cfg[OL_FREQUENCY + i] * t + cfg[OL_PHASE + i])


@njit(cache=True, nogil=True, inline="always")
def controller_update(kind, cfg, fis1_i, fis1_f, fis2_i, fis2_f, state, t, x, ref, u_cmd,
                      signals):
    """One controller sample: read the state and references, write ``u_cmd`` and ``signals``.

    Parameters
    ----------
    kind : int
        One of the ``KIND_*`` constants.
    cfg : float64[:]
        Flat configuration of the controller (layout defined by its Python class).
    fis1_i, fis1_f, fis2_i, fis2_f : int64[:], float64[:]
        Compiled fuzzy supervisors FLS1 and FLS2 (empty when the controller has none).
    state : float64[:]
        Controller memory, updated in place; all zeros after ``reset()``.
    t : float
        Sample time, s.
    x : float64[12]
        Measured state, paper order.
    ref : float64[3, 4]
        References and their first two derivatives.
    u_cmd : float64[4]
        Output: commanded (u1 N, u2..u4 N m).
    signals : float64[4, N_SIGNALS]
        Output: s, ds, lambda, beta, K per channel.
    """
    if kind == KIND_OPEN_LOOP:
        _open_loop(cfg, t, u_cmd)
        for c in range(4):
            for j in range(N_SIGNALS):
                signals[c, j] = np.nan
    else:
        sliding_mode_update(kind, cfg, fis1_i, fis1_f, fis2_i, fis2_f, state, t, x, ref, u_cmd,
                            signals)
