"""The fixed-step simulator: one compiled loop (controller, mixer, RK4 plant) per flight.

Every controller sample ``t_k = k Ts`` the loop reads the precomputed reference row, calls the
controller kernel, mixes the command into rotor speeds and applied inputs, records row ``k``, then
integrates the plant over ``[t_k, t_k + Ts)`` with ``substeps`` classical RK4 steps, holding the
applied inputs and the residual rotor speed (zero-order hold) and the sampled noise, and checks for
divergence. The loop releases the GIL, so :func:`simulate_many` runs flights in parallel threads.
"""

from __future__ import annotations

import hashlib
import math
import os
from collections.abc import Callable, Iterable
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit

from ..control.base import Controller
from ..control.laws import CHANNELS, N_SIGNALS, SIGNAL_NAMES, controller_update
from ..errors import ConfigError
from ..mixer import mix
from ..model import (
    STATE_NAMES,
    derivatives_from_coefficients,
    ground_projection,
    model_coefficients,
)
from ..params import QuadrotorParams
from .result import Result
from .scenario import DIST_RECORD, SHAPE_WINDOW, Scenario

# Status codes of the compiled loop.
STATUS_OK = 0
STATUS_NONFINITE_STATE = 1
STATUS_RATE = 2
STATUS_SPEED = 3
STATUS_NONFINITE_INPUT = 4

# Steps and pulses are evaluated this fraction of a sub-step inside it, so that an edge on a
# sub-step boundary switches exactly there whatever the rounding of the stage times.
_EDGE_INSET = 1e-6


@njit(cache=True, nogil=True, inline="always")
def _disturbance(table, t, t_edge, noise_row, dist):
    """Disturbance in channel order at stage time ``t`` (windows tested at ``t_edge``)."""
    for c in range(4):
        dist[c] = noise_row[c]
    n = table.shape[0] // DIST_RECORD
    for i in range(n):
        r = i * DIST_RECORD
        start = table[r + 3]
        if t_edge >= start and t_edge < table[r + 4]:
            c = int(table[r + 1])
            if table[r] == SHAPE_WINDOW:
                dist[c] += table[r + 2]
            else:
                dist[c] += table[r + 2] * math.sin(table[r + 5] * (t - start) + table[r + 6])


@njit(cache=True, nogil=True)
def _simulate_kernel(p, kind, cfg, fis1_i, fis1_f, fis2_i, fis2_f, state, x0, ts, substeps,
                     refs, table, noise, max_rate, max_speed,
                     out_t, out_x, out_ucmd, out_u, out_w, out_sig):
    """Run one flight; returns (status, rows recorded, offending state index, its value)."""
    n = out_t.shape[0]
    coef = model_coefficients(p)  # eq. (6) a_i, b_i once per flight
    x = x0.copy()
    xt = np.empty(12)
    k1 = np.empty(12)
    k2 = np.empty(12)
    k3 = np.empty(12)
    k4 = np.empty(12)
    u_cmd = np.zeros(4)
    u = np.zeros(4)
    w = np.zeros(4)
    dist = np.zeros(4)
    sig = np.full((4, N_SIGNALS), np.nan)
    ref = np.zeros((3, 4))
    noise_row = np.zeros(4)
    h = ts / substeps
    half = 0.5 * h
    inset = _EDGE_INSET * h
    has_table = table.shape[0] > 0
    for k in range(n):
        t = k * ts
        out_t[k] = t
        for i in range(12):
            out_x[k, i] = x[i]
        for a in range(3):
            for c in range(4):
                ref[a, c] = refs[a, k, c]
        controller_update(kind, cfg, fis1_i, fis1_f, fis2_i, fis2_f, state, t, x, ref, u_cmd,
                          sig)
        omega_r = mix(p, u_cmd, w, u)
        finite = True
        for i in range(4):
            out_ucmd[k, i] = u_cmd[i]
            out_u[k, i] = u[i]
            out_w[k, i] = w[i]
            for j in range(N_SIGNALS):
                out_sig[i, j, k] = sig[i, j]
            if not (math.isfinite(u_cmd[i]) and math.isfinite(u[i])):
                finite = False
        if not finite:
            return STATUS_NONFINITE_INPUT, k + 1, -1, np.nan
        if k == n - 1:
            break
        for c in range(4):
            noise_row[c] = noise[k, c]
        for j in range(substeps):
            ta = t + j * h
            # Zero-order hold of u and omega_r; disturbances at the RK4 stage times.
            if has_table:
                _disturbance(table, ta, ta + inset, noise_row, dist)
            else:
                for c in range(4):
                    dist[c] = noise_row[c]
            derivatives_from_coefficients(coef, x, u, omega_r, dist, k1)
            for i in range(12):
                xt[i] = x[i] + half * k1[i]
            if has_table:
                _disturbance(table, ta + half, ta + half, noise_row, dist)
            derivatives_from_coefficients(coef, xt, u, omega_r, dist, k2)
            for i in range(12):
                xt[i] = x[i] + half * k2[i]
            derivatives_from_coefficients(coef, xt, u, omega_r, dist, k3)
            for i in range(12):
                xt[i] = x[i] + h * k3[i]
            if has_table:
                _disturbance(table, ta + h, ta + h - inset, noise_row, dist)
            derivatives_from_coefficients(coef, xt, u, omega_r, dist, k4)
            for i in range(12):
                x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            ground_projection(p, x)
        # Divergence check on the new state x(t_{k+1}); rows 0..k stay recorded.
        for i in range(12):
            if not math.isfinite(x[i]):
                return STATUS_NONFINITE_STATE, k + 1, i, x[i]
        for i in (1, 3, 5):
            if abs(x[i]) > max_rate:
                return STATUS_RATE, k + 1, i, x[i]
        for i in (7, 9, 11):
            if abs(x[i]) > max_speed:
                return STATUS_SPEED, k + 1, i, x[i]
    return STATUS_OK, n, -1, 0.0


