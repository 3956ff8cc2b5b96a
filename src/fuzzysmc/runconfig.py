"""A whole flight described in one TOML file: vehicle, controller and scenario.

Example (every table and field is optional; what is left out keeps its default)::

    [vehicle]                 # QuadrotorParams fields, SI units
    m = 1.2                   # kg

    [controller]
    type = "AFGS-ISMC"        # "SMC", "ISMC" or "AFGS-ISMC"
    switching = "sgn"         # "sgn" or "sat"
    orientation = "text"      # AFGS-ISMC only: "text" or "paper" (Table III as printed)

    [controller.config]       # ControllerConfig fields
    integral_init = "no-reaching"

    [controller.config.z]     # ChannelConfig fields of one channel (z, phi, theta, psi)
    K_range = [1.0, 12.0]     # N

    [scenario]                # Scenario fields; preset = "paper" starts from the paper's flight
    preset = "paper"
    duration = 20.0           # s

The controller's nominal model is the ``[vehicle]`` table unless ``[controller.vehicle]`` gives
its own (to study model errors: plant and controller differ).
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from .control.afgs import AFGSISMC
from .control.config import ControllerConfig
from .control.smc import ISMC, SMC, SlidingModeController
from .errors import ConfigError, FileFormatError
from .params import QuadrotorParams
from .sim.scenario import Scenario

CONTROLLER_TYPES = ("SMC", "ISMC", "AFGS-ISMC")
_TOP_LEVEL = {"vehicle", "controller", "scenario"}


def controller_from_dict(data: dict[str, Any], params: QuadrotorParams) -> SlidingModeController:
    """Build a controller from a mapping such as the ``[controller]`` TOML table.

    Parameters
    ----------
    data : dict
        Keys ``type`` (SMC, ISMC, AFGS-ISMC; default AFGS-ISMC), ``switching``, ``orientation``
        (AFGS-ISMC), ``config`` (ControllerConfig fields) and ``vehicle`` (nominal model).
    params : QuadrotorParams
        Nominal model used when ``data`` has no ``vehicle`` table.
    """
    known = {"type", "switching", "orientation", "config", "vehicle"}
    for key in data:
        if key not in known:
            raise ConfigError(f"controller.{key}: unknown field (known: {sorted(known)})")
    kind = data.get("type", "AFGS-ISMC")
    if kind not in CONTROLLER_TYPES:
        raise ConfigError(f"controller.type = {kind!r}: must be one of {CONTROLLER_TYPES}")
    if "orientation" in data and kind != "AFGS-ISMC":
        raise ConfigError(f"controller.orientation is only for AFGS-ISMC, not {kind!r}")
    nominal = QuadrotorParams.from_dict(data["vehicle"]) if "vehicle" in data else params
    config = ControllerConfig.from_dict(data.get("config", {}))
    switching = data.get("switching", "sgn")
    if kind == "SMC":
        return SMC(nominal, config, switching=switching)
    if kind == "ISMC":
        return ISMC(nominal, switching=switching, config=config)
    return AFGSISMC(nominal, orientation=data.get("orientation", "text"), config=config,
                    switching=switching)


def scenario_from_dict(data: dict[str, Any]) -> Scenario:
    """Build a scenario from the ``[scenario]`` table; ``preset = "paper"`` starts from
    :meth:`Scenario.paper` and the other keys override its fields."""
    data = dict(data)
    preset = data.pop("preset", None)
    if preset is None:
        return Scenario.from_dict(data)
    if preset != "paper":
        raise ConfigError(f"scenario.preset = {preset!r}: the only preset is 'paper'")
    base = Scenario.paper().to_dict()
    base.update(data)
    return Scenario.from_dict(base)


def load_run_config(path: str | Path) -> tuple[QuadrotorParams, SlidingModeController, Scenario]:
    """Read a flight description (see the module docstring) from a TOML file.

    Returns
    -------
    (plant parameters, controller, scenario)

    Raises
    ------
    FileFormatError
        The file cannot be read or is not valid TOML (the message gives the line).
    ConfigError
        A field is unknown or has an invalid value (the message names it).
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise FileFormatError(f"{p}: cannot read ({exc.strerror})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise FileFormatError(f"{p}: invalid TOML: {exc}") from None
    for key in data:
        if key not in _TOP_LEVEL:
            raise ConfigError(f"{p}: unknown table [{key}] (known: {sorted(_TOP_LEVEL)})")
    params = QuadrotorParams.from_dict(data.get("vehicle", {}))
    controller = controller_from_dict(data.get("controller", {}), params)
    scenario = scenario_from_dict(data.get("scenario", {"preset": "paper"}))
    return params, controller, scenario
