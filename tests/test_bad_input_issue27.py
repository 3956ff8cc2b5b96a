"""Issue 27: bad input to the newer surfaces -- campaign and tuning descriptions, the standalone
controller API, the public functions -- is one fuzzysmc error naming the field or argument and
the value (through the CLI: one line, exit 2), never a raw Python error or exit 3, and a refused
sample never poisons a controller.

The description abuses are generated: every leaf of a full campaign and of a full tuning
description is replaced by a nested array and by an inline table (``python
tests/test_bad_input_issue27.py`` prints the counts)."""

from __future__ import annotations

import copy
import math
import sys
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

import fuzzysmc as fs
from fuzzysmc.campaign import Campaign, Factor, run_campaign
from fuzzysmc.cli import main
from fuzzysmc.tuning import Tuning

SCENARIO = {"preset": "empty", "duration": 1.0, "references": {"z": 1.0},
            "disturbances": [{"channel": "z", "kind": "pulse", "magnitude": -1.0, "start": 0.5,
                              "duration": 0.1}]}


def small_campaign() -> Campaign:
    return Campaign(controllers=["ISMC-sat", "AFGS-ISMC"], cases=2, seed=1, scenario=SCENARIO,
                    factors=[Factor("vehicle.m", scale=True, low=0.9, high=1.1, name="mass"),
                             Factor("scenario.references.z", low=0.5, high=2.0, name="z_ref"),
                             Factor("config.z.boundary_layer", low=0.1, high=0.5,
                                    applies_to=["ISMC-sat"], name="bl")])


def small_tuning() -> Tuning:
    return Tuning.from_dict({
        "tune": {"name": "t", "budget": 4, "population": 4, "seed": 1},
        "objective": {"weights": {"z_iae": 1.0}, "scales": {"z_iae": 1.0}},
        "training": {"cases": 2, "seed": 1, "scenario": SCENARIO,
                     "factors": [{"target": "vehicle.m", "scale": True, "low": 0.9,
                                  "high": 1.1}]},
        "test": {"cases": 2, "seed": 2, "paper_flight": False},
        "controllers": [{"type": "ISMC-sat", "parameters": [
            {"target": "config.z.K", "low": 0.5, "high": 40.0, "log": True}]}]})


def _leaves(d: Any, path: tuple[Any, ...] = ()) -> Iterator[tuple[Any, ...]]:
    if isinstance(d, dict):
        for k, v in d.items():
            yield from _leaves(v, (*path, k))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            yield from _leaves(v, (*path, i))
    else:
        yield path


def _mutated(base: dict[str, Any], path: tuple[Any, ...], value: Any) -> dict[str, Any]:
    d = copy.deepcopy(base)
    target = d
    for p in path[:-1]:
        target = target[p]
    target[path[-1]] = value
    return d


#: What a value can be replaced with that TOML allows and no field takes.
STRUCTURES = {"nested array": [[1.0]], "inline table": {"a": 1}}


def _mutations(base: dict[str, Any]) -> list[tuple[tuple[Any, ...], str]]:
    return [(path, kind) for path in _leaves(base) for kind in STRUCTURES]


CAMPAIGN_BASE = small_campaign().to_dict()
TUNING_BASE = small_tuning().to_dict()
CAMPAIGN_MUTATIONS = _mutations(CAMPAIGN_BASE)
TUNING_MUTATIONS = _mutations(TUNING_BASE)


def _field(path: tuple[Any, ...]) -> str:
    return next(str(p) for p in reversed(path) if isinstance(p, str))


@pytest.mark.parametrize("which", ["campaign", "tuning"])
def test_a_structure_where_a_value_is_expected_names_the_field(which):
    base, build, mutations = ((CAMPAIGN_BASE, Campaign.from_dict, CAMPAIGN_MUTATIONS)
                              if which == "campaign" else
                              (TUNING_BASE, Tuning.from_dict, TUNING_MUTATIONS))
    assert len(mutations) > 100
    wrong = []
    for path, kind in mutations:
        try:
            build(_mutated(base, path, STRUCTURES[kind]))
        except fs.ConfigError as exc:
            if _field(path) not in str(exc):
                wrong.append((path, kind, str(exc)))
        except Exception as exc:  # noqa: BLE001 - what this test looks for
            wrong.append((path, kind, f"{type(exc).__name__}: {exc}"))
        else:
            wrong.append((path, kind, "accepted"))
    assert not wrong, wrong[:5]


