"""Open-loop (feed-forward) inputs: a constant plus a sinusoid per input channel.

Used to exercise the plant, the mixer and the integrator without feedback (tests, benchmarks).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..params import QuadrotorParams
from .base import Controller
from .laws import KIND_OPEN_LOOP, OPEN_LOOP_INPUT, ControllerKernel, empty_kernel


def _four(name: str, value: Sequence[float]) -> tuple[float, float, float, float]:
    try:
        if isinstance(value, (str, bytes)) or any(isinstance(a, (bool, str, bytes))
                                                  for a in value):
            raise TypeError
        v = tuple(float(a) for a in value)
    except (TypeError, ValueError, OverflowError):
        v = ()
    if len(v) != 4 or not all(math.isfinite(a) for a in v):
        raise ConfigError(f"OpenLoop.{name} = {value!r}: expected four finite numbers "
                          "(u1 in N, u2..u4 in N m)")
    return v


class OpenLoop(Controller):
    """Inputs ``u_i(t) = u0_i + amplitude_i sin(2 pi frequency_i t + phase_i)``, no feedback.

    Parameters
    ----------
    u0 : sequence of 4 floats
        Constant part: u1 thrust in N, u2..u4 torques in N m.
    amplitude : sequence of 4 floats
        Sinusoid amplitudes, same units as ``u0``.
    frequency : sequence of 4 floats
        Sinusoid frequencies, Hz.
    phase : sequence of 4 floats
        Sinusoid phases, rad.
    """

    name = "open-loop"
    type_name = "open-loop"

    def __init__(self, u0: Sequence[float], amplitude: Sequence[float] = (0, 0, 0, 0),
                 frequency: Sequence[float] = (0, 0, 0, 0),
                 phase: Sequence[float] = (0, 0, 0, 0)) -> None:
        super().__init__()
        self.u0 = _four("u0", u0)
        self.amplitude = _four("amplitude", amplitude)
        self.frequency = _four("frequency", frequency)
        self.phase = _four("phase", phase)

    @classmethod
    def hover(cls, params: QuadrotorParams) -> OpenLoop:
        """Constant hover thrust ``m g`` and zero torques."""
        return cls((params.m * params.g, 0.0, 0.0, 0.0))

    def kernel(self) -> ControllerKernel:
        inputs = np.zeros(4, dtype=OPEN_LOOP_INPUT)
        inputs["u0"] = self.u0
        inputs["amplitude"] = self.amplitude
        inputs["frequency"] = self.frequency
        inputs["phase"] = self.phase
        return empty_kernel(KIND_OPEN_LOOP)._replace(open_loop=inputs)

    def to_dict(self) -> dict[str, Any]:
        return {"type": self.type_name, "u0": list(self.u0), "amplitude": list(self.amplitude),
                "frequency": list(self.frequency), "phase": list(self.phase)}
