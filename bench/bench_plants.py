"""Benchmark the realistic plants against the paper's reduced model: per 20 s flight at 1 kHz,
each effect alone and all together (rigid body + rotor lag + sensors + Dryden turbulence), for
ISMC-sat and AFGS-ISMC, side by side in one run.

Run:  python bench/bench_plants.py [--repeats 9]

Prints medians and minima (these machines are noisy) and the ratio to the reduced model; copy
the table into docs/performance.md with the machine line it prints.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import numba
import numpy as np

import fuzzysmc as fs
from fuzzysmc.plants.wind import Turbulence, Wind
from fuzzysmc.timing import cores


def flights() -> list[tuple[str, fs.QuadrotorParams, fs.Scenario]]:
    p = fs.QuadrotorParams()
    sc = fs.Scenario.paper()
    wind = sc.replace(wind=Wind(mean=(3.0, 0.0, 0.0), turbulence=Turbulence("moderate", seed=1)))
    noise = (0.005, 0.02) * 3 + (0.02, 0.05) * 3
    realistic = p.replace(model="rigid-body", motor_time_constant=0.03, sensor_noise=noise,
                          sensor_delay=2)
    return [("reduced model (the paper's)", p, sc),
            ("rigid body", p.replace(model="rigid-body"), sc),
            ("rotor lag 30 ms", p.replace(motor_time_constant=0.03), sc),
            ("sensors (noise, 2 ms delay)", p.replace(sensor_noise=noise, sensor_delay=2), sc),
            ("Dryden turbulence + wind", p, wind),
            ("all four together", realistic, wind.replace(sensor_seed=1))]


def timed(params: fs.QuadrotorParams, ctrl: fs.Controller, sc: fs.Scenario, repeats: int
          ) -> tuple[float, float]:
    fs.simulate(params, ctrl, sc)  # compile or load from the cache
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fs.simulate(params, ctrl, sc)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=9)
    args = ap.parse_args()
    print(f"machine: {platform.machine()}, {cores()} cores, Python {platform.python_version()}, "
          f"numpy {np.__version__}, numba {numba.__version__}")
    p = fs.QuadrotorParams()
    for name, ctrl in (("ISMC-sat", fs.ISMC(p, switching="sat")), ("AFGS-ISMC", fs.AFGSISMC(p))):
        print(f"\n{name}: ms per 20 s flight (median, min) and ratio of the medians")
        base = None
        for label, params, sc in flights():
            med, best = timed(params, ctrl, sc, args.repeats)
            base = med if base is None else base
            print(f"  {label:32s} {1e3 * med:7.1f} {1e3 * best:7.1f}   x{med / base:.2f}")


if __name__ == "__main__":
    main()
