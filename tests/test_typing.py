"""The public API is fully annotated (the package ships py.typed): every public function and
every public method of a public class names the type of each parameter and of its result.

mypy (run by CI) checks that the annotations are consistent; this test checks that they are
there, which mypy's per-module options cannot express for "the public API only"."""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Iterator

import pytest

# The modules whose __all__ is the public API (what the docs tell users to import).
PUBLIC_MODULES = (
    "fuzzysmc", "fuzzysmc.fuzzy", "fuzzysmc.trajectories", "fuzzysmc.sim", "fuzzysmc.analysis",
    "fuzzysmc.campaign", "fuzzysmc.files", "fuzzysmc.progress", "fuzzysmc.analysis.plots",
    "fuzzysmc.control.laws",
)


def _defined_here(obj: object) -> bool:
    return getattr(obj, "__module__", "").startswith("fuzzysmc")


def _callables() -> Iterator[tuple[str, object]]:
    seen: set[int] = set()
    for mod_name in PUBLIC_MODULES:
        mod = importlib.import_module(mod_name)
        for name in getattr(mod, "__all__", ()):
            obj = getattr(mod, name)
            if id(obj) in seen or not _defined_here(obj):
                continue
            seen.add(id(obj))
            if inspect.isclass(obj):
                for attr, member in vars(obj).items():
                    if attr.startswith("_") and attr not in ("__init__", "__call__"):
                        continue
                    if isinstance(member, (staticmethod, classmethod)):
                        member = member.__func__
                    elif isinstance(member, property):
                        member = member.fget
                    if inspect.isfunction(member) and _defined_here(member):
                        yield f"{mod_name}.{name}.{attr}", member
            elif inspect.isfunction(obj):
                yield f"{mod_name}.{name}", obj
            elif hasattr(obj, "py_func"):      # a numba kernel exported on purpose
                continue


CALLABLES = sorted(_callables(), key=lambda item: item[0])


def test_the_walk_finds_the_api():
    names = {n for n, _ in CALLABLES}
    assert len(CALLABLES) > 150
    assert {"fuzzysmc.simulate", "fuzzysmc.Controller.update", "fuzzysmc.run_campaign",
            "fuzzysmc.FuzzySystem.evaluate", "fuzzysmc.trajectories.Circle.rate"} <= names


@pytest.mark.parametrize("name, func", CALLABLES, ids=[n for n, _ in CALLABLES])
def test_fully_annotated(name, func):
    sig = inspect.signature(func)
    missing = [p.name for i, p in enumerate(sig.parameters.values())
               if p.annotation is inspect.Parameter.empty
               and not (i == 0 and p.name in ("self", "cls"))]
    assert not missing, f"{name}: parameters without a type: {missing}"
    assert sig.return_annotation is not inspect.Signature.empty, f"{name}: no return type"
