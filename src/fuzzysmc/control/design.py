"""Gains designed from the vehicle: :func:`design_gains` and the authority check.

The sliding mode laws' default configuration is derived from the nominal vehicle (its rotors,
mass and inertia), so that the same controllers fly a 30 g Crazyflie and the paper's 1.1 kg
vehicle; docs/controllers.md ("Gains from the vehicle") derives each rule:

* **Surface gains from a bandwidth.** On the surface the error obeys
  ``e'' + lambda e' + beta e = 0``; a critically damped double pole at the channel's bandwidth
  ``w`` (rad/s) is ``lambda = 2 w``, ``beta = w^2``. These are the operating point (FLS1's
  output at zero error, the middle of the ranges, and SMC/ISMC's fixed gains); the ranges span
  ``lambda (1/3 .. 5/3)`` and ``beta (1/5 .. 9/5)`` of it, the spread of the paper's ranges.
* **Switching gains from the disturbance bound and the authority.** The reaching condition
  ``s ds/dt <= -eta |s|`` holds against a matched disturbance ``|d| <= D`` (N or N m) when
  ``K > D``; with the margin ``K = margin D`` (default 2). ``K`` is the operating point, the
  range ``(1/6 .. 11/6) K`` (the paper's ratio of about 11 between its ends). The default
  ``D`` is 5 % of the channel's authority, what the rotors can add around hover
  (:func:`fuzzysmc.vehicles.authority`), but at most the mass or inertia times
  :data:`DEFAULT_DISTURBANCE_ACCELERATION` (a Crazyflie's yaw authority is 30 rad/s^2 of
  angular acceleration, the paper vehicle's 12: 5 % of it as a switching gain makes sgn
  switching chatter into a limit cycle with a 30 ms rotor lag).
* **Boundary layers from the gains.** Inside ``|s| < phi`` the saturated law is linear and
  ``s`` decays at ``K / (J phi)`` (``J`` the mass or inertia); ``phi`` is chosen so that this rate
  is ten times the bandwidth: ``phi = K / (10 w J)``, the same behaviour on every vehicle.
  FLS2 reads ``|s|`` on the same scale (``s_scale = phi``).
* **Tilt floor from the thrust-to-weight ratio**: ``cos_floor = m g / T_max``; below it no
  thrust the rotors make holds the altitude.

:func:`check_authority` warns (or, with ``ControllerConfig.authority_check = "error"``,
refuses) when a configuration's largest switching gain exceeds ``AUTHORITY_FACTOR`` times the
channel's authority: such a gain can never be realised, and the switching it asks for only
saturates the rotors.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from ..channels import CHANNELS
from ..errors import ConfigError
from ..params import QuadrotorParams
from ..validation import real
from .config import ChannelConfig, ControllerConfig

#: Default closed-loop bandwidth of each channel's sliding surface, rad/s (the paper's
#: operating point: z 2 rad/s, attitude about 3.5 rad/s).
DEFAULT_BANDWIDTH = {"z": 2.0, "phi": 3.5, "theta": 3.5, "psi": 3.5}
#: Default disturbance bound as a fraction of the channel's authority ...
DEFAULT_DISTURBANCE_FRACTION = 0.05
#: ... and at most this acceleration (m/s^2 for z, rad/s^2 for the angles) times the mass or
#: inertia: a switching acceleration beyond what the disturbance needs only feeds the chattering
#: limit cycle of the rotor lag.
DEFAULT_DISTURBANCE_ACCELERATION = {"z": 1.5, "phi": 10.0, "theta": 10.0, "psi": 2.0}
#: Default reaching margin: K = margin * D.
DEFAULT_MARGIN = 2.0
#: Boundary-layer decay rate over the bandwidth.
BOUNDARY_RATE = 10.0
#: A switching gain above this many times the channel's authority is reported.
AUTHORITY_FACTOR = 1.0

_UNITS = {"z": "N", "phi": "N m", "theta": "N m", "psi": "N m"}
_AXIS = {"z": "thrust change", "phi": "roll torque", "theta": "pitch torque",
         "psi": "yaw torque"}


class GainWarning(UserWarning):
    """A gain the vehicle cannot realise (see :func:`check_authority`)."""


def vehicle_authority(params: QuadrotorParams) -> dict[str, float]:
    """Per channel, what the rotors can add around hover: N for z, N m for the angles
    (:func:`fuzzysmc.vehicles.authority`). Without rotor limits (an ideal actuator) the
    authority of the same rotors with a thrust-to-weight ratio of 4 (the paper's)."""
    import dataclasses

    from ..vehicles.geometry import authority

    rotors = params.layout()
    if not params.rotor_limits:
        n = len(rotors)
        rotors = tuple(dataclasses.replace(r, w_min=0.0,
                                           w_max=math.sqrt(4.0 * params.m * params.g / (n * r.b)))
                       for r in rotors)
    return authority(rotors, params.m * params.g)


def _per_channel(name: str, value: Any, default: Mapping[str, float] | None
                 ) -> dict[str, float | None]:
    if value is None:
        return {c: (None if default is None else default[c]) for c in CHANNELS}
    if isinstance(value, Mapping):
        unknown = [k for k in value if k not in CHANNELS]
        if unknown:
            raise ConfigError(f"design_gains.{name}: unknown channel {unknown[0]!r} (channels: "
                              f"{', '.join(CHANNELS)})")
        out: dict[str, float | None] = {
            c: (None if default is None else default[c]) for c in CHANNELS}
        for k, v in value.items():
            out[k] = real("design_gains", f"{name}.{k}", v)
        return out
    v = real("design_gains", name, value)
    return {c: v for c in CHANNELS}


@dataclass(frozen=True)
class GainDesign:
    """What :func:`design_gains` returns: the configuration and why each value is what it is.

    Attributes
    ----------
    config : ControllerConfig
        The designed configuration (pass it to ``fs.ISMC(p, config=...)`` etc.).
    reasons : dict
        ``"<channel>.<field>"`` (or a top-level field) -> one line deriving the value.
    authority : dict
        The vehicle's authority per channel (N, N m).
    """

    config: ControllerConfig
    reasons: dict[str, str] = field(default_factory=dict)
    authority: dict[str, float] = field(default_factory=dict)

    def explain(self) -> str:
        """The reasons, one line per value."""
        return "\n".join(f"{k}: {v}" for k, v in self.reasons.items())

    def __str__(self) -> str:
        return self.explain()


def design_gains(vehicle: QuadrotorParams, bandwidth: float | Mapping[str, float] | None = None,
                 disturbance: float | Mapping[str, float] | None = None,
                 margin: float = DEFAULT_MARGIN, **config: Any) -> GainDesign:
    """Gains of SMC, ISMC and AFGS-ISMC derived from the vehicle (module docstring).

    Parameters
    ----------
    vehicle : QuadrotorParams
        The nominal vehicle.
    bandwidth : float or mapping, optional
        Closed-loop bandwidth of the sliding surfaces, rad/s: one value for every channel or
        ``{"z": ..., "phi": ...}`` (others keep :data:`DEFAULT_BANDWIDTH`).
    disturbance : float or mapping, optional
        Bound of the matched disturbance per channel, N (z) and N m (angles); default 5 % of
        the channel's authority.
    margin : float
        Reaching margin, ``K = margin * disturbance`` (> 1).
    **config
        Other :class:`ControllerConfig` fields (``fls1_time_constant``, ``anti_windup``, ...).

    Returns
    -------
    GainDesign

    Examples
    --------
    >>> import fuzzysmc as fs
    >>> d = fs.design_gains(fs.vehicles.crazyflie(), bandwidth={"z": 2.0})
    >>> round(d.config.z.K_range[1], 4), round(d.config.cos_floor, 3)
    (0.054, 0.512)
    >>> print(d.reasons["z.lambda_range"])  # doctest: +ELLIPSIS
    lambda = 2 w = 4 1/s: critically damped double pole at w = 2 rad/s; ...
    """
    if not isinstance(vehicle, QuadrotorParams):
        raise ConfigError(f"design_gains.vehicle = {vehicle!r}: must be a QuadrotorParams")
    margin = real("design_gains", "margin", margin)
    if not margin > 1.0:
        raise ConfigError(f"design_gains.margin = {margin!r}: must be > 1 (the reaching "
                          "condition needs K > the disturbance bound)")
    bw = _per_channel("bandwidth", bandwidth, DEFAULT_BANDWIDTH)
    dist = _per_channel("disturbance", disturbance, None)
    auth = vehicle_authority(vehicle)
    inertia = {"z": vehicle.m, "phi": vehicle.Ix, "theta": vehicle.Iy, "psi": vehicle.Iz}
    reasons: dict[str, str] = {}
    channels: dict[str, ChannelConfig] = {}
    base = ControllerConfig()
    for c in CHANNELS:
        w = bw[c]
        assert w is not None
        if not (math.isfinite(w) and w > 0):
            raise ConfigError(f"design_gains.bandwidth.{c} = {w!r}: must be finite and > 0 "
                              "rad/s")
        unit = _UNITS[c]
        d = dist[c]
        if d is None:
            by_authority = DEFAULT_DISTURBANCE_FRACTION * auth[c]
            by_acceleration = DEFAULT_DISTURBANCE_ACCELERATION[c] * inertia[c]
            d = min(by_authority, by_acceleration)
            if by_authority <= by_acceleration:
                d_why = (f"{100 * DEFAULT_DISTURBANCE_FRACTION:g} % of the {_AXIS[c]} "
                         f"authority {auth[c]:.4g} {unit}")
            else:
                d_why = (f"an acceleration of {DEFAULT_DISTURBANCE_ACCELERATION[c]:g} "
                         f"{'m/s^2' if c == 'z' else 'rad/s^2'} (below 5 % of the authority "
                         f"{auth[c]:.4g} {unit})")
        else:
            if not (math.isfinite(d) and d > 0):
                raise ConfigError(f"design_gains.disturbance.{c} = {d!r}: must be finite and "
                                  f"> 0 {unit}")
            d_why = "declared"
        lam = 2.0 * w
        beta = w * w
        k = margin * d
        phi = k / (BOUNDARY_RATE * w * inertia[c])
        old = base.channel(c)
        channels[c] = ChannelConfig(
            lambda_range=(lam / 3.0, 5.0 * lam / 3.0), beta_range=(beta / 5.0, 9.0 * beta / 5.0),
            K_range=(k / 6.0, 11.0 * k / 6.0), boundary_layer=phi, e_scale=old.e_scale,
            de_scale=old.de_scale, s_scale=phi, ds_scale=old.ds_scale)
        reasons[f"{c}.lambda_range"] = (
            f"lambda = 2 w = {lam:.4g} 1/s: critically damped double pole at w = {w:g} rad/s; "
            "range (1/3 .. 5/3) lambda, its middle FLS1's output at zero")
        reasons[f"{c}.beta_range"] = (f"beta = w^2 = {beta:.4g} 1/s^2; range (1/5 .. 9/5) beta")
        reasons[f"{c}.K_range"] = (
            f"K = margin D = {margin:g} x {d:.4g} = {k:.4g} {unit} (reaching condition K > D, "
            f"D {d_why}); range (1/6 .. 11/6) K, its middle the fixed K of SMC/ISMC")
        reasons[f"{c}.boundary_layer"] = (
            f"phi = K / ({BOUNDARY_RATE:g} w J) = {phi:.4g}: s decays at {BOUNDARY_RATE:g} w "
            f"inside the layer (J = {inertia[c]:.4g} {'kg' if c == 'z' else 'kg m^2'}); FLS2's "
            "s_scale the same")
        if k * 11.0 / 6.0 > AUTHORITY_FACTOR * auth[c]:
            reasons[f"{c}.K_range"] += (f"; WARNING: above the authority {auth[c]:.4g} {unit}")
    ttw = vehicle.thrust_to_weight
    floor = min(1.0, 1.0 / ttw) if math.isfinite(ttw) else base.cos_floor
    reasons["cos_floor"] = (f"m g / T_max = 1 / {ttw:.4g} = {floor:.4g}: below it no thrust "
                            "holds the altitude" if math.isfinite(ttw) else
                            f"{floor:g}: no rotor limits (unbounded thrust), the library's floor")
    reasons["fls1_time_constant"] = (
        f"{config.get('fls1_time_constant', base.fls1_time_constant):g} s: FLS1 reads low-passed "
        "e, de (gains scheduled on sensor noise bias the mean error; paper-notes C18)")
    try:
        cfg = ControllerConfig(z=channels["z"], phi=channels["phi"], theta=channels["theta"],
                               psi=channels["psi"], cos_floor=floor, **config)
    except TypeError as exc:
        raise ConfigError(f"design_gains: {exc}") from None
    return GainDesign(cfg, reasons, auth)


def check_authority(params: QuadrotorParams, config: ControllerConfig, owner: str) -> None:
    """Warn (``GainWarning``) or refuse (``config.authority_check == "error"``) a switching gain
    above ``AUTHORITY_FACTOR`` times the vehicle's authority on its channel."""
    if config.authority_check == "off" or not params.rotor_limits:
        return
    auth = vehicle_authority(params)
    for c in CHANNELS:
        ch = config.channel(c)
        name, value = ("K", ch.K) if ch.K is not None else ("K_range[1]", ch.K_range[1])
        if value > AUTHORITY_FACTOR * auth[c]:
            msg = (f"{owner}: ControllerConfig.{c}.{name} = {value:.4g} {_UNITS[c]} exceeds "
                   f"{AUTHORITY_FACTOR:g} x the vehicle's {_AXIS[c]} authority "
                   f"{auth[c]:.4g} {_UNITS[c]} (it can never be realised; "
                   "fs.design_gains(vehicle) derives gains for this vehicle)")
            if config.authority_check == "error":
                raise ConfigError(msg)
            warnings.warn(msg, GainWarning, stacklevel=4)
