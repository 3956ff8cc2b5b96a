"""Your own controller: a compiled law (:class:`CompiledController`) or any Python object with
``reset()`` and ``update(t, x, ref)`` (:class:`PythonController`), flown wherever a built-in
flies.

The protocol (the same for both, and for the standalone ``update`` of every controller)
-------------------------------------------------------------------------------------------
t : float
    Sample time, s; samples come every ``Ts`` in increasing time, starting at 0 after
    ``reset()``.
x : float64[12]
    Measured state in the paper's order (phi, dphi, theta, dtheta, psi, dpsi, x, dx, y, dy, z,
    dz): Euler angles (Z-Y-X, eq. 1) in rad and their *Euler-angle rates* in rad/s (not body
    rates), earth-frame position in m (z up) and velocity in m/s.
ref : float64[3, 4]
    References; row 0 the values (phi_d, theta_d, psi_d, z_d) in rad and m, rows 1 and 2 their
    first and second time derivatives.
u : float64[4]
    Commanded inputs: u1 total thrust in N, u2, u3, u4 roll, pitch and yaw torques in N m. The
    simulator allocates them to the rotors (eq. 5, with the priority desaturation of
    docs/simulation.md) as it does for the built-ins.

A compiled law is ``law(t, x, ref, params, memory, u_out, signals_out)``, a numba-jitted
function that writes ``u_out`` and returns nothing: ``params`` (float64[P]) are its parameters
in declaration order, ``memory`` (float64[M]) its state (zeros after ``reset()``; integrals,
previous samples), ``signals_out`` (float64[4, 5]) optional internal signals per channel (rows
z, phi, theta, psi; columns s, ds, lambda, beta, K; NaN unless written).
"""

from __future__ import annotations

import importlib
import math
import sys
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from ..channels import N_SIGNALS
from ..errors import ConfigError
from ..validation import update_inputs
from .base import Controller
from .laws import ControllerKernel, empty_kernel

__all__ = ["CompiledController", "PythonController", "KIND_COMPILED", "KIND_PYTHON"]

#: Controller kinds of user controllers (the built-ins' kinds are in control/laws.py).
KIND_COMPILED = 10
KIND_PYTHON = 11

#: Written beyond the output arrays in the trial call: a law that overwrites it writes out of
#: bounds.
_SENTINEL = -1.2345678901234567e300


def _trial_state() -> tuple[np.ndarray, np.ndarray]:
    """A state and reference for the trial call: hover at 1 m, reference 1 m."""
    x = np.zeros(12)
    x[10] = 1.0
    ref = np.zeros((3, 4))
    ref[0, 3] = 1.0
    return x, ref


def _finite_u(name: str, u: Any, where: str) -> np.ndarray:
    """``u`` as float64[4] or ConfigError naming the controller and the problem."""
    try:
        arr = np.asarray(u, dtype=np.float64)
    except (TypeError, ValueError):
        raise ConfigError(f"controller {name!r}: {where} returned {u!r}, not four numbers "
                          "(u1 N, u2..u4 N m)") from None
    if arr.shape != (4,):
        raise ConfigError(f"controller {name!r}: {where} returned shape {arr.shape}, expected "
                          "(4,) = (u1 N, u2..u4 N m)")
    return arr


