"""The Monte Carlo example: every perturbed vehicle (+-20 % mass and inertia) stabilises."""

from __future__ import annotations

import csv
import math
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))
import monte_carlo  # noqa: E402


def test_every_perturbed_flight_stabilises_and_is_written(tmp_path):
    out = tmp_path / "mc.csv"
    rows = monte_carlo.run(3, 0.2, seed=7, out=out, chunk=4, progress=False)
    assert len(rows) == 3 * len(monte_carlo.CONTROLLERS) * 4
    for r in rows:
        assert 0.8 <= r["mass_factor"] <= 1.2 and 0.8 <= r["inertia_factor"] <= 1.2
        assert r["status"] == "ok"
        assert math.isfinite(r["settling_time"]) and math.isfinite(r["recovery_time"]), r
    with open(out, newline="", encoding="utf-8") as fh:
        assert len(list(csv.DictReader(fh))) == len(rows)
    assert "3/3" in monte_carlo.summary(rows)
    # Seeded: the same seed draws the same vehicles.
    again = monte_carlo.run(3, 0.2, seed=7, out=tmp_path / "b.csv", progress=False)
    assert [r["mass_factor"] for r in again] == [r["mass_factor"] for r in rows]


@pytest.mark.parametrize("args,needle", [(["--flights", "0"], "--flights 0"),
                                         (["--spread", "1.5"], "--spread 1.5")])
def test_bad_arguments_exit_2(tmp_path, capsys, args, needle):
    assert monte_carlo.main([*args, "--out", str(tmp_path / "x.csv")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0]
