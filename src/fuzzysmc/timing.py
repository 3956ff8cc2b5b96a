"""Quick timing of the compiled simulator on this machine (the ``fuzzysmc bench`` command).

The benchmarks that produce docs/performance.md live in ``bench/`` (they also time the peers);
this is the short version a user runs to see what their own machine does.
"""

from __future__ import annotations

import os
import statistics
import time
from dataclasses import dataclass

from .control.afgs import AFGSISMC
from .control.base import Controller
from .control.openloop import OpenLoop
from .control.smc import ISMC
from .params import QuadrotorParams
from .sim.scenario import Scenario
from .sim.simulate import simulate, simulate_many


@dataclass(frozen=True)
class Timing:
    """Median wall time of one flight and batch throughput for one controller."""

    label: str
    steps_per_run: int
    median_run_s: float
    batch_steps_per_s: float

    @property
    def real_time_factor(self) -> float:
        return self.steps_per_run * 1e-3 / self.median_run_s


def time_controller(label: str, controller: Controller, repeats: int = 7,
                    batch: int = 16) -> Timing:
    """Time the paper's 20 s flight at 1 kHz with ``controller`` (after compilation)."""
    p = QuadrotorParams()
    scenario = Scenario.paper()
    simulate(p, controller, scenario)  # compile / load the cache
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        simulate(p, controller, scenario)
        runs.append(time.perf_counter() - t0)
    cases = [(p, controller, scenario)] * batch
    t0 = time.perf_counter()
    simulate_many(cases)
    elapsed = time.perf_counter() - t0
    steps = scenario.n_samples
    return Timing(label, steps, statistics.median(runs), batch * steps / elapsed)


def run_quick_bench(repeats: int = 7, batch: int = 16) -> list[Timing]:
    """Time open-loop (plant, mixer, RK4 only), ISMC and AFGS-ISMC on the paper's flight."""
    p = QuadrotorParams()
    return [time_controller("open loop (plant + mixer + RK4)", OpenLoop.hover(p), repeats, batch),
            time_controller("ISMC-sat", ISMC(p, switching="sat"), repeats, batch),
            time_controller("AFGS-ISMC", AFGSISMC(p), repeats, batch)]


def cores() -> int:
    """Cores available to this process."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1
