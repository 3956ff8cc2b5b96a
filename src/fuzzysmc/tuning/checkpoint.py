"""The tuning folder: the description, the checkpoints, the results, written so that a killed run
continues where it stopped and ends exactly as an uninterrupted one.

Layout of ``DIR``::

    tune.toml                 the resolved description, the fuzzysmc version, its identity
    reference.json            the objective's scales and every controller's evaluation 0 (its
                              starting configuration on the training cases)
    state/<label>.json        each controller's evaluations so far: the checkpoint, rewritten
                              after every generation
    history/<label>.csv       the same evaluations as a table (generation, candidate,
                              parameters, objective, terms), rewritten with the checkpoint
    best/<label>.toml         the tuned configuration (a flight description for `simulate`)
    test/                     a campaign folder: defaults and tuned controllers, held-out cases
    paper/                    metrics.csv, claims-default.csv, claims-tuned.csv: the paper's flight
    evaluation.json           the test-set and paper-flight numbers of the report
    report.md, report.html, report-figures/
    tune-complete.json        written last

Every file is written atomically (:mod:`fuzzysmc.files`: a temporary file in the same folder,
flushed, fsync-ed, renamed), so each is whole or absent whatever stops the process. The
checkpoint of a controller holds every evaluation exactly (floats as hexadecimal text); the
optimiser's own state is not stored: on continuing, the optimiser is run again from its seed
and the stored evaluations are replayed to it (:class:`fuzzysmc.tuning.optimise.Evaluator`),
which puts it in exactly the state it had, without flying anything again. A generation that was
being flown when the run stopped is flown again. A folder of another description (another
identity), of another fuzzysmc version, or with files that are not a tuning is refused before
anything flies.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from .._version import __version__
from ..errors import ConfigError, FileFormatError
from ..files import TEMP_SUFFIX, write_text
from .description import Tuning
from .optimise import Evaluation

__all__ = ["TuneFolder", "history_csv"]

DESCRIPTION = "tune.toml"
REFERENCE = "reference.json"
STATE = "state"
HISTORY = "history"
BEST = "best"
TEST = "test"
PAPER = "paper"
EVALUATION = "evaluation.json"
MARKER = "tune-complete.json"
_FORMAT = "fuzzysmc-tune-state"


def _versions() -> dict[str, str]:
    import numpy
    import scipy

    out = {"fuzzysmc": __version__, "numpy": numpy.__version__, "scipy": scipy.__version__}
    try:
        import cma

        out["cma"] = str(cma.__version__)
    except ImportError:  # pragma: no cover - differential evolution without cma
        pass
    return out


def history_csv(evaluations: Sequence[Evaluation], names: Sequence[str],
                terms: Sequence[str]) -> str:
    """Every evaluation as CSV text: ``evaluation, generation, candidate``, the parameters,
    ``objective``, ``best_so_far``, the terms, ``failures, flights, status`` (floats written
    with ``repr``: they read back exactly)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["evaluation", "generation", "candidate", *names, "objective", "best_so_far",
                *[f"term_{t}" for t in terms], "failures", "flights", "status"])
    best = math.inf
    for e in evaluations:
        best = min(best, e.objective)
        w.writerow([e.evaluation, e.generation, e.candidate,
                    *[repr(float(e.values.get(n, math.nan))) for n in names],
                    repr(float(e.objective)), repr(float(best)),
                    *[repr(float(e.terms.get(t, math.nan))) for t in terms],
                    e.failures, e.flights, e.status])
    return buf.getvalue()


