"""Compiled sliding mode laws: SMC, ISMC (sgn or saturation) and AFGS-ISMC, eq. (7)-(23).

One kernel, :func:`sliding_mode_update`, serves the three controllers; ``kind`` selects what
differs (SMC has no integral term, AFGS-ISMC schedules lambda, beta and K with the fuzzy
supervisors). It is called by :func:`fuzzysmc.control.laws.controller_update`, which the
simulator and the standalone ``ctrl.update()`` both use.

Conventions (docs/paper-notes.md, "Control laws")
--------------------------------------------------
* Tracking error ``e = x - x_d`` for every channel (eq. 16; the paper's eq. 7 writes
  ``x_d - x``). With this sign the printed switching term ``-K sgn(s)`` of eq. (10) and (18)-(21)
  satisfies the reaching condition (14).
* Sliding surface ``s = de + lambda e + I`` with ``I = integral of beta e dt`` (eq. 7, 17). The
  gain sits inside the integral so that a scheduled beta changes the rate of integration, not
  the accumulated value: ``s`` stays continuous when the fuzzy supervisor moves beta.
* Scheduled lambda (AFGS-ISMC). With ``surface_form = "integral"`` (default) both scheduled
  gains sit inside the integral: ``s = de + L + I`` with ``L = integral(lambda de dt)``
  (started at ``lambda(0) e(0)``, accumulated over the error increments, so that ``L = lambda e``
  exactly when lambda is constant). Then ``ds/dt = e'' + lambda e' + beta e`` exactly as eq. (8)
  prints it, with time-varying gains: the equivalent control needs no derivative of a gain, and
  the scheduled gains cannot feed back into themselves within a sample (docs/paper-notes.md C5
  derives it). ``surface_form = "printed"`` is eq. (7) as printed, ``s = de + lambda e + I``:
  its derivative has an extra ``(dlambda/dt) e`` that eq. (8) omits.
* Equivalent control from ``ds/dt = 0`` on the nominal model ``x_dd = f(x) + g(x) u``:
  ``u_eq = (x_d_dd - f(x) - lambda de - beta e) / g(x)``, with ``f`` taken
  from the plant kernel :func:`fuzzysmc.model.rates` evaluated with zero input (so the law
  cancels exactly the drift terms the model contains) and
  ``g = cos(phi) cos(theta) / m, 1/Ix, 1/Iy, 1/Iz``.
* Control ``u = u_eq - K sw(s)`` with ``sw = sgn`` (eq. 10-11) or ``sat(s / boundary_layer)``;
  the yaw command is then limited to the yaw torque the nominal rotors can add to the thrust,
  roll and pitch commands (:func:`fuzzysmc.mixer.yaw_limits`), so it never asks for torque the
  rotors cannot give.
* ``ds`` is a first-order low-pass filtered difference of ``s`` between samples (time constant
  ``ds_time_constant``): it measures the actual motion of ``s``, disturbances included, which a
  model-based derivative cannot, and it needs nothing beyond the measured state.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..fuzzy.inference import infer
from ..mixer import mix_rotors, yaw_limits
from ..model import C_B1, C_B2, C_B3, C_INV_M, rates
from ..params import N_PARAMS

# Controller kinds handled here (same values as in laws.py).
KIND_SMC = 1
KIND_ISMC = 2
KIND_AFGS = 3

# --- configuration layout (float64 array) --------------------------------------------------
G_SWITCHING = 0          # 0: sgn (eq. 11), 1: saturation sat(s / boundary_layer)
G_ANTI_WINDUP = 1        # 1: freeze the integral of a channel whose input saturated
G_INTEGRAL_INIT = 2      # 0: I(0) = 0 as in eq. (7); 1: I(0) chosen so that s(0) = 0
G_DS_TIME_CONSTANT = 3   # s, low-pass on the difference of s
G_COS_FLOOR = 4          # floor on cos(phi) cos(theta) in the altitude law
G_FLS1_ERROR_SIGN = 5    # +1: FLS1 sees e = x - x_d; -1: it sees x_d - x (eq. 7's sign)
G_WORK1_SIZE = 6         # scratch length of FLS1
G_WORK2_SIZE = 7         # scratch length of FLS2
G_SURFACE_INTEGRAL = 8   # 1: AFGS-ISMC's lambda inside the integral (L term); 0: eq. (7)
G_PARAMS = 9             # nominal QuadrotorParams.to_array() (ground contact off)
G_COEFFS = G_PARAMS + N_PARAMS   # model_coefficients() of the nominal parameters
N_COEFFS = 18
G_MIXER = G_COEFFS + N_COEFFS     # mixer_coefficients() of the nominal parameters
N_MIXER = 10
CH_BASE = G_MIXER + N_MIXER

# Per-channel block, channels in input order (z, phi, theta, psi).
C_LAMBDA, C_BETA, C_K, C_BOUNDARY = 0, 1, 2, 3
C_LAMBDA_MIN, C_LAMBDA_MAX, C_BETA_MIN, C_BETA_MAX, C_K_MIN, C_K_MAX = 4, 5, 6, 7, 8, 9
C_E_SCALE, C_DE_SCALE, C_S_SCALE, C_DS_SCALE = 10, 11, 12, 13
CH_SIZE = 14
CFG_SIZE = CH_BASE + 4 * CH_SIZE

# --- state layout (float64 array, all zeros after reset) ------------------------------------
S_STARTED = 0            # 1 after the first sample
S_T_PREV = 1             # time of the previous sample, s
S_OMEGA_R = 2            # residual rotor speed of the last command (nominal mixer), rad/s
S_CH = 3                 # per channel: integral I, previous s, filtered ds, saturated flag,
SC_INTEGRAL, SC_S_PREV, SC_DS, SC_SATURATED = 0, 1, 2, 3
SC_LAMBDA_TERM = 4       # L = integral(lambda de), the lambda term of the surface
SC_E_PREV = 5            # error of the previous sample (its increment drives L)
SC_SIZE = 6
S_FIN = S_CH + 4 * SC_SIZE   # 2, fuzzy inputs
S_FOUT = S_FIN + 2            # 2, fuzzy outputs
S_WORK = S_FOUT + 2           # FLS1 scratch, then FLS2 scratch


def state_size(work1: int, work2: int) -> int:
    """Length of the state array for fuzzy scratch sizes ``work1`` and ``work2``."""
    return S_WORK + work1 + work2


# State index of each channel's output (z, phi, theta, psi); its rate follows it.
_OUTPUT_INDEX = (10, 0, 2, 4)
# Reference column of each channel (public order phi, theta, psi, z).
_REF_COLUMN = (3, 0, 1, 2)


@njit(cache=True, inline="always")
def _sgn(s):
    # Eq. (11): sgn(0) = 0.
    if s > 0.0:
        return 1.0
    if s < 0.0:
        return -1.0
    return 0.0


@njit(cache=True, inline="always")
def _sat(s, width):
    r = s / width
    if r > 1.0:
        return 1.0
    if r < -1.0:
        return -1.0
    return r


@njit(cache=True, inline="always")
def _model_coefficients(cfg):
    # The nominal model_coefficients() stored at build time, as the tuple rates() takes.
    o = G_COEFFS
    return (cfg[o], cfg[o + 1], cfg[o + 2], cfg[o + 3], cfg[o + 4], cfg[o + 5], cfg[o + 6],
            cfg[o + 7], cfg[o + 8], cfg[o + 9], cfg[o + 10], cfg[o + 11], cfg[o + 12],
            cfg[o + 13], cfg[o + 14], cfg[o + 15], cfg[o + 16], cfg[o + 17])


@njit(cache=True, inline="always")
def _mixer_coefficients(cfg):
    # The nominal mixer_coefficients() stored at build time, as the tuple mix_rotors() takes.
    o = G_MIXER
    return (cfg[o], cfg[o + 1], cfg[o + 2], cfg[o + 3], cfg[o + 4], cfg[o + 5], cfg[o + 6],
            cfg[o + 7], cfg[o + 8], cfg[o + 9])


@njit(cache=True, nogil=True, inline="always")
def sliding_mode_update(kind, cfg, fis1_i, fis1_f, fis2_i, fis2_f, state, t, x, ref, u_cmd,
                        signals):
    """One sample of SMC / ISMC / AFGS-ISMC on the four channels (arguments as
    :func:`fuzzysmc.control.laws.controller_update`)."""
    started = state[S_STARTED] == 1.0
    dt = t - state[S_T_PREV] if started else 0.0
    fin = state[S_FIN:S_FIN + 2]
    fout = state[S_FOUT:S_FOUT + 2]
    n1 = int(cfg[G_WORK1_SIZE])
    n2 = int(cfg[G_WORK2_SIZE])
    work1 = state[S_WORK:S_WORK + n1]
    work2 = state[S_WORK + n1:S_WORK + n1 + n2]

    # Drift terms f(x) of eq. (6) from the plant kernel itself, at zero input and disturbance,
    # with the gyroscopic coupling of the last command.
    coeffs = _model_coefficients(cfg)
    f = rates(coeffs, x, 0.0, 0.0, 0.0, 0.0, state[S_OMEGA_R], 0.0, 0.0, 0.0, 0.0)
    drift = (f[11], f[1], f[3], f[5])
    # Guard of eq. (18) against cos(phi) cos(theta) -> 0 (the mixer bounds the thrust).
    tilt = max(math.cos(x[0]) * math.cos(x[2]), cfg[G_COS_FLOOR])
    input_gain = (tilt * coeffs[C_INV_M], coeffs[C_B1], coeffs[C_B2], coeffs[C_B3])
    switching_sat = cfg[G_SWITCHING] == 1.0
    ds_alpha = dt / (cfg[G_DS_TIME_CONSTANT] + dt) if dt > 0.0 else 0.0
    lambda_inside = kind == KIND_AFGS and cfg[G_SURFACE_INTEGRAL] == 1.0

    for c in range(4):
        g = CH_BASE + c * CH_SIZE
        sc = S_CH + c * SC_SIZE
        xi = _OUTPUT_INDEX[c]
        j = _REF_COLUMN[c]
        e = x[xi] - ref[0, j]              # eq. (16)
        de = x[xi + 1] - ref[1, j]

        if kind == KIND_AFGS:
            # FLS1 (Tables I-II, eq. 22): lambda and beta from the scaled (e, de).
            sign = cfg[G_FLS1_ERROR_SIGN]
            fin[0] = sign * e / cfg[g + C_E_SCALE]
            fin[1] = sign * de / cfg[g + C_DE_SCALE]
            infer(fis1_i, fis1_f, work1, fin, fout)
            lambda_min = cfg[g + C_LAMBDA_MIN]
            beta_min = cfg[g + C_BETA_MIN]
            lambda_ = lambda_min + (cfg[g + C_LAMBDA_MAX] - lambda_min) * fout[0]
            beta = beta_min + (cfg[g + C_BETA_MAX] - beta_min) * fout[1]
        else:
            lambda_ = cfg[g + C_LAMBDA]
            beta = cfg[g + C_BETA] if kind != KIND_SMC else 0.0

        # The lambda term of the surface: lambda e (eq. 7), or for a scheduled lambda inside the
        # integral L = integral(lambda de), summed over the error increments (module docstring).
        if not lambda_inside:
            lambda_term = lambda_ * e
        elif started:
            lambda_term = state[sc + SC_LAMBDA_TERM] + lambda_ * (e - state[sc + SC_E_PREV])
        else:
            lambda_term = lambda_ * e
        state[sc + SC_LAMBDA_TERM] = lambda_term
        state[sc + SC_E_PREV] = e

        # Integral term of eq. (7)/(17), I = integral of beta e dt (backward Euler).
        if kind == KIND_SMC:
            integral = 0.0
        elif not started:
            integral = -(de + lambda_term) if cfg[G_INTEGRAL_INIT] == 1.0 else 0.0
        elif cfg[G_ANTI_WINDUP] == 1.0 and state[sc + SC_SATURATED] == 1.0:
            integral = state[sc + SC_INTEGRAL]  # conditional integration: hold while saturated
        else:
            integral = state[sc + SC_INTEGRAL] + beta * e * dt
        state[sc + SC_INTEGRAL] = integral

        sliding_surface = de + lambda_term + integral       # eq. (7), (17)
        if started and dt > 0.0:
            raw = (sliding_surface - state[sc + SC_S_PREV]) / dt
            ds = state[sc + SC_DS] + ds_alpha * (raw - state[sc + SC_DS])
        else:
            ds = 0.0
        state[sc + SC_S_PREV] = sliding_surface
        state[sc + SC_DS] = ds

        if kind == KIND_AFGS:
            # FLS2 (Table III, eq. 23): K from the scaled |s| and |ds|.
            fin[0] = abs(sliding_surface) / cfg[g + C_S_SCALE]
            fin[1] = abs(ds) / cfg[g + C_DS_SCALE]
            infer(fis2_i, fis2_f, work2, fin, fout)
            K = cfg[g + C_K_MIN] + (cfg[g + C_K_MAX] - cfg[g + C_K_MIN]) * fout[0]
        else:
            K = cfg[g + C_K]

        # Equivalent control from ds/dt = 0 (eq. 8-9, corrected eq. 18-21), then switching
        # control u_D = -K sw(s) (eq. 10).
        equivalent_control = (ref[2, j] - drift[c] - lambda_ * de - beta * e) / input_gain[c]
        if switching_sat:
            switching = _sat(sliding_surface, cfg[g + C_BOUNDARY])
        else:
            switching = _sgn(sliding_surface)
        u_cmd[c] = equivalent_control - K * switching

        signals[c, 0] = sliding_surface
        signals[c, 1] = ds
        signals[c, 2] = lambda_
        signals[c, 3] = beta if kind != KIND_SMC else np.nan
        signals[c, 4] = K

    # Yaw is what the allocation gives up first: never command more yaw torque than the nominal
    # rotors can add to this thrust, roll and pitch.
    mc = _mixer_coefficients(cfg)
    yaw_law = u_cmd[3]
    yaw_min, yaw_max = yaw_limits(mc, u_cmd[0], u_cmd[1], u_cmd[2])
    u_cmd[3] = min(max(yaw_law, yaw_min), yaw_max)
    # What the rotors of the nominal vehicle realise (the same allocation as the plant's): the
    # gyroscopic coupling for the next sample, and the saturation flags of the
    # conditional-integration anti-windup, judged against what each law asked for.
    mixed = mix_rotors(mc, u_cmd[0], u_cmd[1], u_cmd[2], u_cmd[3])
    state[S_OMEGA_R] = mixed[8]
    for c in range(4):
        wanted = yaw_law if c == 3 else u_cmd[c]
        gap = abs(mixed[4 + c] - wanted)
        saturated = gap > 1e-9 * (1.0 + abs(wanted))
        state[S_CH + c * SC_SIZE + SC_SATURATED] = 1.0 if saturated else 0.0
    state[S_STARTED] = 1.0
    state[S_T_PREV] = t
