"""The flight loops of user controllers: a compiled law called inside the loop, or a Python
object called once per sample.

Both fly the samples of the built-in loop (:mod:`fuzzysmc.sim.kernel`): each sample starts with
:func:`~fuzzysmc.sim.kernel._sample_start` (what the controller sees), calls the user's
controller and ends with :func:`~fuzzysmc.sim.kernel._sample_finish` (allocation, rotors,
record, RK4, divergence), both cached kernels. So a user's controller meets the same plant,
sensors, disturbances and recording as a built-in, bit for bit.

- :func:`compiled_loop` is compiled for each law (numba specialises it on the law's type); it
  cannot be cached, since its cache could not see an edit to the law, so it compiles once per
  process and law, in about a second.
- :func:`python_loop` is one cached kernel for every Python controller: each sample it enters
  numba's object mode to call :func:`_python_sample`, which looks the controller up by its slot
  in :data:`_SLOTS` (numba cannot hand a Python object into compiled code).

A controller that raises mid-flight stops the flight: the loop records how many samples it ran
(``progress``), the driver keeps those rows and reports the error as the flight's status.
"""

from __future__ import annotations

import itertools
import threading
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numba import njit, objmode

from ..channels import N_SIGNALS, N_STATES
from .kernel import STATUS_OK, _initial_state, _sample_finish, _sample_start

#: Status of a flight stopped by its controller (an exception or a bad command).
STATUS_CONTROLLER = 5


@njit(nogil=True)  # not cached: specialised on the user's law (module docstring)
def compiled_loop(plant, flight, rec, meas, alloc, law, params, memory, progress):
    """Fly one flight with the compiled ``law``; returns (status, samples, index, value) as
    :func:`fuzzysmc.sim.kernel._simulate_kernel` does; ``progress[0]`` is the sample being
    flown (the samples completed if the law raises)."""
    ts = flight.ts
    n = flight.refs.shape[1]
    s, psi_cont = _initial_state(plant, flight)
    xa = np.empty(N_STATES)
    u_cmd = np.zeros(4)
    sig = np.full((4, N_SIGNALS), np.nan)
    ref = np.zeros((3, 4))
    for k in range(n):
        progress[0] = k
        x, psi_cont = _sample_start(plant, flight, k, s, psi_cont, xa, ref)
        law(k * ts, xa, ref, params, memory, u_cmd, sig)
        status, index, value, s = _sample_finish(plant, flight, rec, meas, alloc, k, s, x, xa,
                                                 u_cmd, sig, ref)
        if status != STATUS_OK:
            return status, k + 1, index, value
    progress[0] = n
    return STATUS_OK, n, -1, 0.0


@dataclass
class _Slot:
    controller: Any                 # a PythonController
    error: BaseException | None = None


_SLOTS: dict[int, _Slot] = {}
_SLOT_IDS = itertools.count(1)
_SLOTS_LOCK = threading.Lock()


def _python_sample(slot: int, t: float, x: np.ndarray, ref: np.ndarray,
                   u_cmd: np.ndarray) -> int:
    """One sample of the Python controller in ``slot`` (object mode): 0, or 1 when it raised or
    gave no four finite numbers (the error kept in the slot)."""
    entry = _SLOTS[slot]
    try:
        u = entry.controller.sample(t, x.copy(), ref.copy())
        if not np.isfinite(u).all():
            raise ValueError(f"update() returned a non-finite command u = {u.tolist()}")
        u_cmd[:] = u
        return 0
    except Exception as exc:  # the user's code: any failure stops the flight, data kept
        entry.error = exc
        return 1


@njit(cache=True)  # holds the GIL: it calls Python every sample
def python_loop(plant, flight, rec, meas, alloc, slot, progress):
    """Fly one flight with the Python controller in ``slot``; returns as :func:`compiled_loop`
    (status :data:`STATUS_CONTROLLER` when the controller failed)."""
    ts = flight.ts
    n = flight.refs.shape[1]
    s, psi_cont = _initial_state(plant, flight)
    xa = np.empty(N_STATES)
    u_cmd = np.zeros(4)
    sig = np.full((4, N_SIGNALS), np.nan)
    ref = np.zeros((3, 4))
    for k in range(n):
        progress[0] = k
        x, psi_cont = _sample_start(plant, flight, k, s, psi_cont, xa, ref)
        with objmode(failed="int64"):
            failed = _python_sample(slot, k * ts, xa, ref, u_cmd)
        if failed != 0:
            return STATUS_CONTROLLER, k, -1, np.nan
        status, index, value, s = _sample_finish(plant, flight, rec, meas, alloc, k, s, x, xa,
                                                 u_cmd, sig, ref)
        if status != STATUS_OK:
            return status, k + 1, index, value
    progress[0] = n
    return STATUS_OK, n, -1, 0.0


@dataclass
class LoopOutcome:
    """What a user loop returned, and the controller's error if it stopped the flight."""

    status: int
    samples: int
    index: int
    value: float
    error: str | None = field(default=None)


def fly_compiled(plant: Any, flight: Any, rec: Any, meas: Any, alloc: Any,
                 controller: Any) -> LoopOutcome:
    """Fly a :class:`fuzzysmc.CompiledController`."""
    progress = np.zeros(1, dtype=np.int64)
    try:
        status, samples, index, value = compiled_loop(
            plant, flight, rec, meas, alloc, controller.law, controller.param_array(),
            controller.new_memory(), progress)
    except Exception as exc:  # raised inside the user's law: keep the samples before it
        k = int(progress[0])
        return LoopOutcome(STATUS_CONTROLLER, k, -1, float("nan"), _describe(exc))
    return LoopOutcome(int(status), int(samples), int(index), float(value))


def fly_python(plant: Any, flight: Any, rec: Any, meas: Any, alloc: Any,
               controller: Any) -> LoopOutcome:
    """Fly a :class:`fuzzysmc.PythonController` (reset first, as every flight starts)."""
    controller.reset()
    with _SLOTS_LOCK:
        slot = next(_SLOT_IDS)
        _SLOTS[slot] = _Slot(controller)
    progress = np.zeros(1, dtype=np.int64)
    try:
        status, samples, index, value = python_loop(plant, flight, rec, meas, alloc, slot,
                                                    progress)
        error = _SLOTS[slot].error
    finally:
        with _SLOTS_LOCK:
            del _SLOTS[slot]
    return LoopOutcome(int(status), int(samples), int(index), float(value),
                       _describe(error) if error is not None else None)


def _describe(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0][:300]}" if text else type(exc).__name__
