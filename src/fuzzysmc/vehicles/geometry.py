"""Rotor geometry: where each rotor sits, which way it spins, its coefficients and speed limits,
and the effectiveness (allocation) matrix that follows from them.

Frames and signs (docs/vehicles.md)
-----------------------------------
Body frame: x forward, y left, z up (the earth frame of the model is z up too). A rotor at
``(x_i, y_i)`` (m) turning at ``w_i`` (rad/s) gives the thrust ``b_i w_i^2`` along body z and
the reaction torque ``spin_i d_i w_i^2`` about body z, where ``spin = +1`` for a rotor turning
clockwise seen from above (its drag torque on the body is counter-clockwise, +z) and ``-1`` for
counter-clockwise. The inputs ``u = (u1, u2, u3, u4)`` (thrust N; roll, pitch, yaw torques N m)
are then ``u = B s`` with ``s_i = w_i^2`` and the effectiveness matrix

.. code-block:: text

    B[:, i] = ( b_i,  y_i b_i,  -x_i b_i,  spin_i d_i )

(roll torque ``y F``, pitch torque ``-x F`` for a force ``F`` along +z at ``(x, y)``). The
residual rotor speed of the gyroscopic terms is ``Omega_r = sum_i spin_i w_i``.

The paper's plus frame (eq. 5) is rotor 1 in front (+x), 2 on the right (-y), 3 behind, 4 on the
left, rotors 1 and 3 clockwise: exactly eq. (5)'s matrix. The X frame turns it by 45 degrees:
rotor 1 front right, 2 back right, 3 back left, 4 front left, 1 and 3 clockwise (the
Crazyflie's numbering and spins). Any other layout, a hexarotor included, is a tuple of
:class:`Rotor`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ConfigError, require
from ..validation import check_keys, real

FRAMES = ("plus", "x", "custom")
AXES = ("thrust", "roll", "pitch", "yaw")


@dataclass(frozen=True)
class Rotor:
    """One rotor of a vehicle, SI units.

    Parameters
    ----------
    x, y : float
        Position of the rotor's axis in the body frame (x forward, y left), m.
    spin : {+1, -1}
        +1: turns clockwise seen from above (reaction torque +z on the body); -1:
        counter-clockwise.
    b : float
        Thrust coefficient, N s^2/rad^2 (thrust ``b w^2``), > 0.
    d : float
        Drag-torque coefficient, N m s^2/rad^2 (torque ``d w^2``), >= 0.
    w_min, w_max : float
        Speed limits, rad/s, ``0 <= w_min < w_max`` (``w_max`` may be ``inf``).

    Examples
    --------
    >>> Rotor(x=0.5, y=0.0, spin=1, b=2.984e-5, d=3.3e-7, w_min=0.0, w_max=600.0).column()
    (2.984e-05, 0.0, -1.492e-05, 3.3e-07)
    """

    x: float
    y: float
    spin: int
    b: float
    d: float
    w_min: float = 0.0
    w_max: float = math.inf

    def __post_init__(self) -> None:
        o = "Rotor"
        for name in ("x", "y", "b", "d", "w_min"):
            object.__setattr__(self, name, real(o, name, getattr(self, name)))
        object.__setattr__(self, "w_max", real(o, "w_max", self.w_max, allow_inf=True))
        require(self.spin in (1, -1) and not isinstance(self.spin, bool), o, "spin", self.spin,
                "must be +1 (clockwise seen from above) or -1 (counter-clockwise)")
        object.__setattr__(self, "spin", int(self.spin))
        require(self.b > 0.0, o, "b", self.b, "must be > 0 N s^2/rad^2 (a thrust coefficient)")
        require(self.d >= 0.0, o, "d", self.d, "must be >= 0 N m s^2/rad^2")
        require(self.w_min >= 0.0, o, "w_min", self.w_min, "must be >= 0 rad/s")
        require(self.w_max > self.w_min, o, "w_max", self.w_max,
                f"must be > w_min = {self.w_min!r} rad/s")

    def column(self) -> tuple[float, float, float, float]:
        """This rotor's column of the effectiveness matrix: (thrust, roll, pitch, yaw) per
        squared speed."""
        return (self.b, self.y * self.b, -self.x * self.b, self.spin * self.d)

    def to_dict(self) -> dict[str, Any]:
        return {"x": self.x, "y": self.y, "spin": self.spin, "b": self.b, "d": self.d,
                "w_min": self.w_min, "w_max": "inf" if math.isinf(self.w_max) else self.w_max}

    @classmethod
    def from_dict(cls, data: Any, where: str = "Rotor") -> Rotor:
        if isinstance(data, Rotor):
            return data
        if not isinstance(data, Mapping):
            raise ConfigError(f"{where} = {data!r}: expected a table with x, y, spin, b, d, "
                              "w_min, w_max")
        check_keys(where, data, ("x", "y", "spin", "b", "d", "w_min", "w_max"))
        missing = [k for k in ("x", "y", "spin", "b", "d") if k not in data]
        if missing:
            raise ConfigError(f"{where}: missing field(s) {missing}")
        values: dict[str, Any] = {k: (math.inf if v == "inf" else v) for k, v in data.items()}
        try:
            return cls(**values)
        except ConfigError as exc:
            raise ConfigError(f"{where}: {exc}") from None


def symmetric_rotors(frame: str, l: float, b: float, d: float, w_min: float, w_max: float
                     ) -> tuple[Rotor, ...]:
    """The four identical rotors of a plus or X frame of arm length ``l`` (m, centre of gravity
    to rotor axis); numbering and spins in the module docstring."""
    if frame == "plus":
        positions = ((l, 0.0), (0.0, -l), (-l, 0.0), (0.0, l))
    elif frame == "x":
        a = l * math.sqrt(0.5)
        positions = ((a, -a), (-a, -a), (-a, a), (a, a))
    else:
        raise ConfigError(f"frame = {frame!r}: symmetric frames are 'plus' and 'x'")
    spins = (1, -1, 1, -1)
    return tuple(Rotor(x, y, s, b, d, w_min, w_max)
                 for (x, y), s in zip(positions, spins, strict=True))


def effectiveness_matrix(rotors: Sequence[Rotor]) -> np.ndarray:
    """The (4, n) matrix ``B`` of ``u = B w^2`` (module docstring) of ``n`` rotors.

    Examples
    --------
    >>> B = effectiveness_matrix(symmetric_rotors("plus", 0.5, 2.0, 0.1, 0.0, 10.0))
    >>> B.tolist()
    [[2.0, 2.0, 2.0, 2.0], [0.0, -1.0, 0.0, 1.0], [-1.0, -0.0, 1.0, -0.0], [0.1, -0.1, 0.1, -0.1]]
    """
    return np.array([r.column() for r in rotors], dtype=np.float64).T


def check_layout(rotors: Sequence[Rotor], owner: str = "QuadrotorParams") -> np.ndarray:
    """Validate a rotor layout; return its allocation matrix ``P = pinv(B)`` (n, 4).

    Refuses (one :class:`ConfigError` naming the field and the reason) a layout with fewer than
    four rotors, one that cannot produce thrust, roll, pitch or yaw torque independently of the
    others (the axis is named), and one whose allocation would need a rotor to push downwards
    for thrust.
    """
    n = len(rotors)
    require(n >= 4, owner, "rotors", f"{n} rotors",
            "needs at least 4 rotors to control thrust, roll, pitch and yaw")
    B = effectiveness_matrix(rotors)
    scale = np.abs(B).max(axis=1, keepdims=True)
    for k, axis in enumerate(AXES):
        if scale[k, 0] == 0.0:
            raise ConfigError(f"{owner}.rotors: the layout cannot produce a {axis} "
                              f"{'force' if k == 0 else 'torque'} (every rotor's "
                              f"{axis} coefficient is 0)")
    Bn = B / scale
    # Torques first: a yaw row parallel to the thrust row (every rotor spinning the same way)
    # is reported as the missing yaw torque.
    for k, axis in ((1, "roll"), (2, "pitch"), (3, "yaw"), (0, "thrust")):
        # Can the rotors make this axis alone? Least squares B s = e_k and its residual.
        target = np.zeros(4)
        target[k] = 1.0
        s, *_ = np.linalg.lstsq(Bn, target, rcond=None)
        if np.linalg.norm(Bn @ s - target) > 1e-9:
            raise ConfigError(f"{owner}.rotors: the layout cannot produce a {axis} "
                              f"{'force' if k == 0 else 'torque'} independently of the other "
                              "axes (its effectiveness matrix has rank "
                              f"{np.linalg.matrix_rank(Bn)} < 4)")
    P = np.linalg.pinv(B)
    bad = [i + 1 for i in range(n) if not P[i, 0] > 0.0]
    if bad:
        raise ConfigError(f"{owner}.rotors: rotor(s) {bad} would not carry thrust in the "
                          "allocation (pinv(B)[:, thrust] <= 0): move the rotors around the "
                          "centre of gravity")
    return P


def hover_squared_speeds(P: np.ndarray, weight: float) -> np.ndarray:
    """Squared rotor speeds (rad^2/s^2) that carry ``weight`` (N) with no torque."""
    return P[:, 0] * weight


def authority(rotors: Sequence[Rotor], weight: float) -> dict[str, float]:
    """What the rotors can do around hover, per channel (docs/vehicles.md, "Authority").

    ``z``: the largest change of thrust from hover (N) in the stronger direction,
    ``max(T_max - m g, m g - T_min)``; ``phi``, ``theta``, ``psi``: the largest roll, pitch and
    yaw torque (N m) the rotors add to the hover thrust in both directions, all other inputs
    held (the allocation's pseudo-inverse direction, no rotor beyond its limits).
    """
    P = check_layout(rotors)
    lo = np.array([r.w_min ** 2 for r in rotors])
    hi = np.array([r.w_max ** 2 for r in rotors])
    s_h = hover_squared_speeds(P, weight)
    out: dict[str, float] = {}
    z = P[:, 0]
    up = float(np.min((hi - s_h) / z))
    down = float(np.min((s_h - lo) / z))
    out["z"] = max(up, down)
    for k, name in ((1, "phi"), (2, "theta"), (3, "psi")):
        col = P[:, k]
        room = np.minimum(hi - s_h, s_h - lo)
        used = np.abs(col) > 0.0
        out[name] = float(np.min(room[used] / np.abs(col[used])))
    return out


def rotors_from_value(value: Any, owner: str = "QuadrotorParams") -> tuple[Rotor, ...]:
    """A tuple of :class:`Rotor` from rotors or tables of their fields (TOML)."""
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        raise ConfigError(f"{owner}.rotors = {value!r}: expected a list of rotors (tables with "
                          "x, y, spin, b, d, w_min, w_max)")
    return tuple(Rotor.from_dict(r, f"{owner}.rotors[{i}]") for i, r in enumerate(value))
