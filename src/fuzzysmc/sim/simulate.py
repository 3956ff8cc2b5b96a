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
from typing import Any, NamedTuple

import numpy as np
from numba import njit

from ..channels import (
    CHANNELS,
    N_SIGNALS,
    N_STATES,
    OUTPUT_INDEX,
    REFERENCE_COLUMN,
    SIGNAL_NAMES,
    STATE_NAMES,
)
from ..control.base import Controller
from ..control.laws import KIND_POSITION, controller_update
from ..errors import ConfigError
from ..mixer import MixerCoefficients, mix_rotors, mixer_coefficients
from ..model import ModelCoefficients, ground_projection, model_coefficients, rates
from ..params import QuadrotorParams
from .disturbances import disturbance_at
from .loop_metrics import (
    CHANNEL_WINDOWS,
    WINDOWS,
    accumulate,
    count_saturation,
    new_accumulators,
)
from .result import Result
from .scenario import REFERENCE_CHANNELS, Scenario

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


class Plant(NamedTuple):
    """The simulated vehicle as the compiled loop reads it."""

    model: ModelCoefficients    # eq. (6) coefficients, ground contact as configured
    mixer: MixerCoefficients    # eq. (5) and the rotor limits and allocation


class Flight(NamedTuple):
    """One flight's arrays and options (from a :class:`fuzzysmc.Scenario`)."""

    x0: np.ndarray              # (12,) initial state, paper order
    ts: float                   # controller sample period, s
    substeps: int               # RK4 steps per sample
    refs: np.ndarray            # (3, N, 4) reference rows (value, rate, acceleration), or
                                # (5, N, 4) trajectory rows (derivatives 0..4 of x, y, z, yaw)
    disturbances: np.ndarray    # DISTURBANCE records
    noise: np.ndarray           # (N, 4) held noise per sample in channel order, or (1, 4) zeros
    max_rate: float             # divergence bounds, rad/s and m/s
    max_speed: float


class Recording(NamedTuple):
    """Where the loop writes the time series (zero-length arrays when it only measures)."""

    enabled: bool
    decimation: int             # record samples k = 0, d, 2d, ...
    t: np.ndarray               # (rows,)
    x: np.ndarray               # (rows, 12)
    u_cmd: np.ndarray           # (rows, 4)
    u: np.ndarray               # (rows, 4)
    w: np.ndarray               # (rows, 4)
    signals: np.ndarray         # (4, N_SIGNALS, rows)
    ref: np.ndarray             # (3, rows, 4) references a position controller's outer loop
                                # computed for the inner law, or (3, 0, 4) when not recorded


class Measurement(NamedTuple):
    """The loop's metric accumulators (:mod:`fuzzysmc.sim.loop_metrics`)."""

    enabled: bool
    windows: np.ndarray         # one WINDOWS record
    channels: np.ndarray        # four CHANNEL_WINDOWS records
    accumulators: np.ndarray    # four ACCUMULATOR records
    flight: np.ndarray          # one FLIGHT_ACCUMULATOR record


