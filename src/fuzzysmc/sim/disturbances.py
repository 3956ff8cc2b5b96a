"""The compiled evaluation of a scenario's deterministic disturbances, and its table layout.

:meth:`fuzzysmc.Scenario.disturbance_table` turns the scenario's steps, pulses and sinusoids
into an array of :data:`DISTURBANCE` records; the simulator evaluates them with
:func:`disturbance_at` at every Runge-Kutta stage. Seeded noise is not in the table: it is drawn
before the flight and held over each controller sample.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# Codes of the deterministic shapes.
SHAPE_WINDOW = 0    # constant magnitude on [start, end)
SHAPE_SINUSOID = 1  # magnitude * sin(omega (t - start) + phase) on [start, end)

#: One deterministic disturbance: its shape, the channel it acts on (channel order z, phi,
#: theta, psi), its size (N or N m), when it acts (s) and, for a sinusoid, its angular
#: frequency (rad/s) and phase (rad).
DISTURBANCE = np.dtype([("shape", np.int64), ("channel", np.int64), ("magnitude", np.float64),
                        ("start", np.float64), ("end", np.float64), ("omega", np.float64),
                        ("phase", np.float64)], align=True)


@njit(cache=True, nogil=True, inline="always")
def disturbance_at(table, t, t_edge, n0, n1, n2, n3):
    """Disturbance in channel order (z, phi, theta, psi) at stage time ``t`` (s): the held
    noise ``n0..n3`` plus the table's shapes, whose windows are tested at ``t_edge`` (just
    inside the integration step, so that an edge on a step boundary switches exactly there)."""
    d0, d1, d2, d3 = n0, n1, n2, n3
    for i in range(table.shape[0]):
        r = table[i]
        if t_edge >= r.start and t_edge < r.end:
            if r.shape == SHAPE_WINDOW:
                v = r.magnitude
            else:
                v = r.magnitude * math.sin(r.omega * (t - r.start) + r.phase)
            if r.channel == 0:
                d0 += v
            elif r.channel == 1:
                d1 += v
            elif r.channel == 2:
                d2 += v
            else:
                d3 += v
    return d0, d1, d2, d3
