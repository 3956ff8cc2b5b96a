"""The optimisers, driven generation by generation (ask/tell): CMA-ES (the ``cma`` package, the
default) and scipy's differential evolution.

Both search the unit cube ``[0, 1]^d`` of a :class:`~fuzzysmc.tuning.space.SearchSpace` and see
the objective only through ``evaluate(points) -> values``, called once per generation with the
whole population: the caller flies a generation as one campaign (population x training cases
flights, on all cores or a Dask cluster). ``evaluate`` ends the search by raising
:class:`BudgetExhausted` once the budget of evaluations is spent (the last generation may be
cut short so that exactly the budget is spent).

Determinism and resuming. Both optimisers are deterministic functions of their seed and of the
values ``evaluate`` returns: CMA-ES draws from numpy's legacy global generator, which is
swapped in and out around every ``ask``/``tell`` (:class:`_IsolatedRandom`, seeded from the
seed), so nothing else in the process can disturb it and it disturbs nothing; differential
evolution gets a seeded generator and a seeded Latin hypercube start. A run that was stopped
is therefore continued by starting the optimiser again from scratch with an
:class:`Evaluator` that *replays* the stored evaluations: the optimiser asks for the same
points in the same order (checked bit for bit), gets the stored values without any flight, and
continues from where the stored history ends exactly as the uninterrupted run did.

Restarts: an optimiser that stops by its own criteria before the budget is spent (CMA-ES
``es.stop()``, e.g. a flat objective; differential evolution when every member of its
population has the same value) is started again from the best point so far with a seed derived
from ``(seed, restart)``, so the budget is always spent in full.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import ConfigError

__all__ = ["OPTIMISERS", "BudgetExhausted", "Evaluation", "Evaluator", "default_population",
           "run_optimiser"]

OPTIMISERS = ("cma", "de")
Evaluate = Callable[[list[np.ndarray]], list[float]]


class BudgetExhausted(Exception):  # noqa: N818 - a signal, not an error
    """Raised by ``evaluate`` when the budget of evaluations is spent."""


def default_population(optimiser: str, dimension: int) -> int:
    """CMA-ES's default population, ``4 + floor(3 ln d)``, for both optimisers (at least 5 for
    differential evolution, which needs 5 members)."""
    lam = 4 + int(math.floor(3.0 * math.log(max(dimension, 1))))
    return max(lam, 5) if optimiser == "de" else lam


def _seed(seed: int, restart: int) -> int:
    return int(np.random.SeedSequence([int(seed), int(restart)]).generate_state(1)[0])


class _IsolatedRandom:
    """numpy's legacy global generator, private to one optimiser: ``with rng:`` swaps its state
    in, and back out afterwards (``cma`` draws from ``np.random`` directly)."""

    def __init__(self, seed: int) -> None:
        self.state: Any = np.random.RandomState(seed).get_state()
        self._outer: Any = None

    def __enter__(self) -> _IsolatedRandom:
        self._outer = np.random.get_state()
        np.random.set_state(self.state)
        return self

    def __exit__(self, *exc: object) -> None:
        self.state = np.random.get_state()
        np.random.set_state(self._outer)


def _cma_module() -> Any:
    try:
        import cma
    except ImportError:
        raise ConfigError("optimiser = 'cma' needs the cma package, which is not installed: "
                          "pip install 'fuzzysmc[tune]' (or optimiser = 'de', scipy's "
                          "differential evolution)") from None
    return cma


def _run_cma(evaluate: Evaluate, x0: np.ndarray, seed: int, population: int,
             sigma0: float) -> None:
    cma = _cma_module()
    start, best_f, restart = np.array(x0, dtype=float), math.inf, 0
    while True:
        rng = _IsolatedRandom(_seed(seed, restart))
        opts = {"bounds": [0.0, 1.0], "seed": math.nan, "popsize": int(population),
                "verbose": -9, "verb_log": 0, "verb_disp": 0, "maxiter": math.inf,
                "maxfevals": math.inf}
        if start.size == 1:
            # cma cannot rescale one coordinate (DiagonalDecoding.set_i fails for N = 1) when
            # it keeps the step within a third of the bounds: no such limit in one dimension.
            opts["maxstd_boundrange"] = math.inf
        with warnings.catch_warnings(), rng:
            warnings.simplefilter("ignore")
            es = cma.CMAEvolutionStrategy(list(start), float(sigma0), opts)
        while True:
            with warnings.catch_warnings(), rng:
                warnings.simplefilter("ignore")
                if es.stop():
                    break
                asked = es.ask()
            points = [np.clip(np.asarray(x, dtype=float), 0.0, 1.0) for x in asked]
            values = evaluate(points)
            for p, f in zip(points, values, strict=True):
                if f < best_f:
                    best_f, start = f, p.copy()
            with warnings.catch_warnings(), rng:
                warnings.simplefilter("ignore")
                es.tell(asked, [float(f) for f in values])
        restart += 1


class _Carried(Exception):  # noqa: N818
    """An error of ``evaluate`` carried through scipy, which rewraps ValueError and TypeError."""

    def __init__(self, error: BaseException) -> None:
        super().__init__(str(error))
        self.error = error


def _run_de(evaluate: Evaluate, x0: np.ndarray, seed: int, population: int) -> None:
    from scipy.optimize import differential_evolution
    from scipy.stats import qmc

    d = int(x0.size)
    start, best_f, restart = np.array(x0, dtype=float), math.inf, 0

    def func(x: np.ndarray) -> np.ndarray:
        nonlocal best_f, start
        x = np.atleast_2d(x)
        points = [np.array(x[:, j], dtype=float) for j in range(x.shape[1])]
        try:
            values = evaluate(points)
        except (ValueError, TypeError) as exc:  # scipy would turn these into a RuntimeError
            raise _Carried(exc) from exc
        for p, f in zip(points, values, strict=True):
            if f < best_f:
                best_f, start = f, p.copy()
        return np.asarray(values, dtype=float)

    while True:
        s = _seed(seed, restart)
        try:
            lhs = qmc.LatinHypercube(d, rng=s)
        except TypeError:  # scipy < 1.15 names it seed
            lhs = qmc.LatinHypercube(d, seed=s)
        init = lhs.random(int(population))
        init[0] = start
        kwargs: dict[str, Any] = dict(init=init, vectorized=True, updating="deferred",
                                      polish=False, tol=0.0, atol=0.0, maxiter=10**9)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                try:
                    differential_evolution(func, [(0.0, 1.0)] * d,
                                           rng=np.random.default_rng(s), **kwargs)
                except TypeError as exc:  # scipy < 1.15: seed instead of rng
                    if "rng" not in str(exc):
                        raise
                    differential_evolution(func, [(0.0, 1.0)] * d,
                                           seed=np.random.default_rng(s), **kwargs)
            except _Carried as carried:
                raise carried.error from None
        restart += 1


def run_optimiser(name: str, evaluate: Evaluate, x0: Sequence[float] | np.ndarray, *,
                  seed: int, population: int, sigma0: float = 0.2) -> None:
    """Run optimiser ``name`` (:data:`OPTIMISERS`) from ``x0`` until ``evaluate`` raises
    :class:`BudgetExhausted` (which ends this call normally).

    Parameters
    ----------
    name : {"cma", "de"}
    evaluate : callable
        ``evaluate(points) -> values``: one generation (a list of points of ``[0, 1]^d``) at a
        time; raises BudgetExhausted when the budget is spent.
    x0 : array
        Starting point in ``[0, 1]^d`` (CMA-ES's mean; the first member of differential
        evolution's population).
    seed : int
        Seed: same seed and same values, same points.
    population : int
        Points per generation.
    sigma0 : float
        CMA-ES's initial step size, in units of the unit cube.

    Examples
    --------
    >>> import numpy as np
    >>> ev = Evaluator(60, [], lambda pts, gen: [float(np.sum((p - 0.3) ** 2)) for p in pts])
    >>> run_optimiser("cma", ev, [0.5, 0.5], seed=1, population=6)
    >>> len(ev.values), min(ev.values) < 1e-3
    (60, True)
    """
    x0 = np.asarray(x0, dtype=float)
    if name not in OPTIMISERS:
        raise ConfigError(f"optimiser = {name!r}: must be one of {', '.join(OPTIMISERS)}")
    try:
        if name == "cma":
            _run_cma(evaluate, x0, seed, population, sigma0)
        else:
            _run_de(evaluate, x0, seed, population)
    except BudgetExhausted:
        return


# ================================================================================ evaluations
@dataclass
class Evaluation:
    """One evaluated candidate configuration.

    Attributes
    ----------
    evaluation : int
        Its number (0: the controller's starting configuration, before the optimiser).
    generation, candidate : int
        Generation (0 for evaluation 0) and position in it.
    point : numpy.ndarray or None
        Its unit-cube point (None for evaluation 0, which is the configuration as given).
    values : dict
        Parameter values by name.
    objective : float
        The aggregated objective on the training flights.
    terms : dict
        Mean of each weighted term over the flights that did not fail.
    failures, flights : int
        Failed flights (scored the penalty) and flights.
    status : str
        ``"ok"``, or ``"invalid: <reason>"`` for a configuration that cannot be built (every
        flight scores the penalty, none is flown).
    """

    evaluation: int
    generation: int
    candidate: int
    point: np.ndarray | None
    values: dict[str, float]
    objective: float
    terms: dict[str, float] = field(default_factory=dict)
    failures: int = 0
    flights: int = 0
    status: str = "ok"

    def to_dict(self) -> dict[str, Any]:
        return {"evaluation": self.evaluation, "generation": self.generation,
                "candidate": self.candidate,
                "point": None if self.point is None else [float(x).hex() for x in self.point],
                "values": {k: float(v).hex() for k, v in self.values.items()},
                "objective": float(self.objective).hex(),
                "terms": {k: float(v).hex() for k, v in self.terms.items()},
                "failures": self.failures, "flights": self.flights, "status": self.status}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Evaluation:
        point = None if d["point"] is None else np.array([float.fromhex(x) for x in d["point"]])
        return cls(int(d["evaluation"]), int(d["generation"]), int(d["candidate"]), point,
                   {k: float.fromhex(v) for k, v in d["values"].items()},
                   float.fromhex(d["objective"]),
                   {k: float.fromhex(v) for k, v in d["terms"].items()},
                   int(d["failures"]), int(d["flights"]), str(d["status"]))


class Evaluator:
    """The ``evaluate`` callable handed to an optimiser: replays stored evaluations, spends the
    budget, flies the new generations.

    Parameters
    ----------
    budget : int
        Evaluations the optimiser may make (points asked for beyond it are not evaluated).
    stored : list of Evaluation
        The optimiser's evaluations of an earlier, stopped run (generation 1 onwards), in order;
        they are replayed: the optimiser must ask for exactly these points again.
    evaluate_batch : callable
        ``evaluate_batch(points, generation) -> list of Evaluation or float``: flies one new
        generation.
    on_generation : callable, optional
        Called with the list of every evaluation after each new generation (the checkpoint).
    first_generation : int
        Number of the optimiser's first generation.
    """

    def __init__(self, budget: int, stored: Sequence[Any],
                 evaluate_batch: Callable[[list[np.ndarray], int], Sequence[Any]],
                 on_generation: Callable[[list[Any]], None] | None = None,
                 first_generation: int = 1) -> None:
        self.budget = int(budget)
        self.history: list[Any] = list(stored)
        self.cursor = 0
        self.evaluate_batch = evaluate_batch
        self.on_generation = on_generation
        self.generation = int(first_generation)

    @staticmethod
    def _value(item: Any) -> float:
        return float(item.objective) if isinstance(item, Evaluation) else float(item)

    @property
    def values(self) -> list[float]:
        """The objective of every evaluation so far."""
        return [self._value(h) for h in self.history]

    def __call__(self, points: list[np.ndarray]) -> list[float]:
        if len(self.history) >= self.budget and self.cursor >= len(self.history):
            raise BudgetExhausted
        out: list[float] = []
        new: list[np.ndarray] = []
        for p in points:
            if self.cursor < len(self.history):
                stored = self.history[self.cursor]
                if isinstance(stored, Evaluation):
                    if stored.point is None or stored.point.tobytes() != \
                            np.asarray(p, dtype=float).tobytes() \
                            or stored.generation != self.generation:
                        raise ConfigError(
                            f"cannot continue: the optimiser asked for another point than the "
                            f"stored evaluation {stored.evaluation} (generation "
                            f"{stored.generation}); was the run started with other versions "
                            "of cma, scipy or numpy? Continue it with those, or start anew in "
                            "another folder")
                out.append(self._value(stored))
                self.cursor += 1
            else:
                new.append(p)
        if new:
            room = self.budget - len(self.history)
            batch = new[:room]
            done = list(self.evaluate_batch(batch, self.generation)) if batch else []
            self.history.extend(done)
            self.cursor = len(self.history)
            out.extend(self._value(d) for d in done)
            if self.on_generation is not None and done:
                self.on_generation(self.history)
            if len(batch) < len(new):
                raise BudgetExhausted
        self.generation += 1
        if len(self.history) >= self.budget and self.cursor >= len(self.history):
            raise BudgetExhausted
        return out
