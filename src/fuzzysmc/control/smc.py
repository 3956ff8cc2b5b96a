"""Classical SMC and integral SMC (ISMC) with sgn or saturation switching, eq. (7)-(21).

All three sliding mode controllers (these two and :class:`fuzzysmc.AFGSISMC`) share
:class:`SlidingModeController`: one configuration (:class:`ControllerConfig`), one compiled law
(:func:`fuzzysmc.control.sliding.sliding_mode_update`).
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..fuzzy.paper import fls1
from ..mixer import mixer_coefficients
from ..model import model_coefficients
from ..params import P_GROUND, QuadrotorParams
from . import sliding as sl
from .base import Controller, KernelController, empty_fis
from .config import SWITCHINGS, ControllerConfig
from .laws import CHANNELS


@lru_cache(maxsize=1)
def _fls1_at_zero() -> tuple[float, float]:
    """FLS1's (lambda, beta) outputs on [0, 1] at zero error and zero error rate."""
    out = fls1().compile().infer([0.0, 0.0])
    return float(out[0]), float(out[1])


class SlidingModeController(Controller):
    """Common part of SMC, ISMC and AFGS-ISMC: the nominal model, the configuration and the
    flat arrays for the compiled law.

    Parameters
    ----------
    params : QuadrotorParams
        The controller's *nominal* model of the vehicle (the simulated plant may differ).
    config : ControllerConfig, optional
        Gains and scaling; defaults fly the paper's scenario.
    switching : {"sgn", "sat"}
        Switching function: sgn (eq. 11) or saturation with each channel's boundary layer.
    """

    kind: int = 0

    def __init__(self, params: QuadrotorParams, config: ControllerConfig | None = None,
                 switching: str = "sgn") -> None:
        super().__init__()
        if not isinstance(params, QuadrotorParams):
            raise ConfigError(f"{type(self).__name__}.params = {params!r}: must be a "
                              "QuadrotorParams")
        if switching not in SWITCHINGS:
            raise ConfigError(f"{type(self).__name__}.switching = {switching!r}: must be one "
                              f"of {SWITCHINGS}")
        config = ControllerConfig() if config is None else config
        if not isinstance(config, ControllerConfig):
            raise ConfigError(f"{type(self).__name__}.config = {config!r}: must be a "
                              "ControllerConfig")
        self.params = params
        self.config = config
        self.switching = switching

    # --- fixed gains (SMC, ISMC) ------------------------------------------------------------
    def gains(self) -> dict[str, dict[str, float]]:
        """The fixed gains per channel: ``{"z": {"lambda": ..., "beta": ..., "K": ...}, ...}``
        (the AFGS-ISMC operating point unless set in the configuration)."""
        lam0, beta0 = _fls1_at_zero()
        out = {}
        for c in CHANNELS:
            ch = self.config.channel(c)
            lam = ch.lambda_ if ch.lambda_ is not None else (
                ch.lambda_range[0] + (ch.lambda_range[1] - ch.lambda_range[0]) * lam0)
            beta = ch.beta if ch.beta is not None else (
                ch.beta_range[0] + (ch.beta_range[1] - ch.beta_range[0]) * beta0)
            k = ch.K if ch.K is not None else 0.5 * (ch.K_range[0] + ch.K_range[1])
            out[c] = {"lambda": lam, "beta": beta, "K": k}
        return out

    # --- kernel arrays ----------------------------------------------------------------------
    def _fuzzy(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int, int]:
        fi, ff = empty_fis()
        return fi, ff, fi, ff, 0, 0

    def kernel(self) -> KernelController:
        f1i, f1f, f2i, f2f, n1, n2 = self._fuzzy()
        cfg = np.zeros(sl.CFG_SIZE)
        c = self.config
        cfg[sl.G_SWITCHING] = 1.0 if self.switching == "sat" else 0.0
        cfg[sl.G_ANTI_WINDUP] = 1.0 if c.anti_windup else 0.0
        cfg[sl.G_INTEGRAL_INIT] = 1.0 if c.integral_init == "no-reaching" else 0.0
        cfg[sl.G_DS_TIME_CONSTANT] = c.ds_time_constant
        cfg[sl.G_COS_FLOOR] = c.cos_floor
        cfg[sl.G_FLS1_ERROR_SIGN] = 1.0 if c.fls1_error == "x - x_d" else -1.0
        cfg[sl.G_WORK1_SIZE] = n1
        cfg[sl.G_WORK2_SIZE] = n2
        cfg[sl.G_SURFACE_INTEGRAL] = 1.0 if c.surface_form == "integral" else 0.0
        nominal = self.params.to_array()
        nominal[P_GROUND] = 0.0  # the law needs the pure drift f(x), no ground reaction
        cfg[sl.G_PARAMS:sl.G_PARAMS + nominal.size] = nominal
        cfg[sl.G_COEFFS:sl.G_COEFFS + sl.N_COEFFS] = model_coefficients(nominal)
        cfg[sl.G_MIXER:sl.G_MIXER + sl.N_MIXER] = mixer_coefficients(nominal)
        fixed = self.gains()
        for i, name in enumerate(CHANNELS):
            ch = c.channel(name)
            g = sl.CH_BASE + i * sl.CH_SIZE
            cfg[g + sl.C_LAMBDA] = fixed[name]["lambda"]
            cfg[g + sl.C_BETA] = fixed[name]["beta"]
            cfg[g + sl.C_K] = fixed[name]["K"]
            cfg[g + sl.C_BOUNDARY] = ch.boundary_layer
            cfg[g + sl.C_LAMBDA_MIN], cfg[g + sl.C_LAMBDA_MAX] = ch.lambda_range
            cfg[g + sl.C_BETA_MIN], cfg[g + sl.C_BETA_MAX] = ch.beta_range
            cfg[g + sl.C_K_MIN], cfg[g + sl.C_K_MAX] = ch.K_range
            cfg[g + sl.C_E_SCALE] = ch.e_scale
            cfg[g + sl.C_DE_SCALE] = ch.de_scale
            cfg[g + sl.C_S_SCALE] = ch.s_scale
            cfg[g + sl.C_DS_SCALE] = ch.ds_scale
        return KernelController(self.kind, cfg, f1i, f1f, f2i, f2f, sl.state_size(n1, n2))

    def to_dict(self) -> dict[str, Any]:
        return {"type": type(self).__name__, "name": self.name, "switching": self.switching,
                "params": self.params.to_dict(), "config": self.config.to_dict(),
                "fixed_gains": self.gains()}


