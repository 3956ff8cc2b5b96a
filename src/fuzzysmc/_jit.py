"""Keep numba's on-disk caches honest.

numba validates a cached function against the modification time and size of its *own* source
file only, yet the cached machine code contains every jitted function it calls (plant, mixer,
controller laws, fuzzy inference live in different files). An edit to a callee would then
silently run stale code. :func:`stamp_package_kernels` adds a hash of all of fuzzysmc's sources
to the cache stamp of every cached kernel, so any source change triggers one recompilation and
an unchanged installation keeps its cache. It relies on numba internals; if they change, it
degrades to numba's own behaviour.
"""

from __future__ import annotations

import hashlib
import sys
from functools import lru_cache
from pathlib import Path

from numba.core.registry import CPUDispatcher

_ROOT = Path(__file__).resolve().parent


@lru_cache(maxsize=1)
def package_digest() -> str:
    """SHA-256 of every ``.py`` file of the installed fuzzysmc package (names and contents)."""
    digest = hashlib.sha256()
    for f in sorted(_ROOT.rglob("*.py")):
        digest.update(str(f.relative_to(_ROOT)).encode())
        digest.update(f.read_bytes())
    return digest.hexdigest()


def stamp(dispatcher: CPUDispatcher) -> None:
    """Make the cache of one jitted function depend on :func:`package_digest`."""
    cache = getattr(dispatcher, "_cache", None)
    cache_file = getattr(cache, "_cache_file", None)
    source_stamp = getattr(cache_file, "_source_stamp", None)
    if source_stamp is None or getattr(dispatcher, "_fuzzysmc_stamped", False):
        return
    cache_file._source_stamp = (source_stamp, package_digest())
    dispatcher._fuzzysmc_stamped = True


def stamp_package_kernels() -> None:
    """Stamp every cached kernel in the fuzzysmc modules imported so far."""
    for name, module in list(sys.modules.items()):
        if module is None or not (name == "fuzzysmc" or name.startswith("fuzzysmc.")):
            continue
        for value in list(vars(module).values()):
            if isinstance(value, CPUDispatcher):
                stamp(value)
