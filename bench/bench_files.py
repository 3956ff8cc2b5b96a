"""Benchmark of the result files (issue 10): ``Result.save`` (atomic pair, SHA-256) and
``Result.load`` (verified) of the paper's 20 s AFGS-ISMC flight, and what the verification and
the atomic writing cost: a plain ``numpy.savetxt`` / ``numpy.loadtxt`` of the same table, and
:func:`fuzzysmc.files.check_output_folder` of a folder holding five such runs.

It uses only the public API, so the same script times another version of fuzzysmc
(``PYTHONPATH=/path/to/other/src python bench/bench_files.py``); the folder check is skipped
where ``fuzzysmc.files`` does not exist.

Usage::

    python bench/bench_files.py [--runs 7] [--dir /tmp/fuzzysmc-bench-files]
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

import fuzzysmc as fs


def median_time(fn, runs: int) -> float:
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--dir", default=None, help="scratch folder (default: a temporary one)")
    args = ap.parse_args()
    scratch = Path(args.dir or tempfile.mkdtemp(prefix="fuzzysmc-bench-files-"))
    scratch.mkdir(parents=True, exist_ok=True)
    p = fs.QuadrotorParams()
    result = fs.simulate(p, fs.AFGSISMC(p), fs.Scenario.paper())
    path = scratch / "run.csv"
    result.save(path)
    size = path.stat().st_size
    names, table = result.table()

    save = median_time(lambda: result.save(path), args.runs)
    load = median_time(lambda: fs.Result.load(path), args.runs)
    plain = scratch / "plain.csv"
    savetxt = median_time(lambda: np.savetxt(plain, table, fmt="%.17g", delimiter=",",
                                             header=",".join(names), comments=""), args.runs)
    loadtxt = median_time(lambda: np.loadtxt(plain, delimiter=",", skiprows=1, ndmin=2),
                          args.runs)
    print(f"fuzzysmc {fs.__version__}, {platform.platform()}, {os.cpu_count()} CPUs, "
          f"Python {platform.python_version()}, numpy {np.__version__}; medians of {args.runs}")
    print(f"  20 s AFGS-ISMC flight: {len(result.t)} rows, CSV {size / 1e6:.1f} MB")
    print(f"  Result.save            {1e3 * save:8.1f} ms")
    print(f"  numpy.savetxt alone    {1e3 * savetxt:8.1f} ms")
    print(f"  Result.load            {1e3 * load:8.1f} ms")
    print(f"  numpy.loadtxt alone    {1e3 * loadtxt:8.1f} ms")
    try:
        from fuzzysmc.files import OutputFolder, check_output_folder
    except ImportError:
        print("  (no fuzzysmc.files in this version: folder check skipped)")
    else:
        folder = scratch / "folder"
        with OutputFolder(folder, command="bench") as out:
            for i in range(5):
                result.save(out.file(f"runs/run{i}.csv"))
                out.file(f"runs/run{i}.csv.json")
        check = median_time(lambda: check_output_folder(folder), args.runs)
        sizes = median_time(lambda: check_output_folder(folder, verify_hashes=False), args.runs)
        print(f"  check_output_folder, 5 runs ({5 * size / 1e6:.0f} MB): {1e3 * check:.1f} ms "
              f"with SHA-256, {1e3 * sizes:.2f} ms sizes only")
    if args.dir is None:
        shutil.rmtree(scratch)


if __name__ == "__main__":
    main()