def _stamp_with_sources(dispatcher: Any, *modules: str) -> None:
    """Make numba's on-disk cache of *dispatcher* depend on the sources it compiles in.

    numba validates a cached function against its own file only, yet the cached machine code
    contains every jitted function it calls (plant, mixer, controller laws, fuzzy inference);
    an edit there would silently run stale code. Adding a hash of those source files to the
    cache stamp makes such an edit trigger one recompilation. numba internals: if they change,
    this degrades to numba's own behaviour.
    """
    root = Path(__file__).resolve().parents[1]
    digest = hashlib.sha256()
    for name in modules:
        target = root / name
        for f in sorted(target.rglob("*.py")) if target.is_dir() else [target]:
            digest.update(f.name.encode())
            digest.update(f.read_bytes())
    try:
        cache_file = dispatcher._cache._cache_file
        cache_file._source_stamp = (cache_file._source_stamp, digest.hexdigest())
    except AttributeError:  # pragma: no cover - other numba versions
        pass


_stamp_with_sources(_simulate_kernel, "params.py", "model.py", "mixer.py", "control", "fuzzy",
                    "sim")


def _status_message(status: int, rows: int, index: int, value: float, sc: Scenario) -> str:
    t_bad = rows * sc.Ts  # the sample whose state failed the check
    if status == STATUS_OK:
        return "ok"
    if status == STATUS_NONFINITE_STATE:
        return f"diverged: non-finite state {STATE_NAMES[index]} = {value} at t = {t_bad:.6g} s"
    if status == STATUS_RATE:
        return (f"diverged: |{STATE_NAMES[index]}| = {abs(value):.6g} rad/s > max_rate = "
                f"{sc.max_rate:g} rad/s at t = {t_bad:.6g} s")
    if status == STATUS_SPEED:
        return (f"diverged: |{STATE_NAMES[index]}| = {abs(value):.6g} m/s > max_speed = "
                f"{sc.max_speed:g} m/s at t = {t_bad:.6g} s")
    return f"diverged: non-finite control input at t = {(rows - 1) * sc.Ts:.6g} s"


@dataclass(frozen=True)
class Case:
    """One flight for :func:`simulate_many`: vehicle, controller, scenario and an optional label.

    ``scenario = None`` means :meth:`Scenario.paper`.
    """

    params: QuadrotorParams
    controller: Controller
    scenario: Scenario | None = None
    label: str | None = None


def _check_inputs(params: Any, controller: Any, scenario: Any) -> Scenario:
    if not isinstance(params, QuadrotorParams):
        raise ConfigError(f"params = {params!r}: expected a fuzzysmc.QuadrotorParams")
    if not isinstance(controller, Controller):
        raise ConfigError(f"controller = {controller!r}: expected a fuzzysmc controller "
                          "(fs.SMC, fs.ISMC, fs.AFGSISMC, fs.OpenLoop, ...)")
    if scenario is None:
        return Scenario.paper()
    if not isinstance(scenario, Scenario):
        raise ConfigError(f"scenario = {scenario!r}: expected a fuzzysmc.Scenario")
    return scenario


