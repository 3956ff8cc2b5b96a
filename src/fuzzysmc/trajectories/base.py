"""What every trajectory shares: the sample structure, the hold outside the flight, validation
and the ``type`` registry behind :func:`trajectory_from_dict`.

A trajectory describes the *flat outputs* of a quadrotor, position ``(x, y, z)`` (m) and yaw
``psi`` (rad), as functions of time with their exact derivatives up to the fourth (snap). A
position controller needs the acceleration as feed-forward and, through differential flatness,
the jerk and snap for the first and second derivatives of the desired attitude.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, ClassVar, NamedTuple

import numpy as np

from ..errors import ConfigError, require

#: Derivative orders every trajectory provides: position, velocity, acceleration, jerk, snap.
ORDERS = 5
#: Columns of :meth:`Trajectory.flat_outputs`: the flat outputs of a quadrotor.
FLAT_OUTPUTS = ("x", "y", "z", "yaw")
#: The acceleration bound (m/s^2) of the default time rules: speed ramps, waypoint time
#: allocation and the approach. 1 m/s^2 is a tilt of about 6 degrees: a gentle default.
DEFAULT_ACCELERATION = 1.0


class TrajectorySample(NamedTuple):
    """A trajectory at ``N`` times; every field is a float64 array.

    Attributes
    ----------
    position : (N, 3) ndarray
        ``(x, y, z)``, m (earth frame, z up).
    velocity : (N, 3) ndarray
        m/s.
    acceleration : (N, 3) ndarray
        m/s^2.
    jerk : (N, 3) ndarray
        m/s^3.
    snap : (N, 3) ndarray
        m/s^4.
    yaw : (N,) ndarray
        rad.
    yaw_rate : (N,) ndarray
        rad/s.
    yaw_acceleration : (N,) ndarray
        rad/s^2.
    """

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    snap: np.ndarray
    yaw: np.ndarray
    yaw_rate: np.ndarray
    yaw_acceleration: np.ndarray


# ==================================================================================== validation
def real(owner: str, name: str, value: Any) -> float:
    """``value`` as a finite float, else ConfigError naming ``owner.name`` and the value."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ConfigError(f"{owner}.{name} = {value!r}: must be a real number")
    try:
        v = float(value)
    except OverflowError:  # an integer beyond the float range
        raise ConfigError(f"{owner}.{name} = {value!r}: must be finite (out of the float "
                          "range)") from None
    require(math.isfinite(v), owner, name, value, "must be finite (not NaN or inf)")
    return v


def positive(owner: str, name: str, value: Any, unit: str) -> float:
    """``value`` as a finite float > 0."""
    v = real(owner, name, value)
    require(v > 0, owner, name, value, f"must be > 0 {unit}")
    return v


def optional_positive(owner: str, name: str, value: Any, unit: str) -> float | None:
    """None, or a finite float > 0."""
    return None if value is None else positive(owner, name, value, unit)


def vector(owner: str, name: str, value: Any, size: int = 3) -> tuple[float, ...]:
    """A sequence of ``size`` finite numbers as a tuple of floats."""
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, (Sequence, np.ndarray)) \
            or np.ndim(value) != 1 or len(value) != size:
        raise ConfigError(f"{owner}.{name} = {value!r}: expected {size} numbers")
    return tuple(real(owner, f"{name}[{i}]", v) for i, v in enumerate(value))


def matrix(owner: str, name: str, value: Any, columns: int, min_rows: int) -> np.ndarray:
    """A (rows, columns) table of finite numbers, rows >= ``min_rows``, as a float64 array."""
    if isinstance(value, (str, bytes, Mapping)):
        raise ConfigError(f"{owner}.{name} = {value!r}: expected a list of {columns}-number rows")
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ConfigError(f"{owner}.{name} = {value!r}: expected a list of {columns}-number "
                          "rows") from None
    if arr.ndim != 2 or arr.shape[1] != columns:
        raise ConfigError(f"{owner}.{name}: expected shape (n, {columns}), got "
                          f"{arr.shape} from {value!r}")
    if arr.shape[0] < min_rows:
        raise ConfigError(f"{owner}.{name}: {arr.shape[0]} row(s); at least {min_rows} needed")
    bad = np.argwhere(~np.isfinite(arr))
    if len(bad):
        i, j = bad[0]
        raise ConfigError(f"{owner}.{name}[{i}][{j}] = {arr[i, j]!r}: must be finite "
                          "(not NaN or inf)")
    return arr


