"""Physical parameters of the quadrotor: the paper's Table IV plus what the paper leaves out.

The compiled kernels do not read :class:`QuadrotorParams` itself: the model and the mixer each
take the coefficients they need, computed once per flight and named where the kernel that
reads them lives (:func:`fuzzysmc.model.model_coefficients`,
:func:`fuzzysmc.mixer.mixer_coefficients`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import ConfigError, require
from .validation import real, vector
from .vehicles.geometry import (
    FRAMES,
    Rotor,
    check_layout,
    effectiveness_matrix,
    rotors_from_value,
    symmetric_rotors,
)

GYRO_PITCH_CHOICES = ("physical", "paper")
FRICTION_CHOICES = ("physical", "paper")
ALLOCATION_CHOICES = ("priority", "clip")
MODEL_CHOICES = ("reduced", "rigid-body")


def _twelve(owner: str, name: str, value: Any, *, non_negative: bool
            ) -> tuple[float, ...]:
    """Twelve finite numbers, one per component of the paper-order state."""
    out = vector(owner, name, value, 12, what="numbers, one per state component in paper "
                 "order (phi, dphi, theta, dtheta, psi, dpsi, x, dx, y, dy, z, dz)")
    if non_negative:
        for i, f in enumerate(out):
            require(f >= 0.0, owner, f"{name}[{i}]", f, "must be >= 0")
    return out


def hover_rotor_speed_for(m: float, g: float, b: float) -> float:
    """Rotor speed (rad/s) at which four rotors carry the weight: ``4 b w**2 = m g``."""
    return math.sqrt(m * g / (4.0 * b))


@dataclass(frozen=True)
class QuadrotorParams:
    """Physical parameters of the quadrotor, SI units (Table IV of the paper and additions).

    Parameters
    ----------
    b : float
        Thrust (lift) coefficient, N s^2/rad^2. A rotor at speed ``w`` gives thrust ``b w^2``.
    d : float
        Drag (reaction torque) coefficient, N m s^2/rad^2.
    m : float
        Total mass, kg.
    l : float
        Arm length, rotor centre to centre of gravity, m (plus and X frames).
    Jr : float
        Rotor inertia about its spin axis, kg m^2 (Table IV prints the unit as N m s^-2/rad).
    Ix, Iy, Iz : float
        Body principal inertias, kg m^2.
    g : float
        Gravitational acceleration, m/s^2.
    kappa1, kappa2, kappa3 : float
        Translational drag coefficients along x, y, z, N s/m. The paper uses them but does not
        list values; the defaults are those of the quadrotor model this research line builds on.
    kappa4, kappa5, kappa6 : float
        Aerodynamic friction coefficients of roll, pitch and yaw, N m s^2/rad^2 (same source).
    w_min, w_max : float
        Rotor speed limits, rad/s. The default ``w_max`` gives a thrust-to-weight ratio of 4.
    frame : {"plus", "x", "custom"}
        The rotor layout (:mod:`fuzzysmc.vehicles.geometry`). ``"plus"`` (default, the paper's
        eq. 5) and ``"x"``: four identical rotors ``b``, ``d``, ``w_min``, ``w_max`` at arm
        length ``l``; ``"custom"``: the rotors are ``rotors``.
    rotors : tuple of fuzzysmc.vehicles.Rotor
        With ``frame = "custom"``: each rotor's position, spin, thrust and drag coefficients and
        speed limits (then ``b``, ``d``, ``l``, ``w_min``, ``w_max`` are not used by the
        rotors). Empty (default) for the plus and X frames. The flight loop carries four rotors.
    rotor_limits : bool
        ``True`` (default): rotor speeds are clipped to ``[w_min, w_max]`` and the plant receives
        the inputs the clipped rotors really produce. ``False``: an ideal, unlimited actuator that
        applies the commanded inputs exactly (negative squared speeds allowed); see
        :meth:`unlimited`.
    gyro_pitch : {"physical", "paper"}
        Sign of the rotor gyroscopic term in pitch. ``"physical"``: ``+Jr/Iy * Omega_r * dphi``
        (rigid-body mechanics); ``"paper"``: ``a6 = -Jr/Iy`` as printed in eq. (6).
    friction : {"physical", "paper"}
        Aerodynamic friction torque. ``"physical"`` (default): ``-kappa * rate * |rate|``, which
        always opposes the motion; ``"paper"``: ``-kappa * rate**2`` as printed in eq. (4), which
        accelerates a negative rate (from -100 rad/s it blows up in 0.09 s).
    allocation : {"priority", "clip"}
        What the rotor mixer does when the rotors cannot realise a command (with
        ``rotor_limits``). ``"priority"`` (default): thrust and roll/pitch first, yaw gets what is
        left; roll/pitch before thrust (see :mod:`fuzzysmc.mixer`). ``"clip"``: each rotor's
        squared speed is clipped on its own (no priority; an unrealisable yaw command can then
        double the thrust).
    ground : bool
        Model the ground at ``z = 0``: the vehicle rests on it and cannot sink below it.
    model : {"reduced", "rigid-body"}
        The plant. ``"reduced"`` (default): the paper's eq. (6), Euler-angle rates standing in
        for the body rates. ``"rigid-body"``: Newton-Euler with body rates and a unit
        quaternion (:mod:`fuzzysmc.plants.rigid_body`); the controllers receive Euler angles
        and Euler-angle rates converted from it.
    motor_time_constant : float
        First-order lag of each rotor's speed behind its command, s (0, the default: the speed
        follows instantly). With a lag the rotor speeds are integrated states.
    motor_rate_limit : float
        Bound on ``|dw/dt|`` of each rotor, rad/s^2 (``inf``, the default: none); with a lag.
    sensor_noise : 12 floats
        Standard deviation of the Gaussian measurement noise on each component of the
        paper-order state (rad, rad/s, m, m/s); zeros (default): none.
    sensor_bias : 12 floats
        Constant measurement bias per state component (same units); zeros by default.
    sensor_quantisation : 12 floats
        Measurement quantisation step per state component (same units); 0: none (default).
    sensor_delay : int
        Samples between a measurement and the controller sample that receives it (0 default).

    Examples
    --------
    >>> import fuzzysmc as fs
    >>> p = fs.QuadrotorParams()
    >>> round(p.hover_rotor_speed, 2)
    300.68
    >>> heavy = p.replace(m=1.3)
    """

    b: float = 2.984e-5
    d: float = 3.30e-7
    m: float = 1.1
    l: float = 0.50
    Jr: float = 2.8385e-5
    Ix: float = 0.005
    Iy: float = 0.005
    Iz: float = 0.010
    g: float = 9.81
    kappa1: float = 5.567e-4
    kappa2: float = 5.567e-4
    kappa3: float = 6.354e-4
    kappa4: float = 5.567e-4
    kappa5: float = 5.567e-4
    kappa6: float = 6.354e-4
    w_min: float = 0.0
    # Thrust-to-weight ratio 4: 4 b w_max^2 = 4 m g.
    w_max: float = math.sqrt(1.1 * 9.81 / 2.984e-5)
    frame: str = "plus"
    rotors: tuple[Rotor, ...] = ()
    rotor_limits: bool = True
    gyro_pitch: str = "physical"
    friction: str = "physical"
    ground: bool = True
    allocation: str = "priority"
    model: str = "reduced"
    motor_time_constant: float = 0.0
    motor_rate_limit: float = math.inf
    sensor_noise: tuple[float, ...] = (0.0,) * 12
    sensor_bias: tuple[float, ...] = (0.0,) * 12
    sensor_quantisation: tuple[float, ...] = (0.0,) * 12
    sensor_delay: int = 0

    def __post_init__(self) -> None:
        owner = "QuadrotorParams"
        positive = ("b", "d", "m", "l", "Ix", "Iy", "Iz", "g")
        non_negative = ("Jr", "kappa1", "kappa2", "kappa3", "kappa4", "kappa5", "kappa6", "w_min")
        for name in positive + non_negative + ("w_max",):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
                raise ConfigError(f"{owner}.{name} = {value!r}: must be a real number")
            try:
                as_float = float(value)
            except OverflowError:
                raise ConfigError(f"{owner}.{name} = {value!r}: too large for a float"
                                  ) from None
            require(not math.isnan(as_float), owner, name, value, "must not be NaN")
        for name in positive:
            value = getattr(self, name)
            require(math.isfinite(value) and value > 0, owner, name, value,
                    "must be finite and > 0")
        for name in non_negative:
            value = getattr(self, name)
            require(math.isfinite(value) and value >= 0, owner, name, value,
                    "must be finite and >= 0")
        require(self.w_max > 0, owner, "w_max", self.w_max, "must be > 0 (math.inf for no limit)")
        require(self.w_min <= self.w_max, owner, "w_min", self.w_min,
                f"must be <= w_max = {self.w_max!r}")
        for name in ("rotor_limits", "ground"):
            value = getattr(self, name)
            require(isinstance(value, bool), owner, name, value, "must be true or false")
        require(self.gyro_pitch in GYRO_PITCH_CHOICES, owner, "gyro_pitch", self.gyro_pitch,
                f"must be one of {GYRO_PITCH_CHOICES}")
        require(self.friction in FRICTION_CHOICES, owner, "friction", self.friction,
                f"must be one of {FRICTION_CHOICES}")
        require(self.allocation in ALLOCATION_CHOICES, owner, "allocation", self.allocation,
                f"must be one of {ALLOCATION_CHOICES}")
        require(self.model in MODEL_CHOICES, owner, "model", self.model,
                f"must be one of {MODEL_CHOICES}")
        object.__setattr__(self, "motor_time_constant",
                           real(owner, "motor_time_constant", self.motor_time_constant))
        object.__setattr__(self, "motor_rate_limit",
                           real(owner, "motor_rate_limit", self.motor_rate_limit,
                                allow_inf=True))
        require(math.isfinite(self.motor_time_constant) and self.motor_time_constant >= 0.0,
                owner, "motor_time_constant", self.motor_time_constant,
                "must be finite and >= 0 s (0: no lag)")
        require(not math.isnan(self.motor_rate_limit) and self.motor_rate_limit > 0.0, owner,
                "motor_rate_limit", self.motor_rate_limit, "must be > 0 rad/s^2 (inf: none)")
        for name in ("sensor_noise", "sensor_bias", "sensor_quantisation"):
            object.__setattr__(self, name, _twelve(owner, name, getattr(self, name),
                                                   non_negative=name != "sensor_bias"))
        delay = self.sensor_delay
        require(isinstance(delay, (int, np.integer)) and not isinstance(delay, bool)
                and 0 <= delay <= 10_000, owner, "sensor_delay", delay,
                "must be an integer number of samples in [0, 10000]")
        object.__setattr__(self, "sensor_delay", int(delay))
        require(self.frame in FRAMES, owner, "frame", self.frame, f"must be one of {FRAMES}")
        object.__setattr__(self, "rotors", rotors_from_value(self.rotors, owner))
        if self.frame == "custom":
            require(len(self.rotors) == 4, owner, "rotors", f"{len(self.rotors)} rotors",
                    "the flight loop carries 4 rotors (frame = 'custom' needs exactly 4; "
                    "larger layouts: fuzzysmc.vehicles.allocate)")
            check_layout(self.rotors, owner)
        else:
            require(not self.rotors, owner, "rotors", f"{len(self.rotors)} rotors",
                    f"rotors are given with frame = 'custom' (frame = {self.frame!r} derives "
                    "them from l, b, d, w_min, w_max)")
        if self.rotor_limits:
            max_thrust = self.max_thrust  # inf, not OverflowError
            require(max_thrust > self.m * self.g, owner, "w_max", self.w_max,
                    f"the four rotors at w_max give {max_thrust:.4g} N, which cannot carry the "
                    f"weight m g = {self.m * self.g:.4g} N")

    # ------------------------------------------------------------------ derived quantities
    @property
    def hover_rotor_speed(self) -> float:
        """Rotor speed at which the vehicle hovers, rad/s."""
        return hover_rotor_speed_for(self.m, self.g, self.b)

    @property
    def max_thrust(self) -> float:
        """Total thrust of every rotor at its ``w_max``, N (``4 b w_max^2`` for plus and X)."""
        if self.frame == "custom":
            return float(sum(r.b * r.w_max * r.w_max for r in self.rotors))
        return 4.0 * self.b * self.w_max * self.w_max

    @property
    def thrust_to_weight(self) -> float:
        """Maximum total thrust over weight, ``4 b w_max^2 / (m g)`` (inf when unlimited)."""
        if not self.rotor_limits:
            return math.inf
        return self.max_thrust / (self.m * self.g)

    def layout(self) -> tuple[Rotor, ...]:
        """The rotors (:class:`fuzzysmc.vehicles.Rotor`), derived for the plus and X frames;
        without rotor limits their speed range is ``[0, inf)``."""
        if self.frame == "custom":
            rotors = self.rotors
        else:
            rotors = symmetric_rotors(self.frame, self.l, self.b, self.d, self.w_min, self.w_max)
        if not self.rotor_limits:
            rotors = tuple(dataclasses.replace(r, w_min=0.0, w_max=math.inf) for r in rotors)
        return rotors

    @property
    def effectiveness(self) -> np.ndarray:
        """The (4, 4) effectiveness matrix ``B`` of ``u = B w^2`` (eq. 5 for the plus frame)."""
        return effectiveness_matrix(self.layout())

    # ------------------------------------------------------------------ construction helpers
    def replace(self, **changes: Any) -> QuadrotorParams:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def unlimited(self) -> QuadrotorParams:
        """A copy with an ideal actuator: no rotor speed limits at all."""
        return dataclasses.replace(self, rotor_limits=False, w_min=0.0, w_max=math.inf)

    def scaled(self, mass: float = 1.0, inertia: float = 1.0) -> QuadrotorParams:
        """A copy with the mass and the three body inertias multiplied by the given factors
        (for robustness studies: controller nominal, plant perturbed)."""
        return dataclasses.replace(self, m=self.m * mass, Ix=self.Ix * inertia,
                                   Iy=self.Iy * inertia, Iz=self.Iz * inertia)

    def to_dict(self) -> dict[str, Any]:
        """All fields as plain Python values (JSON and TOML friendly; inf as the string "inf")."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name == "rotors":
                value = [r.to_dict() for r in value]
            elif isinstance(value, tuple):
                value = list(value)
            out[f.name] = "inf" if isinstance(value, float) and math.isinf(value) else value
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any] | str) -> QuadrotorParams:
        """Build from a mapping such as a TOML table; unknown keys are rejected by name.

        ``preset`` (or the whole value as a string) names a vehicle preset of
        :mod:`fuzzysmc.vehicles` (``"paper"``, ``"crazyflie"``, ...) whose fields the others
        override: ``{"preset": "crazyflie", "m": 0.032}``.
        """
        from .vehicles.presets import preset

        if isinstance(data, str):
            data = {"preset": data}
        if not isinstance(data, Mapping):
            raise ConfigError(f"QuadrotorParams: expected a table of fields, got {data!r}")
        known = {f.name for f in dataclasses.fields(cls)}
        for key in data:
            if key not in known and key != "preset":
                raise ConfigError(f"QuadrotorParams.{key}: unknown field (known: "
                                  f"{sorted(known | {'preset'})})")
        values: dict[str, Any] = {k: (math.inf if isinstance(v, str) and v == "inf" else v)
                                  for k, v in data.items() if k != "preset"}
        if "preset" in data:
            return preset(data["preset"]).replace(**values)
        return cls(**values)
