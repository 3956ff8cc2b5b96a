"""The fixed-step simulator: one compiled loop (controller, mixer, RK4 plant) per flight.

Every controller sample ``t_k = k Ts`` the loop reads the precomputed reference row, calls the
controller kernel, mixes the command into rotor speeds and applied inputs, records row ``k``, then
integrates the plant over ``[t_k, t_k + Ts)`` with ``substeps`` classical RK4 steps, holding the
applied inputs and the residual rotor speed (zero-order hold) and the sampled noise, and checks for
divergence. The loop releases the GIL, so :func:`simulate_many` runs flights in parallel threads.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterable
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit

from ..channels import CHANNELS, N_SIGNALS, N_STATES, SIGNAL_NAMES, STATE_NAMES
from ..control.base import Controller
from ..control.laws import controller_update
from ..errors import ConfigError
from ..mixer import mix_rotors, mixer_coefficients
from ..model import ground_projection, model_coefficients, rates
from ..params import QuadrotorParams
from .disturbances import disturbance_at
from .result import Result
from .scenario import Scenario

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
def _axpy(x, a, k):
    """The 12-tuple ``x + a k`` (RK4 stage states)."""
    return (x[0] + a * k[0], x[1] + a * k[1], x[2] + a * k[2], x[3] + a * k[3],
            x[4] + a * k[4], x[5] + a * k[5], x[6] + a * k[6], x[7] + a * k[7],
            x[8] + a * k[8], x[9] + a * k[9], x[10] + a * k[10], x[11] + a * k[11])


@njit(cache=True, nogil=True, inline="always")
def _rk4_combine(x, h6, k1, k2, k3, k4):
    """The classical RK4 update ``x + h/6 (k1 + 2 k2 + 2 k3 + k4)`` on 12-tuples."""
    return (x[0] + h6 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
            x[1] + h6 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
            x[2] + h6 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]),
            x[3] + h6 * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3]),
            x[4] + h6 * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4]),
            x[5] + h6 * (k1[5] + 2.0 * k2[5] + 2.0 * k3[5] + k4[5]),
            x[6] + h6 * (k1[6] + 2.0 * k2[6] + 2.0 * k3[6] + k4[6]),
            x[7] + h6 * (k1[7] + 2.0 * k2[7] + 2.0 * k3[7] + k4[7]),
            x[8] + h6 * (k1[8] + 2.0 * k2[8] + 2.0 * k3[8] + k4[8]),
            x[9] + h6 * (k1[9] + 2.0 * k2[9] + 2.0 * k3[9] + k4[9]),
            x[10] + h6 * (k1[10] + 2.0 * k2[10] + 2.0 * k3[10] + k4[10]),
            x[11] + h6 * (k1[11] + 2.0 * k2[11] + 2.0 * k3[11] + k4[11]))


@njit(cache=True, nogil=True)
def _simulate_kernel(coef, mc, ctrl, ctrl_state, x0, ts, substeps, refs, table, noise, max_rate,
                     max_speed, decimation, out_t, out_x, out_ucmd, out_u, out_w, out_sig):
    """Run one flight of ``refs.shape[1]`` samples, recording every ``decimation``-th sample;
    returns (status, samples run, offending state index, its value).

    ``coef`` and ``mc`` are the plant's :class:`fuzzysmc.model.ModelCoefficients` and
    :class:`fuzzysmc.mixer.MixerCoefficients`, ``ctrl`` and ``ctrl_state`` the controller's
    :class:`fuzzysmc.control.laws.ControllerKernel` and fresh
    :class:`fuzzysmc.control.laws.ControllerState`. The plant state and the RK4 stages live in
    tuples, not arrays: numba reference-counts arrays passed into the inlined helpers, which
    doubled the cost of a step.
    """
    n = refs.shape[1]
    x = (x0[0], x0[1], x0[2], x0[3], x0[4], x0[5], x0[6], x0[7], x0[8], x0[9], x0[10], x0[11])
    xa = np.empty(N_STATES)  # the measured state handed to the controller
    u_cmd = np.zeros(4)
    sig = np.full((4, N_SIGNALS), np.nan)
    ref = np.zeros((3, 4))
    h = ts / substeps
    half = 0.5 * h
    h6 = h / 6.0
    inset = _EDGE_INSET * h
    for k in range(n):
        t = k * ts
        row = k // decimation
        record = k % decimation == 0
        for i in range(N_STATES):
            xa[i] = x[i]
        for a in range(3):
            for c in range(4):
                ref[a, c] = refs[a, k, c]
        controller_update(ctrl, ctrl_state, t, xa, ref, u_cmd, sig)
        w1, w2, w3, w4, u1, u2, u3, u4, omega_r = mix_rotors(mc, u_cmd[0], u_cmd[1],
                                                             u_cmd[2], u_cmd[3])
        if record:
            out_t[row] = t
            for i in range(12):
                out_x[row, i] = x[i]
            out_u[row, 0] = u1
            out_u[row, 1] = u2
            out_u[row, 2] = u3
            out_u[row, 3] = u4
            out_w[row, 0] = w1
            out_w[row, 1] = w2
            out_w[row, 2] = w3
            out_w[row, 3] = w4
            for i in range(4):
                out_ucmd[row, i] = u_cmd[i]
                for j in range(N_SIGNALS):
                    out_sig[i, j, row] = sig[i, j]
        finite = (math.isfinite(u1) and math.isfinite(u2) and math.isfinite(u3)
                  and math.isfinite(u4) and math.isfinite(u_cmd[0]) and math.isfinite(u_cmd[1])
                  and math.isfinite(u_cmd[2]) and math.isfinite(u_cmd[3]))
        if not finite:
            return STATUS_NONFINITE_INPUT, k + 1, -1, np.nan
        if k == n - 1:
            break
        # Noise held over the sample; u and omega_r held (zero-order hold).
        kn = k if noise.shape[0] > 1 else 0  # a single zero row when there is no noise
        n0 = noise[kn, 0]
        n1 = noise[kn, 1]
        n2 = noise[kn, 2]
        n3 = noise[kn, 3]
        for j in range(substeps):
            ta = t + j * h
            # Disturbances at the RK4 stage times (windows tested just inside the sub-step).
            d0, d1, d2, d3 = disturbance_at(table, ta, ta + inset, n0, n1, n2, n3)
            k1 = rates(coef, x, u1, u2, u3, u4, omega_r, d0, d1, d2, d3)
            d0, d1, d2, d3 = disturbance_at(table, ta + half, ta + half, n0, n1, n2, n3)
            k2 = rates(coef, _axpy(x, half, k1), u1, u2, u3, u4, omega_r, d0, d1, d2, d3)
            k3 = rates(coef, _axpy(x, half, k2), u1, u2, u3, u4, omega_r, d0, d1, d2, d3)
            d0, d1, d2, d3 = disturbance_at(table, ta + h, ta + h - inset, n0, n1, n2, n3)
            k4 = rates(coef, _axpy(x, h, k3), u1, u2, u3, u4, omega_r, d0, d1, d2, d3)
            x = ground_projection(coef, _rk4_combine(x, h6, k1, k2, k3, k4))
        # Divergence check on the new state x(t_{k+1}); rows 0..k stay recorded.
        for i in range(N_STATES):
            if not math.isfinite(x[i]):
                return STATUS_NONFINITE_STATE, k + 1, i, x[i]
        for i in (1, 3, 5):
            if abs(x[i]) > max_rate:
                return STATUS_RATE, k + 1, i, x[i]
        for i in (7, 9, 11):
            if abs(x[i]) > max_speed:
                return STATUS_SPEED, k + 1, i, x[i]
    return STATUS_OK, n, -1, 0.0


def _status_message(status: int, samples: int, index: int, value: float, sc: Scenario) -> str:
    t_bad = samples * sc.Ts  # the sample whose state failed the check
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
    return f"diverged: non-finite control input at t = {(samples - 1) * sc.Ts:.6g} s"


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


def _check_decimation(decimation: Any) -> int:
    if isinstance(decimation, bool) or not isinstance(decimation, (int, np.integer)) \
            or decimation < 1:
        raise ConfigError(f"decimation = {decimation!r}: must be an integer >= 1 (record every "
                          "decimation-th controller sample)")
    return int(decimation)


def simulate(params: QuadrotorParams, controller: Controller, scenario: Scenario | None = None,
             *, label: str | None = None, decimation: int = 1) -> Result:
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
    decimation : int, optional
        Record every ``decimation``-th controller sample (Simulink's "Decimation"): rows
        ``t = j decimation Ts``. The flight itself (controller, plant, divergence checks) runs
        at every sample and is the same whatever the decimation; only the record is thinner,
        for batch runs that would not fit in memory at full rate (~8 MB per 20 s flight).
        Default 1: every sample.

    Returns
    -------
    Result
        Samples ``t_k = k Ts`` for k = 0, d, 2d, ... < N with d = ``decimation`` (only those up
        to the divergence if the run diverged; see ``status``).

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
    decimation = _check_decimation(decimation)
    kernel = controller.kernel()
    t = sc.times()
    refs = sc.reference_rows(t)  # (3, N, 4): value, rate, acceleration rows
    n = (len(t) - 1) // decimation + 1  # rows recorded
    table = sc.disturbance_table()
    has_noise = any(d.kind == "noise" for d in sc.disturbances)
    noise = sc.noise_samples() if has_noise else np.zeros((1, 4))
    # One block for all outputs, from np.zeros (calloc): fresh memory without numpy's huge-page
    # advice, whose page compaction made a kept-alive 20 s result cost ~15 ms more here
    # (np.empty); see docs/performance.md.
    block = np.zeros(n * (1 + 12 + 4 + 4 + 4 + 4 * N_SIGNALS))
    sizes = (1, 12, 4, 4, 4)
    offsets = np.cumsum((0,) + sizes) * n
    out_t = block[offsets[0]:offsets[1]]
    out_x, out_ucmd, out_u, out_w = (block[offsets[i]:offsets[i + 1]].reshape(n, sizes[i])
                                     for i in range(1, 5))
    out_sig = block[offsets[5]:].reshape(4, N_SIGNALS, n)
    status, samples, index, value = _simulate_kernel(
        model_coefficients(params), mixer_coefficients(params), kernel, controller.new_state(),
        np.array(sc.x0, dtype=np.float64), sc.Ts, sc.substeps, refs, table, noise,
        sc.max_rate, sc.max_speed, decimation, out_t, out_x, out_ucmd, out_u, out_w, out_sig)
    rows = (samples - 1) // decimation + 1
    if decimation > 1:
        refs = np.ascontiguousarray(refs[:, ::decimation])  # do not keep the full table alive
    from .._version import __version__

    # Views, not copies: copying would cost more than the flight itself.
    signals = {c: {name: out_sig[i, j, :rows] for j, name in enumerate(SIGNAL_NAMES)}
               for i, c in enumerate(CHANNELS)}
    config = {"params": params.to_dict(), "controller": controller.to_dict(),
              "scenario": sc.to_dict(), "decimation": decimation,
              "fuzzysmc_version": __version__}
    return Result(t=out_t[:rows], x=out_x[:rows], ref=refs[0, :rows], ref_rate=refs[1, :rows],
                  ref_accel=refs[2, :rows], u_cmd=out_ucmd[:rows], u=out_u[:rows],
                  rotor_speeds=out_w[:rows], signals=signals,
                  status=_status_message(status, samples, index, value, sc),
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
                  progress: Callable[[int, int], None] | None = None,
                  decimation: int = 1) -> list[Result]:
    """Fly many cases in parallel threads (the compiled loop releases the GIL).

    Parameters
    ----------
    cases : iterable of Case or (params, controller, scenario[, label]) tuples
        The flights.
    workers : int, optional
        Number of threads (default: all cores, ``os.cpu_count()``).
    progress : callable, optional
        Called as ``progress(done, total)`` after each finished flight (in the caller's thread).
    decimation : int, optional
        Record every ``decimation``-th sample of every flight (see :func:`simulate`); for large
        batches, where full-rate records (~8 MB per 20 s flight) would not fit in memory.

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
    decimation = _check_decimation(decimation)
    total = len(items)
    results: list[Result | None] = [None] * total
    if total == 0:
        return []
    if workers == 1 or total == 1:
        for i, c in enumerate(items):
            results[i] = simulate(c.params, c.controller, c.scenario, label=c.label,
                                  decimation=decimation)
            if progress is not None:
                progress(i + 1, total)
        return results  # type: ignore[return-value]
    with ThreadPoolExecutor(max_workers=min(workers, total)) as pool:
        futures = {pool.submit(simulate, c.params, c.controller, c.scenario, label=c.label,
                               decimation=decimation): i for i, c in enumerate(items)}
        done = 0
        for fut in as_completed(futures):
            results[futures[fut]] = fut.result()
            done += 1
            if progress is not None:
                progress(done, total)
    return results  # type: ignore[return-value]