def check_keys(owner: str, data: Any, known: Sequence[str], required: Sequence[str] = ()) -> None:
    """Reject a non-mapping, unknown keys and missing required keys, naming them."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"{owner}: expected a table/mapping, got {data!r}")
    for key in data:
        if key not in known:
            raise ConfigError(f"{owner}.{key}: unknown field (known: {sorted(known)})")
    for key in required:
        if key not in data:
            raise ConfigError(f"{owner}.{key}: missing (required fields: {list(required)})")


def as_times(t: Any) -> np.ndarray:
    """Times (s) as a 1-D float64 array; a scalar becomes one sample."""
    try:
        tt = np.atleast_1d(np.asarray(t, dtype=np.float64))
    except (TypeError, ValueError):
        raise ConfigError(f"t = {t!r}: expected a time in s or an array of times") from None
    if tt.ndim != 1:
        raise ConfigError(f"t: expected a scalar or a 1-D array of times, got shape {tt.shape}")
    if not np.all(np.isfinite(tt)):
        bad = tt[~np.isfinite(tt)][0]
        raise ConfigError(f"t contains {bad!r}: times must be finite")
    return tt


def plain(value: Any) -> Any:
    """Tuples to lists, numpy scalars to floats: TOML and JSON friendly."""
    if isinstance(value, (tuple, list)):
        return [plain(v) for v in value]
    if isinstance(value, np.floating):
        return float(value)
    if isinstance(value, Trajectory):
        return value.to_dict()
    return value


# ==================================================================================== base class
_TYPES: dict[str, type[Trajectory]] = {}


class Trajectory:
    """Base class of trajectories: flat outputs (x, y, z, yaw) with exact derivatives to snap.

    Subclasses are frozen dataclasses that implement :meth:`_evaluate` on ``[0, duration]``;
    this class holds the trajectory at rest outside that interval (at its start before
    ``t = 0`` and at its end after ``duration``), builds the :class:`TrajectorySample` and
    (de)serialises through the ``type`` key.
    """

    type_name: ClassVar[str] = ""

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if cls.__dict__.get("type_name"):
            _TYPES[cls.type_name] = cls

    # --- to implement ---------------------------------------------------------------------
    @property
    def duration(self) -> float:
        """Time the trajectory ends, s (``inf`` for the periodic ones)."""
        raise NotImplementedError

    def _evaluate(self, t: np.ndarray) -> np.ndarray:
        """Flat outputs and derivatives at times inside ``[0, duration]``: shape (5, N, 4)."""
        raise NotImplementedError

    # --- sampling -------------------------------------------------------------------------
    def flat_outputs(self, t: Any) -> np.ndarray:
        """Flat outputs at times ``t`` (s): shape (5, N, 4).

        ``[k, i, :]`` is the k-th time derivative (k = 0 ... 4: position, velocity,
        acceleration, jerk, snap) of ``(x, y, z, yaw)`` at ``t[i]``; units m/s^k and rad/s^k.
        Before ``t = 0`` the trajectory rests at its start, after ``duration`` at its end.
        """
        tt = as_times(t)
        end = self.duration
        inside = (tt >= 0.0) & (tt <= end)
        if inside.all():
            return self._evaluate(tt)
        # Outside [0, duration]: the state at the nearer end, every derivative zero.
        out = self._evaluate(np.clip(tt, 0.0, end))
        out[1:] *= inside[None, :, None]
        return out

    def sample(self, t: Any) -> TrajectorySample:
        """The trajectory at times ``t`` (s; a scalar gives N = 1), derivatives exact.

        Returns
        -------
        TrajectorySample
            position, velocity, acceleration, jerk, snap (N, 3) in m, m/s, ... m/s^4; yaw,
            yaw_rate, yaw_acceleration (N,) in rad, rad/s, rad/s^2.
        """
        d = self.flat_outputs(t)
        pos, vel, acc, jerk, snap = (np.ascontiguousarray(d[k, :, :3]) for k in range(ORDERS))
        return TrajectorySample(pos, vel, acc, jerk, snap, d[0, :, 3].copy(), d[1, :, 3].copy(),
                                d[2, :, 3].copy())

    @property
    def start(self) -> np.ndarray:
        """Position at ``t = 0``, m, shape (3,)."""
        return self.flat_outputs(0.0)[0, 0, :3].copy()

    # --- serialisation --------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The description as plain values with a ``type`` key (TOML and JSON friendly); fields
        left at None (an automatic choice) are omitted."""
        out: dict[str, Any] = {"type": self.type_name}
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            value = getattr(self, f.name)
            if value is not None and f.init:
                out[f.name] = plain(value)
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], where: str | None = None) -> Trajectory:
        """Build from a mapping such as a TOML table (the inverse of :meth:`to_dict`).

        On the base class the ``type`` key chooses the class; on a subclass it may be omitted.
        """
        if cls is Trajectory:
            return trajectory_from_dict(data, where or "trajectory")
        where = where or cls.__name__
        fields = [f for f in dataclasses.fields(cls) if f.init]  # type: ignore[arg-type]
        required = [f.name for f in fields
                    if f.default is dataclasses.MISSING
                    and f.default_factory is dataclasses.MISSING]
        check_keys(where, data, [f.name for f in fields] + ["type"], required)
        kind = data.get("type", cls.type_name)
        require(kind == cls.type_name, where, "type", kind, f"must be {cls.type_name!r}")
        return cls(**cls._from_plain({k: v for k, v in data.items() if k != "type"}, where))

    @classmethod
    def _from_plain(cls, values: dict[str, Any], where: str) -> dict[str, Any]:
        """Hook: convert nested plain values (e.g. an inner trajectory) before construction."""
        return values