class CompiledController(Controller):
    """A numba-jitted control law the compiled loop calls without a Python round trip.

    Parameters
    ----------
    law : numba dispatcher
        ``law(t, x, ref, params, memory, u_out, signals_out)`` decorated with ``@numba.njit``
        (module docstring: the arrays, their units).
    params : mapping of str to float, optional
        Its parameters by name, in the order the law reads them from ``params``.
    memory : int
        Size of its memory array (floats), zeroed at ``reset()`` and at the start of a flight.
    name : str, optional
        Label of its runs (default: the law's name).
    tunable : sequence, optional
        The parameters ``fuzzysmc tune`` may search: :class:`fuzzysmc.Tunable` or
        ``(name, low, high[, "log"])``.
    doc : str, optional
        One line for listings.

    Notes
    -----
    The law is tried once when the controller is made (hover at 1 m): a law of the wrong
    signature, one that raises, returns a value, writes past its outputs or gives a
    non-finite command is refused there with a :class:`fuzzysmc.ConfigError`. The loop that
    calls it is compiled for each law in each process (about a second, the rest of the
    simulator coming from numba's cache); numba cannot cache it, because the cached code would
    not see edits to the law.

    Examples
    --------
    >>> import numpy as np, fuzzysmc as fs
    >>> from numba import njit
    >>> @njit
    ... def hover(t, x, ref, params, memory, u_out, signals_out):
    ...     u_out[0] = params[0] * 9.81 - params[1] * x[11]   # m g - kd dz
    ...     u_out[1] = u_out[2] = u_out[3] = 0.0
    >>> ctrl = fs.CompiledController(hover, params={"m": 1.1, "kd": 2.0})
    >>> round(float(ctrl.update(0.0, np.zeros(12), (0, 0, 0, 1.0))[0]), 6)   # N
    10.791
    """

    kind = KIND_COMPILED

    def __init__(self, law: Any, params: Mapping[str, float] | None = None, memory: int = 0,
                 *, name: str | None = None, tunable: Sequence[Any] = (), doc: str = "",
                 _reference: str | None = None) -> None:
        super().__init__()
        if not (hasattr(law, "py_func") and hasattr(law, "compile")):
            raise ConfigError(f"CompiledController.law = {law!r}: must be a numba-jitted "
                              "function (@numba.njit); a Python object with reset() and "
                              "update() flies as it is")
        if isinstance(memory, bool) or not isinstance(memory, (int, np.integer)) or memory < 0:
            raise ConfigError(f"CompiledController.memory = {memory!r}: must be an integer "
                              ">= 0 (floats of state)")
        values: dict[str, float] = {}
        for key, v in dict(params or {}).items():
            if not isinstance(key, str) or not key.isidentifier():
                raise ConfigError(f"CompiledController.params: name {key!r} must be an "
                                  "identifier")
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) \
                    or not math.isfinite(float(v)):
                raise ConfigError(f"CompiledController.params.{key} = {v!r}: must be a finite "
                                  "number")
            values[key] = float(v)
        from .registry import Tunable

        self.law = law
        self.params = values
        self.memory = int(memory)
        self.name = name or law.py_func.__name__
        self.doc = doc
        self.tunable = tuple(Tunable.coerce(t, f"{self.name}.tunable") for t in tunable)
        for t in self.tunable:
            key = t.target.removeprefix("config.")
            if key not in values:
                raise ConfigError(f"CompiledController.tunable: {t.target} is not one of its "
                                  f"params ({', '.join(values) or 'none'})")
        self._reference = _reference
        self.type_name: str | None = None
        self._param_array = np.array(list(values.values()), dtype=np.float64)
        self._memory = np.zeros(self.memory)
        self._trial()

    # --- what the loop runs -----------------------------------------------------------------
    def _trial(self) -> None:
        """Call the law once on a copy of everything (class docstring, Notes)."""
        x, ref = _trial_state()
        u_buf = np.full(8, _SENTINEL)
        sig_buf = np.full((5, N_SIGNALS), _SENTINEL)
        sig_buf[:4] = np.nan
        mem_buf = np.full(self.memory + 4, _SENTINEL)
        mem_buf[:self.memory] = 0.0
        u = u_buf[:4]
        u[:] = 0.0
        try:
            out = self.law(0.0, x, ref, self._param_array.copy(), mem_buf[:self.memory], u,
                           sig_buf[:4])
        except Exception as exc:
            first = str(exc).strip().splitlines()
            text = first[0] if first else ""
            if isinstance(exc, TypeError) or type(exc).__name__ in ("TypingError",
                                                                     "UnsupportedError"):
                raise ConfigError(f"controller {self.name!r}: the law cannot be compiled for "
                                  "law(t, x, ref, params, memory, u_out, signals_out) with "
                                  f"float64 arrays: {text[:300]}") from None
            raise ConfigError(f"controller {self.name!r}: the law raised "
                              f"{type(exc).__name__}: {text[:300]} on a trial sample (hover "
                              "at 1 m)") from None
        if out is not None:
            raise ConfigError(f"controller {self.name!r}: the law returned {out!r}; it must "
                              "write u_out and return nothing")
        if (u_buf[4:] != _SENTINEL).any() or (sig_buf[4] != _SENTINEL).any() \
                or (mem_buf[self.memory:] != _SENTINEL).any():
            raise ConfigError(f"controller {self.name!r}: the law writes past u_out[3], "
                              "signals_out[3] or memory (u_out has 4 entries, memory "
                              f"{self.memory})")
        if not np.isfinite(u).all():
            raise ConfigError(f"controller {self.name!r}: the law gives a non-finite command "
                              f"u = {u.tolist()} on a trial sample (hover at 1 m)")

    def kernel(self) -> ControllerKernel:
        return empty_kernel(self.kind)

    def param_array(self) -> np.ndarray:
        """Its parameters as the float64 array the law reads."""
        return self._param_array.copy()

    def new_memory(self) -> np.ndarray:
        """Fresh (zero) memory for one flight."""
        return np.zeros(self.memory)

    # --- standalone API ---------------------------------------------------------------------
    def reset(self) -> None:
        self._memory = np.zeros(self.memory)
        self._signals[:] = np.nan
        self._last_update = None  # time may start again

    def update(self, t: float, x: npt.ArrayLike, ref: npt.ArrayLike) -> np.ndarray:
        """One sample of the law (see :meth:`fuzzysmc.Controller.update`: the same checks of
        ``t``, ``x`` and ``ref``)."""
        tt, xs, r = update_inputs(self, t, x, ref)
        u = np.zeros(4)
        self.law(tt, xs, r, self._param_array, self._memory, u, self._signals)
        return u

    # --- description ------------------------------------------------------------------------
    def with_params(self, overrides: Mapping[str, Any]) -> CompiledController:
        """A copy with some parameters changed (names it does not have are refused)."""
        for key in overrides:
            if key not in self.params:
                raise ConfigError(f"{self.type_name or self.name}.config.{key}: unknown "
                                  f"parameter (known: {', '.join(self.params) or 'none'})")
        out = CompiledController(self.law, {**self.params, **overrides}, self.memory,
                                 name=self.name, tunable=self.tunable, doc=self.doc,
                                 _reference=self.reference)
        out.type_name = self.type_name
        return out

    def as_type(self, name: str) -> CompiledController:
        """Itself, labelled as the registered type ``name``."""
        self.type_name = name
        return self

    @property
    def reference(self) -> str | None:
        """``module:attribute`` naming this controller at module level (found in the law's
        module), or None if another process could not import it."""
        if self._reference is not None:
            return self._reference
        # The law's module first (where such an object is usually defined), then any module.
        first = getattr(self.law, "__module__", None)
        names = [first] if first in sys.modules else []
        names += [n for n in list(sys.modules) if n != first]
        for module_name in names:
            module = sys.modules.get(module_name)
            if module is None or module_name == "__main__" or module_name.startswith("_"):
                continue
            for attr, value in list(getattr(module, "__dict__", {}).items()):
                if value is self:
                    self._reference = f"{module_name}:{attr}"
                    return self._reference
        return None

    def to_dict(self) -> dict[str, Any]:
        return {"type": self.type_name or self.reference or f"compiled:{self.name}",
                "name": self.name, "config": dict(self.params)}


