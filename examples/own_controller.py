"""Your own controller, flown and compared with the paper's: a PD attitude and altitude law,
once as a compiled numba law and once as a plain Python class (docs/controllers.md, "Your own
controller").

Run:  python examples/own_controller.py [--duration 20]

Both fly the paper's scenario beside ISMC-sat and AFGS-ISMC; the script prints the integral of
the absolute error per channel and each controller's time per flight.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from numba import njit

import fuzzysmc as fs

P = fs.QuadrotorParams()


@njit
def pd_law(t, x, ref, params, memory, u_out, signals_out):
    """u1 = m (g + kp_z e_z - kd_z dz) / (cos phi cos theta); torques I (kp e - kd rate)."""
    m, g, ix, iy, iz, kp_z, kd_z, kp, kd = params
    tilt = max(math.cos(x[0]) * math.cos(x[2]), 0.25)
    u_out[0] = m * (g + kp_z * (ref[0, 3] - x[10]) - kd_z * x[11]) / tilt
    u_out[1] = ix * (kp * (ref[0, 0] - x[0]) - kd * x[1])
    u_out[2] = iy * (kp * (ref[0, 1] - x[2]) - kd * x[3])
    u_out[3] = iz * (kp * (ref[0, 2] - x[4]) - kd * x[5])


compiled_pd = fs.CompiledController(
    pd_law, name="PD (compiled)",
    params={"m": P.m, "g": P.g, "Ix": P.Ix, "Iy": P.Iy, "Iz": P.Iz,
            "kp_z": 4.0, "kd_z": 4.0, "kp": 100.0, "kd": 20.0},
    tunable=[("kp_z", 1.0, 100.0, "log"), ("kp", 10.0, 1000.0, "log")])


class PythonPD:
    """The same law as a Python object: reset() and update(t, x, ref) -> u."""

    name = "PD (Python)"

    def __init__(self, params: fs.QuadrotorParams = P, kp_z: float = 4.0, kd_z: float = 4.0,
                 kp: float = 100.0, kd: float = 20.0) -> None:
        self.p, self.gains = params, (kp_z, kd_z, kp, kd)

    def reset(self) -> None:
        pass                                  # no memory

    def update(self, t: float, x: np.ndarray, ref: np.ndarray) -> np.ndarray:
        kp_z, kd_z, kp, kd = self.gains
        p = self.p
        tilt = max(math.cos(x[0]) * math.cos(x[2]), 0.25)
        u1 = p.m * (p.g + kp_z * (ref[0, 3] - x[10]) - kd_z * x[11]) / tilt
        torques = [inertia * (kp * (ref[0, i] - x[2 * i]) - kd * x[2 * i + 1])
                   for i, inertia in enumerate((p.Ix, p.Iy, p.Iz))]
        return np.array([u1, *torques])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0, help="flight length, s")
    args = ap.parse_args()
    scenario = fs.Scenario.paper().replace(duration=args.duration)
    print(f"{'controller':16s} {'IAE z m s':>10s} {'phi':>8s} {'theta':>8s} {'psi':>8s} "
          f"{'s/flight':>9s}")
    for ctrl in (fs.ISMC(P, switching="sat"), fs.AFGSISMC(P), compiled_pd, PythonPD()):
        fs.simulate(P, ctrl, scenario.replace(duration=0.01))  # compile outside the timing
        t0 = time.perf_counter()
        r = fs.simulate(P, ctrl, scenario)
        wall = time.perf_counter() - t0
        iae = [float(np.sum(np.abs(r.error(c))) * scenario.Ts)
               for c in ("z", "phi", "theta", "psi")]
        print(f"{r.label:16s} {iae[0]:10.3f} {iae[1]:8.3f} {iae[2]:8.3f} {iae[3]:8.3f} "
              f"{wall:9.3f}   {r.status}")


if __name__ == "__main__":
    main()