def simulate(params: QuadrotorParams, controller: Controller, scenario: Scenario | None = None,
             *, label: str | None = None) -> Result:
    """Fly one scenario with one controller.

    Parameters
    ----------
    params : QuadrotorParams
        The vehicle (the plant). Controllers carry their own nominal parameters.
    controller : Controller
        Any fuzzysmc controller; it runs with fresh (zero) memory, its standalone state is not
        touched.
    scenario : Scenario, optional
        The flight; default :meth:`Scenario.paper`.
    label : str, optional
        Name of the run (default: the controller's name).

    Returns
    -------
    Result
        Samples ``t_k = k Ts`` for k = 0..N-1 (fewer if the run diverged; see ``status``).

    Examples
    --------
    >>> import fuzzysmc as fs
    >>> p = fs.QuadrotorParams()
    >>> sc = fs.Scenario(duration=1.0, x0=[0] * 10 + [1.0, 0])
    >>> r = fs.simulate(p, fs.OpenLoop.hover(p), sc)
    >>> r.status, len(r.t), float(r.output("z")[-1])
    ('ok', 1001, 1.0)
    """
    sc = _check_inputs(params, controller, scenario)
    kc = controller.kernel()
    t = sc.times()
    n = len(t)
    refs = sc.reference_rows(t)  # (3, N, 4): value, rate, acceleration rows
    table = sc.disturbance_table()
    noise = sc.noise_samples()
    # One block for all outputs: a single large allocation gets transparent huge pages, which
    # saves ~1.5 ms of page faults per 20 s flight against six separate arrays.
    block = np.empty(n * (1 + 12 + 4 + 4 + 4 + 4 * N_SIGNALS))
    sizes = (1, 12, 4, 4, 4)
    offsets = np.cumsum((0,) + sizes) * n
    out_t = block[offsets[0]:offsets[1]]
    out_x, out_ucmd, out_u, out_w = (block[offsets[i]:offsets[i + 1]].reshape(n, sizes[i])
                                     for i in range(1, 5))
    out_sig = block[offsets[5]:].reshape(4, N_SIGNALS, n)
    state = np.zeros(kc.state_size)
    status, rows, index, value = _simulate_kernel(
        params.to_array(), kc.kind, kc.cfg, kc.fis1_i, kc.fis1_f, kc.fis2_i, kc.fis2_f, state,
        np.array(sc.x0, dtype=np.float64), sc.Ts, sc.substeps, refs, table, noise,
        sc.max_rate, sc.max_speed, out_t, out_x, out_ucmd, out_u, out_w, out_sig)
    from .. import __version__

    # Views, not copies: copying would cost more than the flight itself.
    signals = {c: {name: out_sig[i, j, :rows] for j, name in enumerate(SIGNAL_NAMES)}
               for i, c in enumerate(CHANNELS)}
    config = {"params": params.to_dict(), "controller": controller.to_dict(),
              "scenario": sc.to_dict(), "fuzzysmc_version": __version__}
    return Result(t=out_t[:rows], x=out_x[:rows], ref=refs[0, :rows], ref_rate=refs[1, :rows],
                  ref_accel=refs[2, :rows], u_cmd=out_ucmd[:rows], u=out_u[:rows],
                  rotor_speeds=out_w[:rows], signals=signals,
                  status=_status_message(status, rows, index, value, sc),
                  label=label if label is not None else controller.name, config=config)


def _as_case(item: Any, i: int) -> Case:
    if isinstance(item, Case):
        return item
    if isinstance(item, tuple) and len(item) in (3, 4):
        return Case(*item)
    raise ConfigError(f"cases[{i}] = {item!r}: expected a fuzzysmc.Case or a tuple "
                      "(params, controller, scenario[, label])")


def simulate_many(cases: Iterable[tuple[QuadrotorParams, Controller, Scenario]] | Iterable[Case],
                  *, workers: int | None = None,
                  progress: Callable[[int, int], None] | None = None) -> list[Result]:
    """Fly many cases in parallel threads (the compiled loop releases the GIL).

    Parameters
    ----------
    cases : iterable of Case or (params, controller, scenario[, label]) tuples
        The flights.
    workers : int, optional
        Number of threads (default: all cores, ``os.cpu_count()``).
    progress : callable, optional
        Called as ``progress(done, total)`` after each finished flight (in the caller's thread).

    Returns
    -------
    list of Result
        In the order of ``cases``, identical bit for bit to calling :func:`simulate` on each.
    """
    items = [_as_case(c, i) for i, c in enumerate(cases)]
    for i, c in enumerate(items):
        try:
            _check_inputs(c.params, c.controller, c.scenario)
        except ConfigError as exc:
            raise ConfigError(f"cases[{i}]: {exc}") from None
    if workers is None:
        workers = os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigError(f"workers = {workers!r}: must be an integer >= 1")
    total = len(items)
    results: list[Result | None] = [None] * total
    if total == 0:
        return []
    if workers == 1 or total == 1:
        for i, c in enumerate(items):
            results[i] = simulate(c.params, c.controller, c.scenario, label=c.label)
            if progress is not None:
                progress(i + 1, total)
        return results  # type: ignore[return-value]
    with ThreadPoolExecutor(max_workers=min(workers, total)) as pool:
        futures = {pool.submit(simulate, c.params, c.controller, c.scenario, label=c.label): i
                   for i, c in enumerate(items)}
        done = 0
        for fut in as_completed(futures):
            results[futures[fut]] = fut.result()
            done += 1
            if progress is not None:
                progress(done, total)
    return results  # type: ignore[return-value]
