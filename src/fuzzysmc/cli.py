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
    return parser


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