class SMC(SlidingModeController):
    """Classical sliding mode control, ``s = de + lambda e`` (no integral term).

    Parameters as :class:`SlidingModeController`; the fixed gains lambda and K come from the
    configuration (beta is unused).

    Examples
    --------
    >>> import fuzzysmc as fs
    >>> ctrl = fs.SMC(fs.QuadrotorParams())
    >>> ctrl.name
    'SMC'
    """

    kind = sl.KIND_SMC

    def __init__(self, params: QuadrotorParams, config: ControllerConfig | None = None,
                 switching: str = "sgn") -> None:
        super().__init__(params, config, switching)
        self.name = "SMC" if switching == "sgn" else "SMC-sat"


class ISMC(SlidingModeController):
    """Integral sliding mode control, eq. (7)-(21) with the corrections of docs/paper-notes.md:
    ``s = de + lambda e + integral(beta e)``, ``u = u_eq - K sw(s)``.

    Examples
    --------
    >>> import fuzzysmc as fs
    >>> fs.ISMC(fs.QuadrotorParams(), switching="sat").name
    'ISMC-sat'
    """

    kind = sl.KIND_ISMC

    def __init__(self, params: QuadrotorParams, switching: str = "sgn",
                 config: ControllerConfig | None = None) -> None:
        super().__init__(params, config, switching)
        self.name = f"ISMC-{switching}"
