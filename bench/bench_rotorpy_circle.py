"""The same circle flown by fuzzysmc's position controller and by RotorPy's SE3 controller:
tracking error and run time side by side.

Run:  python bench/bench_rotorpy_circle.py [--repeats 5] [--rotorpy-repeats 2] [--seconds 30]

RotorPy (https://github.com/spencerfolk/rotorpy) is not a dependency of fuzzysmc; install it
into a separate environment together with fuzzysmc, as for bench/bench_rotorpy.py::

    python -m venv .venv-bench && .venv-bench/bin/pip install rotorpy -e .
    NUMBA_CACHE_DIR=.numba-bench .venv-bench/bin/python bench/bench_rotorpy_circle.py

The reference is one and the same: fuzzysmc's ``Circle(radius=2.0, speed=1.0,
center=(0, 0, 2))`` (its C4 speed ramp from rest, then 1 m/s), handed to RotorPy through a
small adapter with RotorPy's trajectory interface (``update(t)`` -> flat outputs with exact
derivatives to snap). Both vehicles start at rest at the circle's first point, both loops run
at 1 kHz; the tracking error is the distance to the reference, RMS and maximum after the first
lap. Each tool flies its own vehicle and model (fuzzysmc: the paper's 1.1 kg quadrotor and
reduced model, fixed-step RK4; RotorPy: the 30 g Crazyflie, full rigid body with motor
dynamics and rotor drag, ``solve_ivp`` per step, sensors evaluated each step). Prints medians
and writes nothing.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import numba
import numpy as np

import fuzzysmc as fs
from fuzzysmc.timing import cores
from fuzzysmc.trajectories import Circle

CIRCLE = Circle(radius=2.0, speed=1.0, center=(0.0, 0.0, 2.0))


def first_lap_end() -> float:
    """When the first full-speed lap ends, s."""
    return CIRCLE.full_speed_time + CIRCLE.period


def errors(t: np.ndarray, flown: np.ndarray, ref: np.ndarray) -> tuple[float, float]:
    """RMS and maximum distance to the reference after the first lap, m."""
    late = t > first_lap_end()
    d = np.linalg.norm(flown[late] - ref[late], axis=1)
    return float(np.sqrt(np.mean(d**2))), float(d.max())


def fly_fuzzysmc(inner: fs.Controller, seconds: float, repeats: int
                 ) -> tuple[float, float, float]:
    """(median wall time s, RMS error m, max error m) of one fuzzysmc flight."""
    p = fs.QuadrotorParams()
    x0 = [0.0] * 12
    x0[6], x0[10] = 2.0, 2.0
    sc = fs.Scenario(trajectory=CIRCLE, duration=seconds, x0=x0)
    ctrl = fs.PositionController(p, inner)
    r = fs.simulate(p, ctrl, sc)               # compiles on the first call
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        r = fs.simulate(p, ctrl, sc)
        runs.append(time.perf_counter() - t0)
    return (statistics.median(runs),
            *errors(r.t, r.x[:, [6, 8, 10]], r.position_ref))


class CircleForRotorPy:
    """fuzzysmc's circle behind RotorPy's trajectory interface."""

    def __init__(self, trajectory: fs.trajectories.Trajectory) -> None:
        self.trajectory = trajectory

    def update(self, t: float) -> dict[str, np.ndarray | float]:
        d = self.trajectory.flat_outputs(t)[:, 0, :]
        return {"x": d[0, :3], "x_dot": d[1, :3], "x_ddot": d[2, :3], "x_dddot": d[3, :3],
                "x_ddddot": d[4, :3], "yaw": float(d[0, 3]), "yaw_dot": float(d[1, 3]),
                "yaw_ddot": float(d[2, 3])}


def fly_rotorpy(seconds: float, repeats: int) -> tuple[float, float, float] | None:
    """(median wall time s, RMS error m, max error m) of one RotorPy flight, None if absent."""
    try:
        from rotorpy.controllers.quadrotor_control import SE3Control
        from rotorpy.environments import Environment
        from rotorpy.vehicles.crazyflie_params import quad_params
        from rotorpy.vehicles.multirotor import Multirotor
        from rotorpy.world import World
    except ImportError:
        return None
    runs = []
    rms = worst = float("nan")
    for _ in range(repeats):
        start = {"x": np.array([2.0, 0.0, 2.0]), "v": np.zeros(3),
                 "q": np.array([0.0, 0.0, 0.0, 1.0]), "w": np.zeros(3), "wind": np.zeros(3),
                 "rotor_speeds": np.full(4, 1788.53)}
        env = Environment(vehicle=Multirotor(quad_params, initial_state=start),
                          controller=SE3Control(quad_params),
                          trajectory=CircleForRotorPy(CIRCLE), sim_rate=1000,
                          world=World.empty((-50.0, 50.0, -50.0, 50.0, -50.0, 50.0)))
        t0 = time.perf_counter()
        out = env.run(t_final=seconds, terminate=False)
        runs.append(time.perf_counter() - t0)
        rms, worst = errors(out["time"], out["state"]["x"], out["flat"]["x"])
    return statistics.median(runs), rms, worst


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5, help="fuzzysmc flights per controller")
    ap.add_argument("--rotorpy-repeats", type=int, default=2,
                    help="RotorPy flights (~2 min each)")
    ap.add_argument("--seconds", type=float, default=30.0, help="simulated flight time, s")
    args = ap.parse_args()
    if args.seconds <= first_lap_end() + 1.0:
        ap.error(f"--seconds must exceed the first lap, {first_lap_end():.1f} s")
    print(f"machine: {platform.processor() or platform.machine()}, {cores()} cores, "
          f"Python {platform.python_version()}, numpy {np.__version__}, numba {numba.__version__}")
    print(f"circle: radius 2 m at 1 m/s, {args.seconds:g} s at 1 kHz; errors after the first lap "
          f"(t > {first_lap_end():.2f} s); fuzzysmc medians of {args.repeats}, RotorPy of "
          f"{args.rotorpy_repeats}")
    p = fs.QuadrotorParams()
    rows = []
    for inner in (fs.SMC(p), fs.ISMC(p, switching="sat"), fs.AFGSISMC(p)):
        rows.append((f"fuzzysmc PositionController({inner.name})",
                     *fly_fuzzysmc(inner, args.seconds, args.repeats)))
    rotorpy = fly_rotorpy(args.seconds, args.rotorpy_repeats)
    if rotorpy is None:
        print("RotorPy is not installed here: pip install rotorpy (see this script's docstring)")
    else:
        from importlib.metadata import version

        rows.append((f"RotorPy {version('rotorpy')} SE3Control (Crazyflie)", *rotorpy))
    print(f"{'simulator and controller':50s} {'s/flight':>9s} {'x real time':>11s} "
          f"{'RMS error m':>12s} {'max error m':>12s}")
    for label, wall, rms, worst in rows:
        print(f"{label:50s} {wall:9.4f} {args.seconds / wall:11.1f} {rms:12.3e} {worst:12.3e}")


if __name__ == "__main__":
    main()
