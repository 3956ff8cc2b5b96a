"""Benchmark the controllers: the compiled law per sample, and the paper's flight per run and in
batch, for SMC, ISMC-sgn, ISMC-sat and AFGS-ISMC; then user controllers side by side with the
built-in ISMC-sat: ISMC-sat rewritten as a compiled user law (examples/user_ismc.py, the same
flight bit for bit), a compiled PD and the same PD as a Python object (examples/own_controller.py).

Run:  python bench/bench_controllers.py [--repeats 15] [--batch 32] [--user-only]

Prints medians (these machines are noisy) and writes nothing; copy the table into
docs/performance.md together with the machine line it prints.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys
import time
from pathlib import Path

import numba
import numpy as np
from numba import njit

import fuzzysmc as fs
from fuzzysmc.control.laws import controller_update
from fuzzysmc.timing import cores


@njit  # not cached: its cache could not see edits to the package kernels it inlines
def _law_loop(kernel, state, xs, ref, n):
    u = np.zeros(4)
    sig = np.zeros((4, 5))
    acc = 0.0
    for k in range(n):
        controller_update(kernel, state, k * 1e-3, xs[k % xs.shape[0]], ref, u, sig)
        acc += u[0]
    return acc


def law_ns_per_sample(ctrl: fs.Controller, result: fs.Result, n: int = 200_000) -> float:
    """Median ns per controller sample, replaying recorded states of a real flight."""
    k = ctrl.kernel()
    ref = np.zeros((3, 4))
    ref[0] = (0.9, 0.5, 0.5, 4.0)
    xs = np.ascontiguousarray(result.x)
    _law_loop(k, ctrl.new_state(), xs, ref, 10)
    times = []
    for _ in range(5):
        state = ctrl.new_state()
        t0 = time.perf_counter()
        _law_loop(k, state, xs, ref, n)
        times.append(time.perf_counter() - t0)
    return statistics.median(times) / n * 1e9


def flight_seconds(p: fs.QuadrotorParams, ctrl: object, scenario: fs.Scenario,
                   repeats: int) -> float:
    """Median wall time of one flight, s (the first, compiling one, not counted)."""
    fs.simulate(p, ctrl, scenario.replace(duration=0.01))
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fs.simulate(p, ctrl, scenario)
        runs.append(time.perf_counter() - t0)
    return statistics.median(runs)


def user_controllers(p: fs.QuadrotorParams, scenario: fs.Scenario, repeats: int) -> None:
    """The per-sample cost of user controllers beside the built-in ISMC-sat (issue targets:
    a compiled law doing ISMC-sat's arithmetic <= 1.2x the built-in; a Python PD >= 50 000
    samples/s)."""
    examples = str(Path(__file__).resolve().parent.parent / "examples")
    sys.path.insert(0, examples)
    import own_controller
    import user_ismc

    n = scenario.n_samples
    t0 = time.perf_counter()
    twin = user_ismc.compiled_ismc(p)
    fs.simulate(p, twin, scenario.replace(duration=0.01))
    first = time.perf_counter() - t0
    rows = [("ISMC-sat (built-in)", fs.ISMC(p, switching="sat")),
            ("ISMC-sat (compiled user law)", twin),
            ("PD (compiled user law)", own_controller.compiled_pd),
            ("PD (Python object)", own_controller.PythonPD(p))]
    print(f"\nuser controllers, paper flight ({n} samples), medians of {repeats}; the compiled "
          f"twin's first use (law and its loop compiled) {first:.2f} s")
    print(f"{'controller':30s} {'ms/flight':>10s} {'ns/sample':>10s} {'samples/s':>12s} "
          f"{'x built-in':>11s}")
    base = None
    for label, ctrl in rows:
        reps = max(3, repeats // 3) if "Python" in label else repeats
        sec = flight_seconds(p, ctrl, scenario, reps)
        base = base or sec
        print(f"{label:30s} {sec * 1e3:10.2f} {sec / n * 1e9:10.0f} {n / sec:12.0f} "
              f"{sec / base:11.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--user-only", action="store_true", help="only the user controllers")
    args = ap.parse_args()
    p = fs.QuadrotorParams()
    scenario = fs.Scenario.paper()
    if args.user_only:
        print(f"machine: {platform.processor() or platform.machine()}, {cores()} cores, "
              f"Python {platform.python_version()}, numpy {np.__version__}, numba "
              f"{numba.__version__}")
        user_controllers(p, scenario, args.repeats)
        return
    ctrls = [fs.OpenLoop.hover(p), fs.SMC(p), fs.ISMC(p, switching="sgn"),
             fs.ISMC(p, switching="sat"), fs.AFGSISMC(p, orientation="text")]
    print(f"machine: {platform.processor() or platform.machine()}, {cores()} cores, "
          f"Python {platform.python_version()}, numpy {np.__version__}, numba {numba.__version__}")
    print(f"paper flight: {scenario.duration:g} s at Ts = {scenario.Ts * 1e3:g} ms "
          f"({scenario.n_samples} samples), medians of {args.repeats}")
    print(f"{'controller':22s} {'law ns/sample':>14s} {'ms/run':>9s} {'x real time':>12s} "
          f"{'batch M steps/s':>16s} {'decimation=10':>16s}")
    for c in ctrls:
        r = fs.simulate(p, c, scenario)
        law = law_ns_per_sample(c, r) if not isinstance(c, fs.OpenLoop) else float("nan")
        runs = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            fs.simulate(p, c, scenario)
            runs.append(time.perf_counter() - t0)
        run = statistics.median(runs)
        t0 = time.perf_counter()
        fs.simulate_many([(p, c, scenario)] * args.batch)
        batch = args.batch * scenario.n_samples / (time.perf_counter() - t0)
        t0 = time.perf_counter()
        fs.simulate_many([(p, c, scenario)] * args.batch, decimation=10)
        thin = args.batch * scenario.n_samples / (time.perf_counter() - t0)
        print(f"{c.name:22s} {law:14.0f} {run * 1e3:9.2f} {scenario.duration / run:12.0f} "
              f"{batch / 1e6:16.2f} {thin / 1e6:16.2f}")
    user_controllers(p, scenario, args.repeats)


if __name__ == "__main__":
    main()
