"""The controller protocol shared by every controller: a description the kernels can run, and a
standalone ``reset()`` / ``update()`` API that runs the very same compiled kernel."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from ..channels import CHANNELS, N_SIGNALS, SIGNAL_NAMES
from ..errors import ConfigError
from ..validation import update_inputs
from .laws import ControllerKernel, ControllerState, controller_update, new_state


def as_reference(ref: npt.ArrayLike) -> np.ndarray:
    """Accept ``(phi_d, theta_d, psi_d, z_d)`` or a (3, 4) array with the first and second
    derivatives in rows 1 and 2; return the (3, 4) ``float64`` array the kernels take."""
    r = np.asarray(ref, dtype=np.float64)
    if r.shape == (4,):
        out = np.zeros((3, 4))
        out[0] = r
        return out
    if r.shape == (3, 4):
        return np.ascontiguousarray(r)
    raise ConfigError(f"ref has shape {r.shape}: expected (4,) = (phi_d, theta_d, psi_d, z_d) "
                      "or (3, 4) with rows value, first and second derivative")


class Controller:
    """Base class of all controllers.

    Subclasses set :attr:`name` and implement :meth:`kernel` and :meth:`to_dict`. The standalone
    API below is the same for all of them.

    Examples
    --------
    >>> import numpy as np, fuzzysmc as fs
    >>> ctrl = fs.OpenLoop.hover(fs.QuadrotorParams())
    >>> ctrl.reset()
    >>> u = ctrl.update(0.0, np.zeros(12), (0.0, 0.0, 0.0, 1.0))
    >>> round(float(u[0]), 3)   # hover thrust m g, N
    10.791
    """

    name: str = "controller"
    #: The canonical name of its type in the controller registry (fuzzysmc.control.registry):
    #: what files, rows and reports call it.
    type_name: str | None = None

    def __init__(self) -> None:
        self._state: ControllerState | None = None
        self._signals = np.full((4, N_SIGNALS), np.nan)
        self._kernel: ControllerKernel | None = None

    # --- to be provided by subclasses -------------------------------------------------------
    def kernel(self) -> ControllerKernel:
        """The named tuple the compiled loop runs (:mod:`fuzzysmc.control.laws`)."""
        raise NotImplementedError

    def new_state(self) -> ControllerState:
        """Fresh memory for :meth:`kernel` (controllers with fuzzy supervisors size their
        scratch here)."""
        return new_state()

    def to_dict(self) -> dict[str, Any]:
        """The full configuration as plain values (written to the JSON sidecar of a run)."""
        raise NotImplementedError

    def check_scenario(self, scenario: Any) -> None:
        """Raise :class:`ConfigError` if this controller cannot fly ``scenario`` (called by
        :func:`fuzzysmc.simulate`). Attitude and altitude controllers track references, not
        trajectories."""
        if getattr(scenario, "trajectory", None) is not None:
            raise ConfigError(f"{self.name} tracks attitude and altitude references; a scenario "
                              "with a trajectory needs fs.PositionController(params, "
                              "inner=...)")

    def _as_reference(self, ref: Any) -> np.ndarray:
        """The ``ref`` of :meth:`update` as the array the kernel takes."""
        return as_reference(ref)

    # --- standalone API ---------------------------------------------------------------------
    def reset(self) -> None:
        """Forget all memory (integrals, previous samples); call before a new flight."""
        self._kernel = self.kernel()
        self._state = self.new_state()
        self._signals[:] = np.nan

    def update(self, t: float, x: npt.ArrayLike, ref: npt.ArrayLike) -> np.ndarray:
        """Compute the control inputs for one sample.

        Parameters
        ----------
        t : float
            Time, s. Samples must come in increasing time (an earlier one is refused until
            :meth:`reset`). NaN or infinite ``t``, ``x`` or ``ref`` is refused with a
            ConfigError naming the argument, before the controller's memory changes.
        x : array_like, shape (12,)
            State in the paper's order (phi, dphi, theta, dtheta, psi, dpsi, x, dx, y, dy, z,
            dz), rad, rad/s, m, m/s; conventions (docs/simulation.md, "State conventions"):

            ========================  ==================================================
            frames                    earth: x, y horizontal, z up (altitude); body: x
                                      forward, y left, z up (the thrust axis)
            position, velocity        earth frame, m and m/s (x[6], x[8], x[10]; x[7],
                                      x[9], x[11])
            attitude                  Z-Y-X Euler angles: yaw psi about earth z, then
                                      pitch theta, then roll phi; rad
            dphi, dtheta, dpsi        Euler-angle RATES (d/dt of the angles), rad/s, not
                                      the gyro's body rates (p, q, r): convert with
                                      ``fs.state_from_quaternion(..., body_rates)``
            quaternion (helpers)      scalar-last ``(qx, qy, qz, qw)`` by default, as
                                      scipy's Rotation; body to earth
            yaw error                 wrapped to (-pi, pi] (``ControllerConfig.wrap_yaw``)
            ========================  ==================================================
        ref : array_like, shape (4,) or (3, 4)
            ``(phi_d, theta_d, psi_d, z_d)`` in rad and m, optionally with their first and second
            derivatives as rows 1 and 2 (zeros when omitted). A
            :class:`fuzzysmc.PositionController` takes a trajectory sample instead (see its
            documentation).

        Returns
        -------
        numpy.ndarray, shape (4,)
            Commanded inputs: u1 total thrust in N, u2, u3, u4 roll, pitch and yaw torques in N m.
        """
        if self._state is None or self._kernel is None:
            self.reset()
        assert self._kernel is not None and self._state is not None
        tt, xs, r = update_inputs(self, t, x, ref)  # refused before the memory changes
        u = np.zeros(4)
        controller_update(self._kernel, self._state, tt, xs, r, u, self._signals)
        return u

    @property
    def signals(self) -> dict[str, dict[str, float]]:
        """Last sample's internal signals per channel: ``{"z": {"s": ..., "ds": ..., "lambda":
        ..., "beta": ..., "K": ...}, "phi": ..., ...}`` (NaN where not defined)."""
        return {c: {n: float(self._signals[i, j]) for j, n in enumerate(SIGNAL_NAMES)}
                for i, c in enumerate(CHANNELS)}

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.to_dict()!r})"
