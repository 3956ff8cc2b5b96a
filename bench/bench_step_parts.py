"""Where an open-loop plant step's time goes: the allocation (``mix_rotors``) and one RK4 step
of the reduced model (four ``rates`` calls on 12-value tuples), each alone in a compiled loop,
against a whole step of a metrics-only flight (``fs.measure``, open loop, the paper's 20 s
flight: allocation, rotor inputs, disturbances, RK4 on the 17-value plant state, divergence
checks, in-loop metrics).

Run:  python bench/bench_step_parts.py      (CPU time, minimum of 9; docs/performance.md)
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from numba import njit

import fuzzysmc as fs
from fuzzysmc.mixer import mix_rotors, mixer_coefficients
from fuzzysmc.model import model_coefficients, rates


@njit(nogil=True)  # not cached: it inlines package kernels
def _loop_mix(mc, n):
    acc = 0.0
    for k in range(n):
        r = mix_rotors(mc, 10.791 + 1e-6 * k, 1e-4, -1e-4, 1e-5)
        acc += r[0] + r[8]
    return acc


@njit(nogil=True, inline="always")
def _axpy12(x, a, y):
    return (x[0] + a * y[0], x[1] + a * y[1], x[2] + a * y[2], x[3] + a * y[3],
            x[4] + a * y[4], x[5] + a * y[5], x[6] + a * y[6], x[7] + a * y[7],
            x[8] + a * y[8], x[9] + a * y[9], x[10] + a * y[10], x[11] + a * y[11])


@njit(nogil=True, inline="always")
def _rates(c, x):
    return rates(c, x, 10.8, 0.01, 0.01, 0.001, 100.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@njit(nogil=True)
def _loop_rk4(c, n, h):
    x = (0.1, 0.0, 0.2, 0.0, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 4.0, 0.0)
    for _ in range(n):
        k1 = _rates(c, x)
        k2 = _rates(c, _axpy12(x, 0.5 * h, k1))
        k3 = _rates(c, _axpy12(x, 0.5 * h, k2))
        k4 = _rates(c, _axpy12(x, h, k3))
        x = _axpy12(_axpy12(_axpy12(_axpy12(x, h / 6.0, k1), h / 3.0, k2), h / 3.0, k3),
                    h / 6.0, k4)
    return x[0] + x[10] + x[8]


def best(f: Callable[..., Any], *args: Any) -> float:
    """Minimum CPU time of 9 calls, s (after a warm-up call)."""
    f(*args)
    times = []
    for _ in range(9):
        t0 = time.process_time()
        f(*args)
        times.append(time.process_time() - t0)
    return min(times)


def main() -> None:
    p = fs.QuadrotorParams()
    n = 20_000
    print(f"mix_rotors alone: {best(_loop_mix, mixer_coefficients(p), n) / n * 1e9:.1f} ns")
    rk4 = best(_loop_rk4, model_coefficients(p), n, 1e-3) / n * 1e9
    print(f"one RK4 step of the reduced model (four rates calls): {rk4:.1f} ns")
    open_loop = fs.OpenLoop(u0=(p.m * p.g, 0.0, 0.0, 0.0))
    sc = fs.Scenario.paper()
    whole = best(fs.measure, p, open_loop, sc) / (sc.n_samples - 1) * 1e9
    print(f"a whole step of fs.measure, open loop, paper flight: {whole:.1f} ns")


if __name__ == "__main__":
    main()