@njit(cache=True, nogil=True)
def _simulate_kernel(plant, ctrl, ctrl_state, flight, rec, meas):
    """Run one flight of ``flight.refs.shape[1]`` samples; returns (status, samples run,
    offending state index, its value).

    ``plant`` is a :class:`Plant`, ``ctrl`` and ``ctrl_state`` the controller's
    :class:`fuzzysmc.control.laws.ControllerKernel` and fresh
    :class:`fuzzysmc.control.laws.ControllerState`, ``flight`` a :class:`Flight`; the time
    series go to ``rec`` (:class:`Recording`) and the metrics to ``meas``
    (:class:`Measurement`) when they are enabled. The plant state and the RK4 stages live in
    tuples, not arrays: numba reference-counts arrays passed into the inlined helpers, which
    doubled the cost of a step.
    """
    coef = plant.model
    mc = plant.mixer
    ts = flight.ts
    refs = flight.refs
    table = flight.disturbances
    noise = flight.noise
    x0 = flight.x0
    n = refs.shape[1]
    x = (x0[0], x0[1], x0[2], x0[3], x0[4], x0[5], x0[6], x0[7], x0[8], x0[9], x0[10], x0[11])
    xa = np.empty(N_STATES)  # the measured state handed to the controller
    u_cmd = np.zeros(4)
    sig = np.full((4, N_SIGNALS), np.nan)
    ref = np.zeros((refs.shape[0], 4))
    h = ts / flight.substeps
    half = 0.5 * h
    h6 = h / 6.0
    inset = _EDGE_INSET * h
    decimation = rec.decimation
    for k in range(n):
        t = k * ts
        for i in range(N_STATES):
            xa[i] = x[i]
        for a in range(refs.shape[0]):
            for c in range(4):
                ref[a, c] = refs[a, k, c]
        controller_update(ctrl, ctrl_state, t, xa, ref, u_cmd, sig)
        # What the attitude and altitude laws tracked: the references, or those the outer loop
        # of a position controller computed from the trajectory sample.
        inner = ctrl_state.reference if ctrl.kind == KIND_POSITION else ref
        w1, w2, w3, w4, u1, u2, u3, u4, omega_r = mix_rotors(mc, u_cmd[0], u_cmd[1],
                                                             u_cmd[2], u_cmd[3])
        if rec.enabled and k % decimation == 0:
            row = k // decimation
            rec.t[row] = t
            for i in range(N_STATES):
                rec.x[row, i] = x[i]
            rec.u[row, 0] = u1
            rec.u[row, 1] = u2
            rec.u[row, 2] = u3
            rec.u[row, 3] = u4
            rec.w[row, 0] = w1
            rec.w[row, 1] = w2
            rec.w[row, 2] = w3
            rec.w[row, 3] = w4
            for i in range(4):
                rec.u_cmd[row, i] = u_cmd[i]
                for j in range(N_SIGNALS):
                    rec.signals[i, j, row] = sig[i, j]
            if rec.ref.shape[1] > 0:
                for a in range(3):
                    for c in range(4):
                        rec.ref[a, row, c] = inner[a, c]
        if meas.enabled:
            win = meas.windows[0]
            applied = (u1, u2, u3, u4)
            for c in range(4):
                accumulate(win, meas.channels, meas.accumulators, c, k, t, x[OUTPUT_INDEX[c]],
                           inner[0, REFERENCE_COLUMN[c]], applied[c])
            count_saturation(win, meas.flight, w1, w2, w3, w4)
            meas.flight[0].samples = k + 1
            meas.flight[0].t_last = t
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
        for j in range(flight.substeps):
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
            if abs(x[i]) > flight.max_rate:
                return STATUS_RATE, k + 1, i, x[i]
        for i in (7, 9, 11):
            if abs(x[i]) > flight.max_speed:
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
        scenario = Scenario.paper()
    if not isinstance(scenario, Scenario):
        raise ConfigError(f"scenario = {scenario!r}: expected a fuzzysmc.Scenario")
    z0, dz0 = scenario.x0[10], scenario.x0[11]
    if params.ground and (z0 < 0.0 or (z0 == 0.0 and dz0 < 0.0)):
        # The ground projection would silently move the start onto the ground.
        raise ConfigError(f"Scenario.x0 = (..., z = {z0!r}, dz = {dz0!r}): "
                          + ("below" if z0 < 0.0 else "moving into") + " the ground at z = 0 "
                          "while QuadrotorParams.ground is on (start at z >= 0, or set "
                          "ground = false)")
    controller.check_scenario(scenario)
    return scenario