class TuneFolder:
    """The folder of one tuning (module docstring). Use :meth:`open`."""

    def __init__(self, folder: Path, tuning: Tuning) -> None:
        self.folder = folder
        self.tuning = tuning

    @staticmethod
    def read_description(folder: str | Path) -> tuple[Tuning, dict[str, Any]]:
        """The tuning stored in ``folder`` and its ``[fuzzysmc]`` table."""
        from ..runconfig import read_toml

        path = Path(folder) / DESCRIPTION
        if not path.exists():
            raise ConfigError(f"{folder}: not a tuning folder (no {DESCRIPTION})")
        data = read_toml(path, "a tuning description")
        meta = data.pop("fuzzysmc", {})
        try:
            tuning = Tuning.from_dict(data)
        except ConfigError as exc:
            raise ConfigError(f"{path}: {exc}") from None
        return tuning, meta

    @classmethod
    def open(cls, folder: str | Path, tuning: Tuning) -> TuneFolder:
        """Create the folder for ``tuning``, or reopen it to continue the same tuning.

        Raises
        ------
        ConfigError
            The folder holds another tuning, one of another fuzzysmc version, or files that are
            no tuning; or it cannot be written.
        """
        if str(folder).strip() in ("", "-"):
            raise ConfigError(f"--out {str(folder)!r}: expected a folder name")
        path = Path(folder)
        if path.exists() and not path.is_dir():
            raise ConfigError(f"--out {str(path)!r}: exists and is not a folder")
        desc = path / DESCRIPTION
        if desc.exists():
            stored, meta = cls.read_description(path)
            if stored.identity() != tuning.identity():
                raise ConfigError(f"--out {str(path)!r} holds another tuning "
                                  f"({stored.name or 'unnamed'}, {desc}): a different "
                                  "description cannot continue it; choose another folder or "
                                  "remove this one")
            if meta.get("version") != __version__:
                raise ConfigError(f"--out {str(path)!r}: its tuning was started with fuzzysmc "
                                  f"{meta.get('version')}, this is {__version__}; the "
                                  "evaluations would not be comparable: start it in another "
                                  "folder")
            tuning = stored
        elif path.exists() and any(not p.name.endswith(TEMP_SUFFIX) for p in path.iterdir()):
            raise ConfigError(f"--out {str(path)!r}: exists and holds files but no "
                              f"{DESCRIPTION}: not a tuning folder; choose a new or empty "
                              "folder")
        try:
            path.mkdir(parents=True, exist_ok=True)
            for name in (STATE, HISTORY):
                (path / name).mkdir(exist_ok=True)
            if not desc.exists():
                from ..campaign.tomlwrite import dumps

                data = {"fuzzysmc": {"version": __version__, "identity": tuning.identity()},
                        **tuning.to_dict()}
                header = (f"fuzzysmc tune {tuning.name!r}: {len(tuning.controllers)} "
                          f"controllers, {tuning.budget} evaluations each\nThe resolved "
                          "description this folder was started with; continue it with\n"
                          "  fuzzysmc tune run tune.toml --out DIR")
                write_text(desc, dumps(data, header))
        except OSError as exc:
            raise ConfigError(f"--out {str(path)!r}: cannot write there "
                              f"({exc.strerror or exc})") from None
        for sub in (path, path / STATE, path / HISTORY):
            for leftover in sub.glob(f".*{TEMP_SUFFIX}"):
                leftover.unlink(missing_ok=True)
        return cls(path, tuning)

    # ------------------------------------------------------------------------------ state
    @property
    def complete(self) -> bool:
        return (self.folder / MARKER).is_file()

    def state_path(self, label: str) -> Path:
        return self.folder / STATE / f"{label}.json"

    def load_reference(self) -> dict[str, Any] | None:
        p = self.folder / REFERENCE
        if not p.is_file():
            return None
        data = self._json(p)
        if data.get("identity") != self.tuning.identity():
            raise ConfigError(f"{p}: belongs to another tuning; remove the folder")
        return data

    def save_reference(self, data: Mapping[str, Any]) -> None:
        write_text(self.folder / REFERENCE,
                   json.dumps({**data, "identity": self.tuning.identity()}, indent=1) + "\n")

    def load_state(self, label: str) -> tuple[list[Evaluation], dict[str, Any]]:
        """The stored evaluations of a controller (generation 1 onwards) and the rest of its
        checkpoint (``wall_time``, ``versions``); empty when there is none."""
        p = self.state_path(label)
        if not p.is_file():
            return [], {}
        data = self._json(p)
        if data.get("format") != _FORMAT or data.get("identity") != self.tuning.identity() \
                or data.get("label") != label:
            raise ConfigError(f"{p}: not this tuning's checkpoint of {label}; remove the folder")
        try:
            evals = [Evaluation.from_dict(e) for e in data["evaluations"]]
        except (KeyError, TypeError, ValueError) as exc:
            raise FileFormatError(f"{p}: damaged checkpoint ({exc})") from None
        return evals, data

    def save_state(self, label: str, evaluations: Sequence[Evaluation], *, wall_time: float,
                   complete: bool, history: str) -> None:
        """Write the checkpoint (atomically), then the history table derived from it."""
        data = {"format": _FORMAT, "identity": self.tuning.identity(), "label": label,
                "complete": complete, "wall_time": wall_time, "versions": _versions(),
                "evaluations": [e.to_dict() for e in evaluations]}
        write_text(self.state_path(label), json.dumps(data) + "\n")
        write_text(self.folder / HISTORY / f"{label}.csv", history)

    def _json(self, p: Path) -> dict[str, Any]:
        try:
            data = json.loads(p.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, ValueError) as exc:
            raise FileFormatError(f"{p}: cannot read ({exc})") from None
        if not isinstance(data, dict):
            raise FileFormatError(f"{p}: not a fuzzysmc tuning file")
        return data

    # ----------------------------------------------------------------------------- results
    def write_best(self, label: str, text: str) -> Path:
        (self.folder / BEST).mkdir(exist_ok=True)
        return write_text(self.folder / BEST / f"{label}.toml", text)

    def load_evaluation(self) -> dict[str, Any] | None:
        p = self.folder / EVALUATION
        return self._json(p) if p.is_file() else None

    def save_evaluation(self, data: Mapping[str, Any]) -> Path:
        return write_text(self.folder / EVALUATION,
                          json.dumps({**data, "identity": self.tuning.identity()}, indent=1)
                          + "\n")

    def finish(self, files: Sequence[str]) -> Path:
        """Write the completion marker, last."""
        marker = {"kind": "fuzzysmc-tune", "fuzzysmc_version": __version__,
                  "identity": self.tuning.identity(), "files": list(files)}
        return write_text(self.folder / MARKER, json.dumps(marker, indent=1) + "\n")
