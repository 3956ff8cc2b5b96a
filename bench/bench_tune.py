"""Benchmark the fair comparison (issue 15): SMC, ISMC-sgn, ISMC-sat and AFGS-ISMC tuned with
the same budget on the same training cases, judged on held-out cases and the paper's flight.

Run:  python bench/bench_tune.py [--budget 200] [--train-cases 64] [--test-cases 128]
      [--seed 0] [--out DIR] [--workers N] [--calibration 32]

1. Calibration: the CPU time per 14 s training flight of every controller's default
   configuration (``--calibration`` training cases on one thread, median of 3), so that a
   reduced run can be extrapolated to the full one with the measured per-flight cost.
2. The tuning itself (``fs.tune`` into ``--out``, default a folder under the temporary
   directory, kept): wall time, CPU time of the process (all its threads), evaluations per
   second, training flights per second, per controller the wall time of its tuning; the load
   average is sampled every 5 s (the machine is shared: its median and range are printed).
   A folder that already holds part of the run is continued: the times are then of the rest
   only (printed as such).

Prints the machine line, the numbers, and the headline (training and test objective, success
rates, paired win rates, claim verdicts; the same as ``DIR/report.md``); writes
``DIR/bench.json``. Copy the numbers into docs/performance.md, "Tuning", and the headline into
docs/tuning.md.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import tempfile
import threading
import time
from pathlib import Path

import numba
import numpy as np

import fuzzysmc as fs
from fuzzysmc.campaign.runner import run_campaign
from fuzzysmc.files import write_text
from fuzzysmc.timing import cores
from fuzzysmc.tuning import fair_comparison


def machine() -> str:
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return (f"{platform.processor() or platform.machine()}, {cores()} cores, "
            f"{platform.system()}; Python {platform.python_version()}, numpy {np.__version__}, "
            f"numba {numba.__version__}; load average {load:.2f} at the start")


class LoadSampler:
    """The 1-minute load average every ``period`` seconds, in a daemon thread."""

    def __init__(self, period: float = 5.0) -> None:
        self.period = period
        self.samples: list[float] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.wait(self.period):
            self.samples.append(os.getloadavg()[0])

    def __enter__(self) -> LoadSampler:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()


def calibrate(tuning: fs.Tuning, cases: int) -> dict[str, float]:
    """CPU seconds per training flight of each controller's default configuration, one
    thread, median of 3 campaigns of ``cases`` flights."""
    out = {}
    for t in tuning.controllers:
        base = tuning.training_campaign([t.spec()]).to_dict()
        def of(n: int, base: dict = base) -> fs.Campaign:
            return fs.Campaign.from_dict({**base, "campaign": {**base["campaign"], "cases": n}})
        camp = of(cases)
        run_campaign(of(2), None, workers=1, progress=False)  # compiled and warm
        times = []
        for _ in range(3):
            c0 = time.process_time()
            run_campaign(camp, None, workers=1, progress=False)
            times.append(time.process_time() - c0)
        out[str(t.label)] = statistics.median(times) / cases
    return out


def _ci(lo: float | None, hi: float | None) -> str:
    if lo is None or hi is None:
        return "[n/a]"
    return f"[{lo:.2f}, {hi:.2f}]"


def headline(result: fs.TuneResult) -> list[str]:
    ev = result.evaluation or {}
    lines = ["controller | dim | train default -> tuned | test default -> tuned | "
             "test success default / tuned (95 % Wilson)"]
    test = ev.get("test", {})
    per = test.get("controllers", {})
    for label, tr in ev.get("train", {}).items():
        d, t = per.get(f"{label} (default)", {}), per.get(f"{label} (tuned)", {})

        def succ(x: dict) -> str:
            if not x:
                return "n/a"
            return (f"{x.get('success_rate', float('nan')):.3f} "
                    f"{_ci(x.get('success_low'), x.get('success_high'))}")
        lines.append(f"{label} | {tr['dimension']} | {tr['default']:.4g} -> {tr['tuned']:.4g} | "
                     f"{d.get('objective', float('nan')):.4g} -> "
                     f"{t.get('objective', float('nan')):.4g} | {succ(d)} / {succ(t)}")
    for pc in test.get("comparisons", []):
        if pc.get("metric") != "objective":
            continue
        lines.append(f"paired objective: {pc['a']} vs {pc['b']}: win rate "
                     f"{pc['win_rate']:.3f} {_ci(pc['win_low'], pc['win_high'])} over "
                     f"{pc['cases']} cases, median difference {pc['median_difference']:.4g} "
                     f"{_ci(pc['difference_low'], pc['difference_high'])}")
    for which, claims in ev.get("paper", {}).get("claims", {}).items():
        lines.append(f"paper's flight, {which}: " + "; ".join(
            f"{c['id']} {c['subject']}: {c['verdict']}" for c in claims))
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budget", type=int, default=200)
    ap.add_argument("--train-cases", type=int, default=64)
    ap.add_argument("--test-cases", type=int, default=128)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--calibration", type=int, default=32,
                    help="training flights per controller for the per-flight cost (0: skip)")
    args = ap.parse_args()
    out = args.out or Path(tempfile.gettempdir()) / (
        f"fuzzysmc-bench-tune-{args.budget}x{args.train_cases}-s{args.seed}")
    tuning = fair_comparison(budget=args.budget, train_cases=args.train_cases,
                             test_cases=args.test_cases, seed=args.seed)
    machine_line = machine()
    print(machine_line)
    n_cores = cores()
    continued = (out / "state").is_dir() and any((out / "state").iterdir())
    cal = calibrate(tuning, args.calibration) if args.calibration > 0 else {}
    for label, s in cal.items():
        print(f"calibration: {label:10s} {1e3 * s:6.1f} ms CPU per 14 s training flight "
              "(one thread, default configuration)")
    with LoadSampler() as load:
        t0, c0 = time.perf_counter(), time.process_time()
        result = fs.tune(tuning, out, workers=args.workers, progress=None)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    evaluations = sum(len(ct.evaluations) for ct in result.controllers.values())
    train_flights = sum(e.flights for ct in result.controllers.values()
                        for e in ct.evaluations)
    test_flights = 2 * len(tuning.controllers) * args.test_cases
    tune_wall = sum(ct.wall_time for ct in result.controllers.values())
    print(f"folder {out}{' (continued: the times are of the rest only)' if continued else ''}")
    print(f"total: wall {wall:.1f} s, CPU {cpu:.1f} s (CPU/wall {cpu / wall:.2f} on "
          f"{n_cores} cores); load average during the run: median "
          f"{statistics.median(load.samples) if load.samples else float('nan'):.2f}, "
          f"range {min(load.samples, default=float('nan')):.2f}-"
          f"{max(load.samples, default=float('nan')):.2f}")
    print(f"tuning: {evaluations} evaluations ({args.budget} per controller), {train_flights} "
          f"training flights in {tune_wall:.1f} s wall: {evaluations / tune_wall:.3f} "
          f"evaluations/s, {train_flights / tune_wall:.1f} flights/s")
    print(f"evaluation: {test_flights} test flights + the paper's flight, "
          f"{wall - tune_wall:.1f} s wall (reference flights included)")
    per = {}
    for label, ct in result.controllers.items():
        flights = sum(e.flights for e in ct.evaluations)
        per[label] = {"wall_time": ct.wall_time, "evaluations": len(ct.evaluations),
                      "flights": flights, "dimension": len(ct.parameters)}
        print(f"  {label:10s} d = {len(ct.parameters):2d}: {ct.wall_time:7.1f} s wall, "
              f"{flights} flights, {flights / ct.wall_time:.1f} flights/s, "
              f"{len(ct.evaluations) / ct.wall_time:.3f} evaluations/s")
    if cal:
        cpu_full = sum(cal[label] * 200 * 64 for label in cal) + sum(
            cal[label] * 2 * 128 for label in cal)
        print(f"extrapolated full run (200 x 64 per controller + 2 x 128 test flights each) "
              f"from the calibration: {cpu_full:.0f} s CPU, {cpu_full / n_cores:.0f} s wall "
              f"on {n_cores} free cores")
    print()
    for line in headline(result):
        print(line)
    bench = {"machine": machine_line, "wall": wall, "cpu": cpu, "cores": n_cores,
             "continued": continued, "load": load.samples, "evaluations": evaluations,
             "train_flights": train_flights, "test_flights": test_flights,
             "tune_wall": tune_wall, "controllers": per, "calibration_cpu_per_flight": cal,
             "args": {k: (str(v) if isinstance(v, Path) else v) for k, v in vars(args).items()}}
    write_text(out / "bench.json", json.dumps(bench, indent=1) + "\n")


if __name__ == "__main__":
    main()