def _check_decimation(decimation: Any, samples: int | None = None) -> int:
    if isinstance(decimation, bool) or not isinstance(decimation, (int, np.integer)) \
            or decimation < 1:
        raise ConfigError(f"decimation = {decimation!r}: must be an integer >= 1 (record every "
                          "decimation-th controller sample)")
    if samples is not None and decimation > max(samples - 1, 1):
        raise ConfigError(f"decimation = {decimation!r}: must be <= {max(samples - 1, 1)}, the "
                          "number of samples after t = 0 (a larger one records t = 0 only)")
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
    decimation = _check_decimation(decimation, sc.n_samples)
    flight = _flight(sc)
    refs = flight.refs
    n = (refs.shape[1] - 1) // decimation + 1  # rows recorded
    # One block for all outputs, from np.zeros (calloc): fresh memory without numpy's huge-page
    # advice, whose page compaction made a kept-alive 20 s result cost ~15 ms more here
    # (np.empty); see docs/performance.md.
    block = np.zeros(n * (1 + N_STATES + 4 + 4 + 4 + 4 * N_SIGNALS))
    sizes = (1, N_STATES, 4, 4, 4)
    offsets = np.cumsum((0,) + sizes) * n
    out_t = block[offsets[0]:offsets[1]]
    out_x, out_ucmd, out_u, out_w = (block[offsets[i]:offsets[i + 1]].reshape(n, sizes[i])
                                     for i in range(1, 5))
    out_sig = block[offsets[5]:].reshape(4, N_SIGNALS, n)
    # A position flight records the attitude and altitude references its outer loop computed.
    out_ref = np.zeros((3, n if sc.trajectory is not None else 0, 4))
    rec = Recording(True, decimation, out_t, out_x, out_ucmd, out_u, out_w, out_sig, out_ref)
    status, samples, index, value = _simulate_kernel(
        _plant(params), controller.kernel(), controller.new_state(), flight, rec,
        _NO_MEASUREMENT)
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
    if sc.trajectory is not None:
        inner_refs, position_ref = out_ref, np.ascontiguousarray(refs[0, :rows, :3])
    else:
        inner_refs, position_ref = refs, None
    return Result(t=out_t[:rows], x=out_x[:rows], ref=inner_refs[0, :rows],
                  ref_rate=inner_refs[1, :rows], ref_accel=inner_refs[2, :rows],
                  u_cmd=out_ucmd[:rows], u=out_u[:rows], rotor_speeds=out_w[:rows],
                  signals=signals, position_ref=position_ref,
                  status=_status_message(status, samples, index, value, sc),
                  label=label if label is not None else controller.name, config=config)


def _plant(params: QuadrotorParams) -> Plant:
    return Plant(model_coefficients(params), mixer_coefficients(params))


def _flight(sc: Scenario) -> Flight:
    t = sc.times()
    refs = sc.reference_rows(t)  # (3, N, 4): value, rate, acceleration rows
    if not np.isfinite(refs).all():
        row, k, j = (int(v) for v in np.argwhere(~np.isfinite(refs))[0])
        what = ("value", "first derivative", "second derivative")[row]
        raise ConfigError(f"Scenario.references.{REFERENCE_CHANNELS[j]}: its {what} is "
                          f"{refs[row, k, j]!r} at t = {t[k]!r} s (it must stay finite)")
    has_noise = any(d.kind == "noise" for d in sc.disturbances)
    return Flight(x0=np.array(sc.x0, dtype=np.float64), ts=float(sc.Ts),
                  substeps=int(sc.substeps), refs=refs,
                  disturbances=sc.disturbance_table(),
                  noise=sc.noise_samples() if has_noise else np.zeros((1, 4)),
                  max_rate=float(sc.max_rate), max_speed=float(sc.max_speed))


def _no_recording() -> Recording:
    z1 = np.zeros(0)
    z2 = np.zeros((0, 4))
    return Recording(False, 1, z1, np.zeros((0, N_STATES)), z2, z2, z2,
                     np.zeros((4, N_SIGNALS, 0)), np.zeros((3, 0, 4)))


def _no_measurement() -> Measurement:
    acc, fl = new_accumulators()
    return Measurement(False, np.zeros(1, dtype=WINDOWS), np.zeros(4, dtype=CHANNEL_WINDOWS),
                       acc, fl)


_NO_MEASUREMENT = _no_measurement()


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
