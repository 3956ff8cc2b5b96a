"""Sensors: the state the controller sees, from the true state of the plant.

Every controller sample ``k`` the sensors read the true paper-order state ``x_k`` and produce

    y_k = Q(x_k + bias + n_k),     n_k ~ N(0, diag(noise^2)) (seeded),

with ``Q`` rounding each component to a multiple of its quantisation step (no rounding where
the step is 0). The controller at sample ``k`` receives ``y_(k - delay)`` (before the first
``delay`` samples have passed, it receives ``y_0``). The controllers' own signals (the sliding
surface, its filtered difference, the fuzzy schedules) therefore all run on the measured state;
the simulator records the true state and the measured one beside it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numba import njit

from ..channels import N_STATES

if TYPE_CHECKING:
    from ..params import QuadrotorParams


class SensorModel(NamedTuple):
    """The sensors as the compiled loop reads them."""

    enabled: bool           # any effect at all (else the controller sees the true state)
    delay: int              # samples
    bias: np.ndarray        # (12,) paper-order state units
    quantisation: np.ndarray  # (12,) steps, 0: none
    noise: np.ndarray       # (N, 12) drawn noise per sample, or (1, 12) zeros
    buffer: np.ndarray      # (delay + 1, 12) the last measurements (written by the loop)


def sensor_model(params: QuadrotorParams, samples: int, seed: int) -> SensorModel:
    """The :class:`SensorModel` of a vehicle for a flight of ``samples`` samples; the noise is
    drawn from ``numpy.random.default_rng(seed)`` (same seed, same noise)."""
    noise_std = np.asarray(params.sensor_noise, dtype=np.float64)
    bias = np.asarray(params.sensor_bias, dtype=np.float64)
    quant = np.asarray(params.sensor_quantisation, dtype=np.float64)
    delay = int(params.sensor_delay)
    has_noise = bool(np.any(noise_std > 0.0))
    enabled = has_noise or bool(np.any(bias != 0.0)) or bool(np.any(quant > 0.0)) or delay > 0
    if has_noise:
        noise = np.random.default_rng(seed).standard_normal((samples, N_STATES)) * noise_std
    else:
        noise = np.zeros((1, N_STATES))
    return SensorModel(enabled, delay, bias, quant, noise, np.zeros((delay + 1, N_STATES)))


@njit(cache=True, nogil=True, inline="always")
def measure_state(sm, k, x, out):
    """Write into ``out`` (12,) what the controller sees at sample ``k`` of the true
    paper-order state tuple ``x`` (module docstring)."""
    if not sm.enabled:
        for i in range(N_STATES):
            out[i] = x[i]
        return
    kn = k if sm.noise.shape[0] > 1 else 0
    slot = k % (sm.delay + 1)
    for i in range(N_STATES):
        y = x[i] + sm.bias[i] + sm.noise[kn, i]
        q = sm.quantisation[i]
        if q > 0.0:
            y = q * np.round(y / q)
        sm.buffer[slot, i] = y
    seen = (k - sm.delay) % (sm.delay + 1) if k >= sm.delay else 0
    for i in range(N_STATES):
        out[i] = sm.buffer[seen, i]
