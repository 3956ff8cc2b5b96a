"""The ``fuzzysmc`` command. Thin: it parses arguments and calls the library.

Every error a user can cause (bad value, bad file) is a :class:`fuzzysmc.FuzzysmcError`; it is
printed as one line on stderr and the command exits with status 2.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from . import __version__
from .errors import FuzzysmcError

EPILOG_MAIN = """examples:
  fuzzysmc reproduce --out paper-results      reproduce the paper's figures, metrics and report
  fuzzysmc simulate flight.toml --out run.csv  fly one configured scenario
  fuzzysmc surfaces --out surfaces            plot the lambda, beta and K fuzzy surfaces
  fuzzysmc fuzzy export paper-fls1 --format fis --out fls1.fis
  fuzzysmc bench                              time the compiled simulator on this machine
"""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="fuzzysmc",
        description="Fuzzy gain-scheduled integral sliding mode control of a quadrotor.",
        epilog=EPILOG_MAIN, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"fuzzysmc {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    # --- subcommands: each _add_* registers one and sets args.func ---
    _add_reproduce(sub)
    return parser


# --- reproduce (issue 5) -------------------------------------------------------------------
EPILOG_REPRODUCE = """examples:
  fuzzysmc reproduce --out paper-results          the paper's 20 s flight, all five controllers
  fuzzysmc reproduce --out /tmp/smoke --quick     a shorter flight for smoke tests
  fuzzysmc reproduce --out results --no-progress  no progress bar (it is off anyway when stderr
                                                  is not a terminal)

writes into DIR: figures/figNN_*.png|svg (Figs 4-18, rotor speeds, 3D path), metrics.csv,
metrics.md, claims.csv, report.md, report.html (self-contained) and runs/*.csv + .json.
"""


def _add_reproduce(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "reproduce", help="reproduce the paper's figures, metrics and claims in one command",
        description="Fly the paper's scenario with SMC, ISMC (sgn), ISMC (sat) and AFGS-ISMC "
                    "(both Table III orientations), compute the metrics, check the paper's "
                    "claims and write figures, tables and a report.",
        epilog=EPILOG_REPRODUCE, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", metavar="DIR", default="paper-results",
                   help="output folder, created if needed (default: %(default)s)")
    p.add_argument("--quick", action="store_true",
                   help="shorter flight (ends 4 s after the disturbance) for smoke tests")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--no-progress", action="store_true", help="never draw the progress bar")
    g.add_argument("--progress", action="store_true",
                   help="draw the progress bar even when stderr is not a terminal")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="threads for the simulations (default: all cores)")
    p.set_defaults(func=_cmd_reproduce)


def _cmd_reproduce(args: argparse.Namespace) -> int:
    import shlex
    import time

    from .errors import ConfigError
    from .reproduce import reproduce_paper

    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"--workers {args.workers}: expected an integer >= 1")
    progress = False if args.no_progress else (True if args.progress else None)
    t0 = time.perf_counter()
    command = " ".join(shlex.quote(a) for a in ["fuzzysmc", "reproduce", "--out", args.out]
                       + (["--quick"] if args.quick else []))
    rep = reproduce_paper(args.out, quick=args.quick, progress=progress, workers=args.workers,
                          command=command)
    n_fig = sum(len(v) for v in rep.figures.values())
    print(f"fuzzysmc reproduce: {rep.n_holding} of {len(rep.claims)} claim checks hold; "
          f"wrote {rep.out_dir / 'report.html'} ({n_fig} figure files, "
          f"{len(rep.results)} runs) in {time.perf_counter() - t0:.1f} s")
    bad = [r for r in rep.results if not r.ok]
    for r in bad:
        print(f"fuzzysmc reproduce: warning: run {r.label!r} stopped: {r.status}",
              file=sys.stderr)
    return 0
# --- end reproduce ---------------------------------------------------------------------------


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except FuzzysmcError as exc:
        print(f"fuzzysmc {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"fuzzysmc {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
