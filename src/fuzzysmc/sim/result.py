"""The record of one flight, with an exact CSV + JSON round trip."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from ..control.laws import CHANNELS, SIGNAL_NAMES
from ..errors import ConfigError, FileFormatError, FuzzysmcError
from ..model import STATE_NAMES

REFERENCE_CHANNELS = ("phi", "theta", "psi", "z")
#: Column of each controlled output in the state array.
OUTPUT_STATE_INDEX = {"phi": 0, "theta": 2, "psi": 4, "z": 10}
_CSV_SIGNALS = ("s", "lambda", "beta", "K")
FORMAT_NAME = "fuzzysmc-result"
FORMAT_VERSION = 1


def csv_columns() -> list[str]:
    """The CSV columns of :meth:`Result.save`, in file order (see docs/simulation.md)."""
    cols = ["t", *STATE_NAMES]
    cols += [f"{c}_ref" for c in REFERENCE_CHANNELS]
    cols += ["u1", "u2", "u3", "u4", "w1", "w2", "w3", "w4"]
    cols += [f"{n}_{c}" for c in CHANNELS for n in _CSV_SIGNALS]
    cols += ["u1_cmd", "u2_cmd", "u3_cmd", "u4_cmd"]
    cols += [f"ds_{c}" for c in CHANNELS]
    cols += [f"{c}_ref_rate" for c in REFERENCE_CHANNELS]
    cols += [f"{c}_ref_accel" for c in REFERENCE_CHANNELS]
    return cols


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return obj.item()
    if isinstance(obj, (tuple, set)):
        return list(obj)
    raise TypeError(f"not JSON serialisable: {obj!r}")


class Result:
    """Everything recorded in one flight, one row per controller sample ``t_k = k Ts``.

    Attributes
    ----------
    t : (N,) s
    x : (N, 12) state in paper order (phi, dphi, theta, dtheta, psi, dpsi, x, dx, y, dy, z, dz)
    ref, ref_rate, ref_accel : (N, 4) references and their derivatives, columns
        (phi, theta, psi, z) in rad / m (per s, per s^2)
    u_cmd : (N, 4) commanded inputs (u1 N, u2..u4 N m)
    u : (N, 4) inputs applied by the (possibly saturated) rotors
    rotor_speeds : (N, 4) rad/s
    signals : dict channel -> dict name -> (N,) array; channels ("z", "phi", "theta", "psi"),
        names ("s", "ds", "lambda", "beta", "K"); NaN where the controller has no such quantity
    status : "ok" or a "diverged: ..." message; ok : bool
    label : str
    config : dict with "params", "controller", "scenario" and "fuzzysmc_version"
    """

    def __init__(self, *, t: np.ndarray, x: np.ndarray, ref: np.ndarray, ref_rate: np.ndarray,
                 ref_accel: np.ndarray, u_cmd: np.ndarray, u: np.ndarray,
                 rotor_speeds: np.ndarray, signals: dict[str, dict[str, np.ndarray]],
                 status: str = "ok", label: str = "", config: dict[str, Any] | None = None
                 ) -> None:
        self.t = t
        self.x = x
        self.ref = ref
        self.ref_rate = ref_rate
        self.ref_accel = ref_accel
        self.u_cmd = u_cmd
        self.u = u
        self.rotor_speeds = rotor_speeds
        self.signals = signals
        self.status = status
        self.label = label
        self.config = config if config is not None else {}

    # --------------------------------------------------------------------------- access
    @property
    def ok(self) -> bool:
        """True when the flight ran to the end without diverging."""
        return self.status == "ok"

    def __len__(self) -> int:
        return len(self.t)

    def __repr__(self) -> str:
        end = f"{self.t[-1]:g} s" if len(self.t) else "empty"
        return f"Result(label={self.label!r}, samples={len(self.t)}, t_end={end}, " \
               f"status={self.status!r})"

    def output(self, channel: str) -> np.ndarray:
        """The controlled output of a channel: ``"z"`` (m), ``"phi"``, ``"theta"``, ``"psi"``
        (rad); shape (N,)."""
        if channel not in OUTPUT_STATE_INDEX:
            raise ConfigError(f"channel = {channel!r}: must be one of {CHANNELS}")
        return self.x[:, OUTPUT_STATE_INDEX[channel]]

    def reference(self, channel: str) -> np.ndarray:
        """The reference of a channel, shape (N,)."""
        if channel not in REFERENCE_CHANNELS:
            raise ConfigError(f"channel = {channel!r}: must be one of {CHANNELS}")
        return self.ref[:, REFERENCE_CHANNELS.index(channel)]

    def error(self, channel: str) -> np.ndarray:
        """Tracking error ``output - reference`` of a channel (the paper's eq. (16) sign)."""
        return self.output(channel) - self.reference(channel)

    def table(self) -> tuple[list[str], np.ndarray]:
        """Column names and the (N, n_columns) array written by :meth:`save`."""
        cols = [self.t[:, None], self.x, self.ref, self.u, self.rotor_speeds]
        cols += [self.signals[c][n][:, None] for c in CHANNELS for n in _CSV_SIGNALS]
        cols += [self.u_cmd]
        cols += [self.signals[c]["ds"][:, None] for c in CHANNELS]
        cols += [self.ref_rate, self.ref_accel]
        return csv_columns(), np.hstack(cols)

    def to_dataframe(self) -> Any:
        """A pandas DataFrame with the CSV columns (pandas is optional)."""
        try:
            import pandas as pd
        except ImportError:  # pragma: no cover - depends on the environment
            raise FuzzysmcError("Result.to_dataframe() needs pandas, which is not installed "
                                "(pip install pandas); Result.table() gives the same data as "
                                "numpy arrays") from None
        names, data = self.table()
        return pd.DataFrame(data, columns=names)

    def identical(self, other: Result) -> bool:
        """True when every array, the status and the label are equal bit for bit (NaN = NaN)."""
        if not isinstance(other, Result) or self.status != other.status \
                or self.label != other.label:
            return False
        a, b = self.table()[1], other.table()[1]
        if a.shape != b.shape:
            return False
        same_bits = a.view(np.uint64) == b.view(np.uint64)
        return bool(np.all(same_bits | (np.isnan(a) & np.isnan(b))))

    # --------------------------------------------------------------------------- files
    def save(self, path: str | Path) -> Path:
        """Write the time series to CSV (header row of names; floats as ``%.17g`` so they read
        back exactly) and the configuration to the JSON sidecar ``path.with_suffix('.json')``.

        Returns the CSV path.
        """
        path = Path(path)
        if path.suffix.lower() == ".json":
            raise ConfigError(f"path = {str(path)!r}: the CSV must not end in .json (that is "
                              "the sidecar's name)")
        names, data = self.table()
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savetxt(path, data, fmt="%.17g", delimiter=",", header=",".join(names), comments="")
        sidecar = {"format": FORMAT_NAME, "format_version": FORMAT_VERSION, "label": self.label,
                   "status": self.status, "rows": len(self.t), "columns": names,
                   "fuzzysmc_version": self.config.get("fuzzysmc_version"),
                   "config": self.config}
        path.with_suffix(".json").write_text(json.dumps(sidecar, indent=2,
                                                        default=_json_default) + "\n")
        return path

    @classmethod
    def load(cls, path: str | Path) -> Result:
        """Read a result written by :meth:`save`; restores every array exactly."""
        path = Path(path)
        side = path.with_suffix(".json")
        for f in (path, side):
            if not f.is_file():
                raise FileFormatError(f"{f}: no such file (Result.load needs the CSV and its "
                                      "JSON sidecar)")
        try:
            meta = json.loads(side.read_text())
        except json.JSONDecodeError as exc:
            raise FileFormatError(f"{side}: line {exc.lineno}: invalid JSON ({exc.msg})") from None
        if not isinstance(meta, dict) or meta.get("format") != FORMAT_NAME:
            raise FileFormatError(f"{side}: not a fuzzysmc result sidecar (format = "
                                  f"{meta.get('format') if isinstance(meta, dict) else meta!r})")
        names = csv_columns()
        with path.open() as fh:
            header = fh.readline().strip().split(",")
        if header != names:
            bad = next((i for i, (a, b) in enumerate(zip(header, names, strict=False)) if a != b),
                       min(len(header), len(names)))
            raise FileFormatError(f"{path}: line 1: unexpected columns (column {bad + 1}: "
                                  f"{header[bad] if bad < len(header) else None!r}, expected "
                                  f"{names[bad] if bad < len(names) else None!r})")
        try:
            data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2, dtype=np.float64)
        except ValueError as exc:
            raise FileFormatError(f"{path}: {exc}") from None
        if data.shape[1] != len(names) or data.shape[0] != meta.get("rows", data.shape[0]):
            raise FileFormatError(f"{path}: {data.shape[0]} rows of {data.shape[1]} values, "
                                  f"expected {meta.get('rows')} rows of {len(names)}")
        col = {n: i for i, n in enumerate(names)}

        def block(keys: list[str]) -> np.ndarray:
            return np.ascontiguousarray(data[:, [col[k] for k in keys]])

        signals = {c: {n: data[:, col[f"{n}_{c}"]].copy() for n in SIGNAL_NAMES}
                   for c in CHANNELS}
        return cls(t=data[:, 0].copy(), x=block(list(STATE_NAMES)),
                   ref=block([f"{c}_ref" for c in REFERENCE_CHANNELS]),
                   ref_rate=block([f"{c}_ref_rate" for c in REFERENCE_CHANNELS]),
                   ref_accel=block([f"{c}_ref_accel" for c in REFERENCE_CHANNELS]),
                   u_cmd=block([f"u{i}_cmd" for i in range(1, 5)]),
                   u=block([f"u{i}" for i in range(1, 5)]),
                   rotor_speeds=block([f"w{i}" for i in range(1, 5)]),
                   signals=signals, status=str(meta.get("status", "ok")),
                   label=str(meta.get("label", "")), config=meta.get("config", {}))

