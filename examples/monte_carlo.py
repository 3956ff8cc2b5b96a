"""Monte Carlo robustness study: the paper's flight on many perturbed vehicles, as a campaign.

Every controller keeps the nominal vehicle (Table IV) as its model; each plant has its mass and
its three inertias multiplied by factors drawn uniformly from [1 - spread, 1 + spread] (seeded).
The campaign engine flies every vehicle with ISMC (sat) and AFGS-ISMC, computes the metrics in
the compiled loop (no time series), stores one row per flight in OUT/flights.parquet (run it
again after an interruption and it continues) and writes OUT/report.html.

Run:  python examples/monte_carlo.py [--flights 200] [--spread 0.2] [--seed 1] [--out mc]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

import fuzzysmc as fs
from fuzzysmc.campaign import write_report

CONTROLLERS = ("ISMC-sat", "AFGS-ISMC")
SUMMARY = ("settling_time", "recovery_time", "z_peak_deviation")


def study(flights: int, spread: float, seed: int) -> fs.Campaign:
    """The campaign: ``flights`` perturbed vehicles, each flown by every controller."""
    if not 0.0 <= spread < 1.0:
        raise fs.ConfigError(f"--spread {spread}: expected a fraction in [0, 1)")
    scale = {"scale": True, "low": 1.0 - spread, "high": 1.0 + spread}
    return fs.Campaign(
        controllers=CONTROLLERS, cases=flights, seed=seed, name="monte-carlo",
        scenario={"preset": "paper"},
        factors=[fs.Factor("vehicle.m", name="mass_factor", **scale),
                 fs.Factor(["vehicle.Ix", "vehicle.Iy", "vehicle.Iz"], name="inertia_factor",
                           **scale)])


def summary(cols: dict[str, np.ndarray]) -> str:
    """Per controller: flights that settled, median / 95th percentile of the key metrics."""
    lines = [f"{'controller':12s} {'settled':>9s} "
             + " ".join(f"{m + ' p50/p95':>30s}" for m in SUMMARY)]
    for name in CONTROLLERS:
        sel = cols["controller"] == name
        cells = []
        for m in SUMMARY:
            v = cols[m][sel]
            v = v[np.isfinite(v)]
            cells.append(f"{np.median(v):14.4g} / {np.percentile(v, 95):<13.4g}" if v.size
                         else f"{'never':>30s}")
        lines.append(f"{name:12s} {int(cols['settled'][sel].sum()):4d}/{int(sel.sum()):<4d} "
                     + " ".join(cells))
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--flights", type=int, default=200, help="perturbed vehicles (default 200)")
    ap.add_argument("--spread", type=float, default=0.2,
                    help="mass and inertia factors in [1 - spread, 1 + spread] (default 0.2)")
    ap.add_argument("--seed", type=int, default=1, help="random seed (default 1)")
    ap.add_argument("--out", type=Path, default=Path("monte-carlo"), help="campaign folder")
    args = ap.parse_args(argv)
    try:
        result = fs.run_campaign(study(args.flights, args.spread, args.seed), args.out)
        write_report(args.out)
    except fs.FuzzysmcError as exc:
        print(f"monte_carlo: {exc}", file=sys.stderr)
        return 2
    print(summary(result.to_numpy()))
    print(f"wrote {args.out / 'flights.parquet'} and {args.out / 'report.html'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
