"""Generated bad inputs for every field of every configuration type, through the API and
through ``fuzzysmc simulate`` TOML files (tests/bad_inputs.py says how they are made and what
each class must give)."""

from __future__ import annotations

import dataclasses

import pytest

import bad_inputs as bi
import fuzzysmc as fs
from fuzzysmc.sim import scenario as scenario_module

_TARGETS = bi.api_targets()
_API = bi.api_cases()
_CLI = bi.cli_cases()


@pytest.mark.parametrize("target,mutation", _API, ids=[f"{t}:{m.id}" for t, m in _API])
def test_api(target, mutation):
    doc, build, _ = _TARGETS[target]
    bi.check_api(doc, build, mutation)


@pytest.fixture(scope="module")
def flight_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("toml")


@pytest.mark.parametrize("mutation", _CLI, ids=[m.id for m in _CLI])
def test_simulate_toml(flight_dir, mutation):
    bi.check_cli(flight_dir, bi.flight_document(), mutation)


def _keys(doc):
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield k
            yield from _keys(v)
    elif isinstance(doc, list):
        for v in doc:
            yield from _keys(v)


def _dataclasses_in(cls, seen=None):
    """cls and every dataclass its fields hold (by annotation or default)."""
    seen = seen if seen is not None else set()
    if cls in seen or not dataclasses.is_dataclass(cls):
        return seen
    seen.add(cls)
    for f in dataclasses.fields(cls):
        default = f.default_factory() if f.default_factory is not dataclasses.MISSING else \
            f.default
        if dataclasses.is_dataclass(default):
            _dataclasses_in(type(default), seen)
    return seen


def test_every_field_is_in_a_mutated_document():
    """A field added to any configuration dataclass is mutated automatically -- as long as the
    documents hold it. A field missing here is one the examples in tests/bad_inputs.py must set
    (e.g. an optional field that to_dict() leaves out when it is None)."""
    keys = set()
    for doc, _, _ in _TARGETS.values():
        keys |= set(_keys(doc))
    keys |= set(_keys(bi.flight_document()))
    classes = set()
    for root in (fs.QuadrotorParams, fs.ControllerConfig, fs.Scenario, fs.Disturbance):
        classes |= _dataclasses_in(root)
    classes |= {c for c in vars(scenario_module).values()
                if isinstance(c, type) and issubclass(c, scenario_module.Reference)
                and dataclasses.is_dataclass(c)}
    missing = sorted(f"{c.__name__}.{f.name}" for c in classes for f in dataclasses.fields(c)
                     if f.name not in keys)
    assert missing == []


def test_the_suite_tries_every_class_on_every_target():
    kinds = {(t, m.kind) for t, m in _API}
    for target in _TARGETS:
        for kind in ("wrong type", "missing", "unknown"):
            assert (target, kind) in kinds, (target, kind)
    for target in ("QuadrotorParams", "ControllerConfig", "Scenario"):
        for kind in ("NaN", "inf", "out of range"):
            assert (target, kind) in kinds, (target, kind)
    assert {m.kind for m in _CLI} == set(bi.MUST_REJECT) | {"inf", "out of range", "missing"}