CLI_DESCRIPTIONS = {
    "cases as a nested array": ('controllers = ["SMC"]\n[campaign]\ncases = [[2]]\n',
                                "campaign.cases = [[2]]"),
    "low as an inline table": ('controllers = ["SMC"]\n[campaign]\ncases = 2\n[[factors]]\n'
                               'target = "vehicle.m"\nlow = {a = 1}\nhigh = 2.0\n', "low"),
    "a factor target as a number": ('controllers = ["SMC"]\n[campaign]\ncases = 2\n'
                                    '[[factors]]\ntarget = 5\nlow = 1.0\nhigh = 2.0\n',
                                    "target = 5"),
    "a controller type as a table": ('[campaign]\ncases = 2\n[[controllers]]\ntype = {a = 1}\n',
                                     "controllers[0].type = {'a': 1}"),
    "controllers as a number": ('controllers = 3\n[campaign]\ncases = 2\n',
                                "campaign.controllers = 3"),
    "factors as a number": ('controllers = ["SMC"]\nfactors = 3\n[campaign]\ncases = 2\n',
                            "campaign.factors = 3"),
    "an empty controller file": ('[campaign]\ncases = 2\n[[controllers]]\nfile = ""\n',
                                 "controllers[0].file = ''"),
    "a controller file that is no flight": ('[campaign]\ncases = 2\n[[controllers]]\n'
                                            'file = "nope.toml"\n',
                                            "controllers[0].file = "),
    "weights as a number": ('controllers = ["SMC"]\n[campaign]\ncases = 2\n[[factors]]\n'
                            'target = "vehicle.allocation"\ndistribution = "choice"\n'
                            'values = ["clip", "priority"]\nweights = 3\n', "weights = 3"),
    "applies_to as a number": ('controllers = ["ISMC-sat"]\n[campaign]\ncases = 2\n'
                               '[[factors]]\ntarget = "config.z.K"\nlow = 1.0\nhigh = 2.0\n'
                               'applies_to = 4\n', "applies_to = 4"),
}


