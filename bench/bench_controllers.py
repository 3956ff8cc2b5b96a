"""Benchmark the controllers: the compiled law per sample, and the paper's flight per run and in
batch, for SMC, ISMC-sgn, ISMC-sat and AFGS-ISMC.

Run:  python bench/bench_controllers.py [--repeats 15] [--batch 32]

Prints medians (these machines are noisy) and writes nothing; copy the table into
docs/performance.md together with the machine line it prints.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--batch", type=int, default=32)
    args = ap.parse_args()
    p = fs.QuadrotorParams()
    scenario = fs.Scenario.paper()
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


if __name__ == "__main__":
    main()
