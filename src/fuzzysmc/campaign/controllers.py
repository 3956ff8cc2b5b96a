"""The controllers a campaign can fly, by name: a registry that later controllers join.

A registered controller is a *builder* ``builder(nominal, config, options) -> Controller``:
``nominal`` is the controller's model of the vehicle (:class:`fuzzysmc.QuadrotorParams`),
``config`` a :class:`fuzzysmc.ControllerConfig` (or ``None`` for a controller without one) and
``options`` the remaining keys of the controller's table in the description (validated by the
builder). The built-in names are those of :data:`BUILTIN`.

Examples
--------
>>> import fuzzysmc as fs
>>> from fuzzysmc.campaign.controllers import build_controller, controller_types
>>> "AFGS-ISMC" in controller_types()
True
>>> build_controller("ISMC-sat", fs.QuadrotorParams()).name
'ISMC-sat'

A new controller plugs in with :func:`register_controller`::

    register_controller("MyLaw", lambda nominal, config, options: MyLaw(nominal, config))
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from ..control.base import Controller
from ..control.config import ControllerConfig
from ..errors import ConfigError
from ..params import QuadrotorParams

Builder = Callable[[QuadrotorParams, "ControllerConfig | None", Mapping[str, Any]], Controller]


@dataclass(frozen=True)
class ControllerType:
    """One registered controller: its name, builder, whether it takes a
    :class:`fuzzysmc.ControllerConfig` and the option keys it accepts."""

    name: str
    builder: Builder
    takes_config: bool = True
    options: tuple[str, ...] = ()
    doc: str = ""


_REGISTRY: dict[str, ControllerType] = {}


def register_controller(name: str, builder: Builder, *, takes_config: bool = True,
                        options: tuple[str, ...] = (), doc: str = "",
                        replace: bool = False) -> None:
    """Make ``name`` usable as a controller ``type`` in campaign descriptions.

    Parameters
    ----------
    name : str
        The name descriptions use (``type = "name"``).
    builder : callable
        ``builder(nominal, config, options) -> Controller``.
    takes_config : bool
        Whether the controller reads a :class:`fuzzysmc.ControllerConfig` (factors and
        overrides of ``config.*`` apply to it).
    options : tuple of str
        Other keys its table may have (passed to the builder in ``options``).
    doc : str
        One line for ``--help`` and the docs.
    replace : bool
        Allow replacing an existing registration.
    """
    if not isinstance(name, str) or not name:
        raise ConfigError(f"controller type name = {name!r}: must be a non-empty string")
    if name in _REGISTRY and not replace:
        raise ConfigError(f"controller type {name!r} is already registered")
    _REGISTRY[name] = ControllerType(name, builder, takes_config, tuple(options), doc)


def controller_types() -> tuple[str, ...]:
    """Registered names, in registration order."""
    return tuple(_REGISTRY)


def controller_type(name: str, where: str = "controllers.type") -> ControllerType:
    """The registration of ``name`` (ConfigError naming ``where`` if unknown)."""
    if name not in _REGISTRY:
        raise ConfigError(f"{where} = {name!r}: unknown controller (known: "
                          f"{', '.join(_REGISTRY)})")
    return _REGISTRY[name]


def build_controller(name: str, nominal: QuadrotorParams,
                     config: ControllerConfig | None = None,
                     options: Mapping[str, Any] | None = None) -> Controller:
    """Build the registered controller ``name`` for the nominal model ``nominal``."""
    kind = controller_type(name)
    options = dict(options or {})
    for key in options:
        if key not in kind.options:
            raise ConfigError(f"controllers.{key}: unknown option for {name!r} (known: "
                              f"{sorted(kind.options)})")
    if kind.takes_config and config is None:
        # The gains designed for the nominal vehicle (fuzzysmc.design_gains).
        from ..control.design import design_gains

        config = design_gains(nominal).config
    return kind.builder(nominal, config if kind.takes_config else None, options)


def _sliding(switching: str | None = None, orientation: str | None = None) -> Builder:
    def build(nominal: QuadrotorParams, config: ControllerConfig | None,
              options: Mapping[str, Any]) -> Controller:
        from ..control.afgs import AFGSISMC
        from ..control.smc import ISMC, SMC

        if orientation is not None:
            return AFGSISMC(nominal, orientation=orientation, config=config,
                            switching=options.get("switching", "sgn"))
        if switching is None:
            return SMC(nominal, config, switching=options.get("switching", "sgn"))
        return ISMC(nominal, switching=switching, config=config)

    return build


#: The built-in controllers (the names of ``fuzzysmc envelope --controllers``).
BUILTIN = ("SMC", "ISMC-sgn", "ISMC-sat", "AFGS-ISMC", "AFGS-ISMC-paper")

register_controller("SMC", _sliding(), options=("switching",),
                    doc="classical sliding mode control (sgn switching unless switching = 'sat')")
register_controller("ISMC-sgn", _sliding("sgn"), doc="integral SMC, sgn switching")
register_controller("ISMC-sat", _sliding("sat"), doc="integral SMC, saturation switching")
register_controller("AFGS-ISMC", _sliding(orientation="text"), options=("switching",),
                    doc="fuzzy gain-scheduled ISMC, Table III as the text describes it")
register_controller("AFGS-ISMC-paper", _sliding(orientation="paper"), options=("switching",),
                    doc="fuzzy gain-scheduled ISMC, Table III exactly as printed")
