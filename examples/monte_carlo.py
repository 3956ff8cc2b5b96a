"""Monte Carlo robustness study: the paper's flight on many perturbed vehicles.

Every controller keeps the nominal vehicle (Table IV) as its model; each plant has its mass and
its three inertias multiplied by factors drawn uniformly from [1 - spread, 1 + spread] (seeded,
so a run is repeatable). The flights go through ``simulate_many`` in chunks, their metrics are
kept and the time series dropped, so memory stays flat however many flights you ask for.

Run:  python examples/monte_carlo.py [--flights 200] [--spread 0.2] [--seed 1] [--out mc.csv]

Writes one CSV row per flight, controller and channel (the metric columns of docs/metrics.md
plus the two factors and the run status) and prints, per controller and channel, how many
flights stabilised and the median / 95th percentile of settling time, recovery time and peak
deviation after the disturbance.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path

import numpy as np

import fuzzysmc as fs
from fuzzysmc.analysis import METRICS, result_metrics
from fuzzysmc.progress import ProgressBar

CONTROLLERS = {"ISMC (sat)": lambda p: fs.ISMC(p, switching="sat"),
               "AFGS-ISMC (text)": lambda p: fs.AFGSISMC(p, orientation="text")}
SUMMARY = ("settling_time", "recovery_time", "peak_deviation")


def run(flights: int, spread: float, seed: int, out: Path, chunk: int = 32,
        progress: bool | None = None) -> list[dict]:
    """Fly ``flights`` perturbed vehicles with every controller; write and return the rows."""
    if flights < 1:
        raise fs.ConfigError(f"--flights {flights}: expected an integer >= 1")
    if not 0.0 <= spread < 1.0:
        raise fs.ConfigError(f"--spread {spread}: expected a fraction in [0, 1)")
    nominal = fs.QuadrotorParams()
    scenario = fs.Scenario.paper()
    rng = np.random.default_rng(seed)
    factors = rng.uniform(1.0 - spread, 1.0 + spread, size=(flights, 2))  # (mass, inertia)
    cases = [(nominal.scaled(mass=fm, inertia=fi), make(nominal), scenario, label)
             for fm, fi in factors for label, make in CONTROLLERS.items()]
    rows: list[dict] = []
    bar = ProgressBar(len(cases), "flights", force=bool(progress), enabled=progress is not False)
    try:
        for start in range(0, len(cases), chunk):
            part = cases[start:start + chunk]
            results = fs.simulate_many(
                part, progress=lambda done, _total, s=start: bar.update(s + done))
            for j, r in enumerate(results):
                fm, fi = factors[(start + j) // len(CONTROLLERS)]
                for m in result_metrics(r, scenario):
                    rows.append({"flight": (start + j) // len(CONTROLLERS), "mass_factor": fm,
                                 "inertia_factor": fi, "status": r.status,
                                 "controller": m.controller, "channel": m.channel,
                                 **m.values()})
    finally:
        bar.close()
    with open(out, "w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return rows


def summary(rows: list[dict]) -> str:
    """Per controller and channel: stabilised flights and percentiles of the key metrics."""
    lines = [f"{'controller':18s} {'ch':5s} {'stable':>7s} "
             + " ".join(f"{name + ' p50/p95':>26s}" for name in SUMMARY)]
    for label in CONTROLLERS:
        for ch in ("z", "phi", "theta", "psi"):
            sel = [r for r in rows if r["controller"] == label and r["channel"] == ch]
            stable = sum(1 for r in sel if r["status"] == "ok"
                         and math.isfinite(r["settling_time"])
                         and math.isfinite(r["recovery_time"]))
            cells = []
            for name in SUMMARY:
                v = np.array([r[name] for r in sel], dtype=float)
                v = v[np.isfinite(v)]
                unit = next(m.unit for m in METRICS if m.name == name)
                unit = unit.replace("{y}", "m" if ch == "z" else "rad")
                cells.append(f"{np.median(v):10.4g} / {np.percentile(v, 95):<9.4g} {unit:4s}"
                             if v.size else f"{'never':>26s}")
            lines.append(f"{label:18s} {ch:5s} {stable:3d}/{len(sel):<3d} " + " ".join(cells))
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--flights", type=int, default=200, help="perturbed vehicles (default 200)")
    ap.add_argument("--spread", type=float, default=0.2,
                    help="mass and inertia factors in [1 - spread, 1 + spread] (default 0.2)")
    ap.add_argument("--seed", type=int, default=1, help="random seed (default 1)")
    ap.add_argument("--out", type=Path, default=Path("monte_carlo.csv"), help="CSV to write")
    args = ap.parse_args(argv)
    try:
        rows = run(args.flights, args.spread, args.seed, args.out)
    except fs.FuzzysmcError as exc:
        print(f"monte_carlo: {exc}", file=sys.stderr)
        return 2
    print(summary(rows))
    print(f"wrote {args.out} ({len(rows)} rows)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
