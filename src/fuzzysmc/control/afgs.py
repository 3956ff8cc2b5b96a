"""AFGS-ISMC: integral sliding mode control whose gains lambda, beta (FLS1) and K (FLS2) are
scheduled by the paper's fuzzy supervisors at every sample (Section III.B, Fig. 3)."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import ConfigError
from ..fuzzy.paper import ORIENTATIONS, fls1, fls2
from ..params import QuadrotorParams
from . import sliding as sl
from .config import ControllerConfig
from .laws import ControllerState, new_state
from .smc import SlidingModeController


class AFGSISMC(SlidingModeController):
    """Adaptive fuzzy gains-scheduled integral sliding mode controller.

    At every sample and for each channel FLS1 maps the scaled ``(e, de)`` to lambda and beta
    (Tables I, II), and FLS2 maps the scaled ``(|s|, |ds|)`` to K (Table III); each fuzzy output
    on [0, 1] is mapped linearly onto the channel's ``*_range``.

    Parameters
    ----------
    params : QuadrotorParams
        Nominal model of the vehicle.
    orientation : {"text", "paper"}
        Table III as the text describes it (K small near the surface, default) or exactly as
        printed.
    config : ControllerConfig, optional
        Gain ranges and scaling factors.
    switching : {"sgn", "sat"}
        Switching function; the paper's AFGS-ISMC uses sgn.

    Examples
    --------
    >>> import numpy as np, fuzzysmc as fs
    >>> ctrl = fs.AFGSISMC(fs.QuadrotorParams())
    >>> u = ctrl.update(0.0, np.zeros(12), (0.0, 0.0, 0.0, 1.0))
    >>> sorted(ctrl.signals["z"])
    ['K', 'beta', 'ds', 'lambda', 's']
    """

    kind = sl.KIND_AFGS

    def __init__(self, params: QuadrotorParams, orientation: str = "text",
                 config: ControllerConfig | None = None, switching: str = "sgn") -> None:
        if orientation not in ORIENTATIONS:
            raise ConfigError(f"AFGSISMC.orientation = {orientation!r}: must be one of "
                              f"{ORIENTATIONS}")
        super().__init__(params, config, switching)
        self.orientation = orientation
        self.name = f"AFGS-ISMC ({orientation})"
        self._fls1 = fls1().compile()
        self._fls2 = fls2(orientation).compile()

    def _supervisors(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        a, b = self._fls1, self._fls2
        return a.ints, a.floats, b.ints, b.floats

    def new_state(self) -> ControllerState:
        return new_state(self._fls1.work_size, self._fls2.work_size)

    def to_dict(self) -> dict[str, Any]:
        out = super().to_dict()
        out["orientation"] = self.orientation
        del out["fixed_gains"]
        return out