class PythonController(Controller):
    """Any object with ``reset()`` and ``update(t, x, ref) -> u`` (the shape of RotorPy's and
    gym-pybullet-drones' controllers), flown by a loop that steps the compiled plant and calls
    ``update`` once per sample (module docstring: the arguments and their units).

    :func:`fuzzysmc.simulate` and the campaigns wrap such an object themselves; wrap it by hand
    to fly it in :func:`fuzzysmc.simulate_many` or to name its type. ``update`` gets a copy of
    the measured state and the (3, 4) references; it returns four finite numbers.

    Parameters
    ----------
    controller : object
        The user's controller.
    type_name : str, optional
        Its type name in files (default: ``module:Class`` when importable).

    Examples
    --------
    >>> import numpy as np, fuzzysmc as fs
    >>> class Hover:
    ...     def reset(self): pass
    ...     def update(self, t, x, ref): return np.array([1.1 * 9.81, 0.0, 0.0, 0.0])
    >>> round(float(fs.PythonController(Hover()).update(0.0, np.zeros(12), (0, 0, 0, 1))[0]), 6)
    10.791
    """

    kind = KIND_PYTHON

    def __init__(self, controller: Any, type_name: str | None = None) -> None:
        super().__init__()
        if isinstance(controller, Controller):
            raise ConfigError(f"PythonController({type(controller).__name__}): already a "
                              "fuzzysmc controller")
        for method in ("reset", "update"):
            if not callable(getattr(controller, method, None)):
                raise ConfigError(f"controller = {controller!r}: has no {method}() (a "
                                  "controller needs reset() and update(t, x, ref) -> u)")
        self.controller = controller
        cls = type(controller)
        self.name = getattr(controller, "name", None) or cls.__name__
        if not isinstance(self.name, str):
            self.name = cls.__name__
        self.type_name = type_name or _class_reference(cls) or f"python:{cls.__qualname__}"
        self.user_parameters: dict[str, Any] | None = None
        self.user_nominal: Any = None  # the nominal QuadrotorParams it was built with, if any

    def kernel(self) -> ControllerKernel:
        return empty_kernel(self.kind)

    def check_scenario(self, scenario: Any) -> None:
        """Refuse a trajectory (as every attitude and altitude law does), then try the first
        sample of ``scenario`` (reset, update, reset): a controller that raises there or gives
        no four finite numbers is refused before the flight, naming the problem."""
        super().check_scenario(scenario)
        x0 = np.array(scenario.x0, dtype=np.float64)
        ref = np.ascontiguousarray(scenario.reference_rows(np.zeros(1))[:3, 0, :])
        try:
            self.controller.reset()
            u = self.sample(0.0, x0, ref)
        except ConfigError:
            raise
        except Exception as exc:
            text = str(exc).strip().splitlines()
            raise ConfigError(f"controller {self.type_name!r}: update() raised "
                              f"{type(exc).__name__}: {text[0][:300] if text else ''} on the "
                              "first sample") from None
        finally:
            try:
                self.controller.reset()
            except Exception:  # reported by the flight's own reset
                pass
        if not np.isfinite(u).all():
            raise ConfigError(f"controller {self.type_name!r}: update() gives a non-finite "
                              f"command u = {u.tolist()} on the first sample")

    def reset(self) -> None:
        self.controller.reset()
        self._signals[:] = np.nan
        self._last_update = None  # time may start again

    def update(self, t: float, x: npt.ArrayLike, ref: npt.ArrayLike) -> np.ndarray:
        """One sample of the wrapped controller (the checks of
        :meth:`fuzzysmc.Controller.update`), its output checked: four finite numbers."""
        tt, xs, r = update_inputs(self, t, x, ref)
        return self.sample(tt, xs.copy(), r)

    def sample(self, t: float, x: np.ndarray, ref: np.ndarray) -> np.ndarray:
        """``update`` on arrays already checked, its output checked (the simulator's call)."""
        u = _finite_u(self.type_name, self.controller.update(t, x, ref), "update()")
        return u

    def parameters(self) -> dict[str, Any]:
        """The parameters it was built with (by the registry), or its own ``parameters``
        mapping, or none."""
        if self.user_parameters is not None:
            return dict(self.user_parameters)
        own = getattr(self.controller, "parameters", None)
        own = own() if callable(own) else own
        return dict(own) if isinstance(own, Mapping) else {}

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"type": self.type_name, "name": self.name,
                               "config": self.parameters()}
        if self.user_nominal is not None:
            out["params"] = self.user_nominal.to_dict()
        return out


def _class_reference(cls: type) -> str | None:
    """``module:qualname`` of an importable class, or None."""
    module, qualname = cls.__module__, cls.__qualname__
    if module == "__main__" or "<locals>" in qualname:
        return None
    try:
        target: Any = importlib.import_module(module)
        for part in qualname.split("."):
            target = getattr(target, part)
    except (ImportError, AttributeError):
        return None
    return f"{module}:{qualname}" if target is cls else None
