"""Benchmark fuzzysmc's simulator side by side with RotorPy on a comparable 20 s flight at 1 kHz.

Run:  python bench/bench_rotorpy.py [--repeats 7] [--rotorpy-repeats 3] [--seconds 20]

RotorPy (https://github.com/spencerfolk/rotorpy) is not a dependency of fuzzysmc; install it
into a separate environment together with fuzzysmc (its dependencies pull numpy 2, cvxopt,
gymnasium and pandas)::

    python -m venv .venv-bench && .venv-bench/bin/pip install rotorpy -e .
    NUMBA_CACHE_DIR=.numba-bench .venv-bench/bin/python bench/bench_rotorpy.py

(the separate ``NUMBA_CACHE_DIR`` keeps the kernels compiled against that environment's numpy
apart from those of the development environment).

The flights are comparable, not identical; each simulator flies its own model with its own
controller: a climb from the ground to 4 m and a hover, 20 s, controller and integrator at
1 kHz.

- fuzzysmc: the paper's reduced model (eq. 3-6) integrated with fixed-step RK4, the paper's
  scenario (z 0 -> 4 m, attitude steps, the disturbance at t = 10 s), with each controller.
- RotorPy: its full rigid-body multirotor (quaternion attitude, first-order motor dynamics,
  rotor drag) integrated per step with scipy's ``solve_ivp`` (RK45), its geometric SE(3)
  controller on a hover trajectory at (0, 0, 4) m, the Crazyflie parameters, and its default
  IMU and motion-capture sensor models evaluated at every step (they are part of its loop).

So the ratio measures what a user gets from each tool for this job, not the same arithmetic.
Prints medians (these machines are noisy) and writes nothing.
"""

from __future__ import annotations

import argparse
import dataclasses
import platform
import statistics
import time

import numba
import numpy as np

import fuzzysmc as fs
from fuzzysmc.timing import cores


def time_fuzzysmc(controller: fs.Controller, seconds: float, repeats: int) -> float:
    """Median wall time in s of one fuzzysmc flight (after compilation)."""
    p = fs.QuadrotorParams()
    scenario = fs.Scenario.paper()
    if seconds != scenario.duration:
        scenario = dataclasses.replace(scenario, duration=seconds)
    fs.simulate(p, controller, scenario)
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fs.simulate(p, controller, scenario)
        runs.append(time.perf_counter() - t0)
    return statistics.median(runs)


def time_rotorpy(seconds: float, repeats: int) -> tuple[float, float] | None:
    """Median wall time in s of one RotorPy flight and its final altitude, or None if absent."""
    try:
        from rotorpy.controllers.quadrotor_control import SE3Control
        from rotorpy.environments import Environment
        from rotorpy.trajectories.hover_traj import HoverTraj
        from rotorpy.vehicles.crazyflie_params import quad_params
        from rotorpy.vehicles.multirotor import Multirotor
        from rotorpy.world import World
    except ImportError:
        return None
    runs = []
    z_end = float("nan")
    for _ in range(repeats):
        env = Environment(vehicle=Multirotor(quad_params), controller=SE3Control(quad_params),
                          trajectory=HoverTraj(x0=np.array([0.0, 0.0, 4.0])), sim_rate=1000,
                          world=World.empty((-50.0, 50.0, -50.0, 50.0, -50.0, 50.0)))
        t0 = time.perf_counter()
        result = env.run(t_final=seconds, terminate=False)
        runs.append(time.perf_counter() - t0)
        z_end = float(result["state"]["x"][-1, 2])
    return statistics.median(runs), z_end


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7, help="fuzzysmc flights per controller")
    ap.add_argument("--rotorpy-repeats", type=int, default=3, help="RotorPy flights (~1 min each)")
    ap.add_argument("--seconds", type=float, default=20.0, help="simulated flight time, s")
    args = ap.parse_args()
    p = fs.QuadrotorParams()
    print(f"machine: {platform.processor() or platform.machine()}, {cores()} cores, "
          f"Python {platform.python_version()}, numpy {np.__version__}, numba {numba.__version__}")
    print(f"flight: {args.seconds:g} s at 1 kHz; fuzzysmc medians of {args.repeats}, "
          f"RotorPy medians of {args.rotorpy_repeats}")
    rows = []
    for ctrl in (fs.OpenLoop.hover(p), fs.ISMC(p, switching="sat"),
                 fs.AFGSISMC(p, orientation="text")):
        rows.append((f"fuzzysmc {ctrl.name}", time_fuzzysmc(ctrl, args.seconds, args.repeats)))
    rotorpy = time_rotorpy(args.seconds, args.rotorpy_repeats)
    if rotorpy is None:
        print("RotorPy is not installed here: pip install rotorpy (see this script's docstring)")
    else:
        from importlib.metadata import version

        rows.append((f"RotorPy {version('rotorpy')} SE3Control", rotorpy[0]))
        print(f"RotorPy final altitude {rotorpy[1]:.3f} m (target 4 m)")
    reference = rows[-1][1] if rotorpy is not None else None
    print(f"{'simulator and controller':34s} {'s/flight':>10s} {'x real time':>12s} "
          f"{'RotorPy / this':>15s}")
    for label, wall in rows:
        ratio = f"{reference / wall:15.0f}" if reference is not None else f"{'':15s}"
        print(f"{label:34s} {wall:10.4f} {args.seconds / wall:12.1f} {ratio}")


if __name__ == "__main__":
    main()