@pytest.mark.parametrize("case", sorted(CLI_DESCRIPTIONS))
def test_bad_campaign_descriptions_are_one_line_and_exit_2(tmp_path, capsys, case):
    text, needle = CLI_DESCRIPTIONS[case]
    path = tmp_path / "c.toml"
    path.write_text(text)
    assert main(["campaign", "run", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0] and "c.toml" in err[0], err
    assert "internal error" not in err[0]
    assert not (tmp_path / "o").exists()


TUNE_DESCRIPTIONS = {
    "a parameter target as a number": ("target = \"config.z.K\"", "target = 7",
                                       "target = 7"),
    "training factors as a number": (("training", "factors"), 3, "training.factors = 3"),
    "a controller type as an array": ('type = "ISMC-sat"', "type = [[1]]",
                                      "controllers[0].type = [[1]]"),
}


@pytest.mark.parametrize("case", sorted(TUNE_DESCRIPTIONS))
def test_bad_tuning_descriptions_are_one_line_and_exit_2(tmp_path, capsys, case):
    old, new, needle = TUNE_DESCRIPTIONS[case]
    if isinstance(old, tuple):  # a value set in the description's tables
        from fuzzysmc.campaign.tomlwrite import dumps

        text = dumps(_mutated(TUNING_BASE, old, new))
    else:
        text = small_tuning().to_toml()
        assert old in text
        text = text.replace(old, new, 1)
    path = tmp_path / "t.toml"
    path.write_text(text)
    assert main(["tune", "run", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0] and "t.toml" in err[0], err
    assert not (tmp_path / "o").exists()


# --- the standalone controller API ---------------------------------------------------------
def _controllers() -> dict[str, fs.Controller]:
    p = fs.QuadrotorParams()
    return {"SMC": fs.SMC(p), "ISMC": fs.ISMC(p), "AFGS-ISMC": fs.AFGSISMC(p)}


X = np.zeros(12)
REF = (0.1, -0.1, 0.2, 1.0)


def _bad_samples() -> dict[str, tuple[dict[str, Any], str]]:
    out: dict[str, tuple[dict[str, Any], str]] = {}
    for v in (math.nan, math.inf, -math.inf):
        out[f"t = {v}"] = ({"t": v}, "update(t = ")
        for i in range(12):
            x = X.copy()
            x[i] = v
            out[f"x[{i}] = {v}"] = ({"x": x}, f"update(x[{i}] = ")
        for i in range(4):
            r = list(REF)
            r[i] = v
            out[f"ref[{i}] = {v}"] = ({"ref": tuple(r)}, f"update(ref[0, {i}] = ")
    out["time going backwards"] = ({"t": 0.0005}, "earlier than the previous sample")
    out["t as a string"] = ({"t": "0.2"}, "update(t = '0.2')")
    out["t as None"] = ({"t": None}, "update(t = None)")
    out["x of strings"] = ({"x": ["0"] * 12}, "update(x = ")
    out["x as a string"] = ({"x": "zeros"}, "update(x = 'zeros')")
    out["x of 11"] = ({"x": np.zeros(11)}, "update(x) has shape (11,)")
    out["ref of strings"] = ({"ref": ("a", "b", "c", "d")}, "update(ref = ")
    out["ref as a table"] = ({"ref": {"z": 1.0}}, "update(ref = ")
    return out


BAD_SAMPLES = _bad_samples()


@pytest.mark.parametrize("name", ["SMC", "ISMC", "AFGS-ISMC"])
def test_update_refuses_what_it_cannot_fly_and_is_never_poisoned(name):
    good = [(k * 1e-3, X, REF) for k in range(1, 40)]
    clean = _controllers()[name]
    clean.reset()
    want = [clean.update(*s) for s in good]
    ctrl = _controllers()[name]
    ctrl.reset()
    got = [ctrl.update(*good[0])]
    wrong = []
    for case, (change, needle) in BAD_SAMPLES.items():
        args = {"t": 0.002, "x": X, "ref": REF, **change}
        try:
            ctrl.update(args["t"], args["x"], args["ref"])
        except fs.ConfigError as exc:
            if needle not in str(exc):
                wrong.append((case, str(exc)))
        except Exception as exc:  # noqa: BLE001 - what this test looks for
            wrong.append((case, f"{type(exc).__name__}: {exc}"))
        else:
            wrong.append((case, "accepted"))
    assert not wrong, wrong[:5]
    got += [ctrl.update(*s) for s in good[1:]]
    # Every refused sample left the memory as it was: the same inputs as a clean controller.
    np.testing.assert_array_equal(np.array(got), np.array(want))
    # After reset() time may start again.
    ctrl.reset()
    np.testing.assert_array_equal(ctrl.update(*good[0]), want[0])


def test_update_accepts_the_same_time_twice():
    ctrl = fs.ISMC(fs.QuadrotorParams())
    ctrl.reset()
    a = ctrl.update(0.0, X, REF)
    assert np.all(np.isfinite(ctrl.update(0.0, X, REF))) and np.all(np.isfinite(a))


@pytest.mark.parametrize("kwargs,needle", [
    ({"out": 5}, "out = 5"),
    ({"client": "tcp://127.0.0.1:8786"}, "client = 'tcp://127.0.0.1:8786'"),
    ({"workers": "2"}, "workers = '2'"),
    ({"progress": "yes"}, "progress = 'yes'"),
    ({"repair": 1, "out": "x"}, "repair = 1"),
    ({"executor": "gpu"}, "executor = 'gpu'"),
])
def test_run_campaign_refuses_wrong_types_naming_the_argument(tmp_path, monkeypatch, kwargs,
                                                              needle):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(fs.ConfigError) as err:
        run_campaign(small_campaign(), **kwargs)
    assert needle in str(err.value)
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("kwargs,needle", [
    ({"out": 5}, "out = 5"),
    ({"client": 3}, "client = 3"),
    ({"evaluate": "no"}, "evaluate = 'no'"),
    ({"repair": "yes"}, "repair = 'yes'"),
])
def test_tune_refuses_wrong_types_naming_the_argument(kwargs, needle):
    with pytest.raises(fs.ConfigError) as err:
        fs.tune(small_tuning(), **kwargs)
    assert needle in str(err.value)


def test_run_campaign_refuses_a_campaign_that_is_not_one():
    with pytest.raises(fs.ConfigError, match="campaign = 'study.toml'"):
        run_campaign("study.toml")  # type: ignore[arg-type]


if __name__ == "__main__":  # pragma: no cover
    print(f"campaign description: {len(CAMPAIGN_MUTATIONS)} structure mutations")
    print(f"tuning description: {len(TUNING_MUTATIONS)} structure mutations")
    print(f"description files through the CLI: {len(CLI_DESCRIPTIONS) + len(TUNE_DESCRIPTIONS)}")
    print(f"update() samples refused: {len(BAD_SAMPLES)} x 3 controllers")
    sys.exit(0)
