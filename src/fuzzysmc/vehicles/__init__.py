"""Vehicles: rotor geometry and its effectiveness matrix, presets with sourced numbers, and the
priority allocation on any layout (docs/vehicles.md).

>>> import fuzzysmc as fs
>>> fs.vehicles.crazyflie().frame
'x'
"""

from __future__ import annotations

from .geometry import (
    FRAMES,
    Rotor,
    authority,
    check_layout,
    effectiveness_matrix,
    symmetric_rotors,
)
from .presets import PRESETS, crazyflie, hummingbird, iris, paper, preset

__all__ = ["FRAMES", "PRESETS", "Rotor", "authority", "check_layout", "crazyflie",
           "effectiveness_matrix", "hummingbird", "iris", "paper", "preset", "symmetric_rotors"]
