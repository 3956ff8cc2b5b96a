"""The Monte Carlo example: every perturbed vehicle (+-20 % mass and inertia) stabilises."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))
import monte_carlo  # noqa: E402


def test_every_perturbed_flight_settles_and_is_written(tmp_path, capsys):
    out = tmp_path / "mc"
    assert monte_carlo.main(["--flights", "3", "--seed", "7", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "3/3" in text and (out / "report.html").is_file()
    cols = monte_carlo.fs.campaign.read_flights(out)
    cols = {k: np.array(v) for k, v in cols.to_pydict().items()}
    assert len(cols["flight_id"]) == 3 * len(monte_carlo.CONTROLLERS)
    assert ((0.8 <= cols["mass_factor"]) & (cols["mass_factor"] <= 1.2)).all()
    assert (cols["status"] == "ok").all() and cols["settled"].all()
    assert np.isfinite(cols["settling_time"]).all() and np.isfinite(cols["recovery_time"]).all()
    # Seeded: the same seed draws the same vehicles; paired: both controllers fly each one.
    again = monte_carlo.study(3, 0.2, 7)
    assert again.identity() == monte_carlo.study(3, 0.2, 7).identity()
    np.testing.assert_array_equal(cols["mass_factor"][0::2], cols["mass_factor"][1::2])


@pytest.mark.parametrize("args,needle", [(["--flights", "0"], "cases = 0"),
                                         (["--spread", "1.5"], "--spread 1.5")])
def test_bad_arguments_exit_2(tmp_path, capsys, args, needle):
    assert monte_carlo.main([*args, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0]