def trajectory_from_dict(data: Mapping[str, Any], where: str = "trajectory",
                         base_dir: str | Path | None = None) -> Trajectory:
    """Build any trajectory from a mapping with a ``type`` key.

    Parameters
    ----------
    data : mapping
        ``{"type": "circle", "radius": 2.0, "speed": 1.0, ...}``; the keys are the class's
        parameters. A table may give ``file = "path.csv"`` instead of its data.
    where : str
        Name of the mapping in error messages (e.g. ``"Scenario.trajectory"``).
    base_dir : path, optional
        Folder that a relative ``file`` of a table is relative to (default: the working folder).
    """
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where}: expected a table/mapping with a 'type' key, got {data!r}")
    kind = data.get("type")
    if not isinstance(kind, str) or kind not in _TYPES:
        raise ConfigError(f"{where}.type = {kind!r}: must be one of {sorted(_TYPES)}")
    cls = _TYPES[kind]
    if kind == "table" and "file" in data:
        check_keys(where, data, ["type", "file"])
        path = Path(data["file"])
        if base_dir is not None and not path.is_absolute():
            path = Path(base_dir) / path
        return cls.from_csv(path)  # type: ignore[attr-defined]
    if kind == "approach" and isinstance(data.get("trajectory"), Mapping):
        # The joined trajectory may be a table read from a file relative to base_dir.
        data = {**data, "trajectory": trajectory_from_dict(data["trajectory"],
                                                           f"{where}.trajectory", base_dir)}
    return cls.from_dict(data, where)


def as_trajectory(value: Any, where: str = "trajectory",
                  base_dir: str | Path | None = None) -> Trajectory:
    """Accept a :class:`Trajectory` or a mapping with a ``type`` key."""
    if isinstance(value, Trajectory):
        return value
    if isinstance(value, Mapping):
        return trajectory_from_dict(value, where, base_dir)
    raise ConfigError(f"{where} = {value!r}: expected a trajectory or a table with a 'type' key")


def trajectory_types() -> tuple[str, ...]:
    """The known ``type`` names."""
    return tuple(sorted(_TYPES))
