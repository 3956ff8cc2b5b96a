"""The numba cache of every package kernel is tied to the package's sources (fuzzysmc/_jit.py):
this test fails as soon as a numba release moves the private attributes the patch relies on."""

from __future__ import annotations

import importlib

import numba
from numba.core.registry import CPUDispatcher

import fuzzysmc  # noqa: F401  (importing stamps every cached kernel)
from fuzzysmc import _jit

laws = importlib.import_module("fuzzysmc.control.laws")
loop_metrics = importlib.import_module("fuzzysmc.sim.loop_metrics")
simulate = importlib.import_module("fuzzysmc.sim.simulate")  # the module, not the function


def _cached_kernels():
    import sys

    for name, module in list(sys.modules.items()):
        if module is None or not name.startswith("fuzzysmc"):
            continue
        for value in vars(module).values():
            cache_file = getattr(getattr(value, "_cache", None), "_cache_file", None)
            if isinstance(value, CPUDispatcher) and cache_file is not None:
                yield f"{name}.{value.__name__}", value


def test_every_cached_kernel_carries_the_package_digest():
    digest = _jit.package_digest()
    kernels = dict(_cached_kernels())
    assert len(kernels) > 20
    for kernel in (simulate._simulate_kernel, laws.controller_update, loop_metrics.finish):
        stamp = kernel._cache._cache_file._source_stamp
        assert isinstance(stamp, tuple) and stamp[-1] == digest, kernel
    unstamped = [n for n, k in kernels.items()
                 if not (isinstance(k._cache._cache_file._source_stamp, tuple)
                         and k._cache._cache_file._source_stamp[-1] == digest)]
    assert unstamped == []


def test_the_digest_changes_with_any_source(tmp_path, monkeypatch):
    before = _jit.package_digest()
    fake = tmp_path / "fuzzysmc"
    fake.mkdir()
    (fake / "a.py").write_text("x = 1\n")
    monkeypatch.setattr(_jit, "_ROOT", fake)
    _jit.package_digest.cache_clear()
    one = _jit.package_digest()
    (fake / "a.py").write_text("x = 2\n")
    _jit.package_digest.cache_clear()
    two = _jit.package_digest()
    monkeypatch.undo()
    _jit.package_digest.cache_clear()
    assert one != two and _jit.package_digest() == before


def test_numba_is_in_the_supported_range():
    # pyproject.toml pins numba to the versions whose cache internals _jit.py was checked on.
    major, minor = (int(v) for v in numba.__version__.split(".")[:2])
    assert (0, 58) <= (major, minor) < (0, 70)
