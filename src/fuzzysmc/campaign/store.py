"""The campaign folder: the description, the flights in parts while they run, one Parquet file at
the end.

Layout of ``DIR``::

    campaign.toml            the resolved description, the package version and its identity
    parts/part-000000.parquet  one file per finished chunk of flights (while running)
    flights.parquet          every flight, one row each, in flight order (at the end)
    campaign-complete.json   written last: a folder without it is still running or was stopped

Every file is written under a temporary name in the same folder, flushed, ``fsync``-ed and
renamed over its target (:func:`os.replace`), so a part is either whole or absent whatever
kills the process (SIGKILL included). Starting the same campaign again in the same folder flies
only the chunks that have no part: no flight is lost and none is flown twice. When every part
is there they are streamed into ``flights.parquet`` (a row group at a time: memory does not
grow with the number of flights), the completion marker is written and the parts are removed.

A folder that holds a different campaign, or files that are not a campaign, is refused before
anything flies.
"""

from __future__ import annotations

import json
import re
import shutil
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .._version import __version__
from ..errors import ConfigError
from ..sim.measure import metric_columns
from .description import ID_COLUMNS, Campaign
from .outcome import OUTCOME_COLUMNS

DESCRIPTION = "campaign.toml"
PARTS = "parts"
FLIGHTS = "flights.parquet"
MARKER = "campaign-complete.json"
_PART = re.compile(r"^part-(\d{6,})\.parquet$")
_TMP = ".fuzzysmc-tmp"  # fuzzysmc.files.TEMP_SUFFIX: temporary files of atomic writes
#: Rows per row group of flights.parquet.
ROW_GROUP = 65_536


def pyarrow_modules() -> tuple[Any, Any]:
    """``(pyarrow, pyarrow.parquet)``, or a ConfigError that says how to install them."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise ConfigError("campaigns store their flights with pyarrow, which is not installed: "
                          "pip install 'fuzzysmc[campaign]'") from None
    return pa, pq


def row_columns(campaign: Campaign) -> list[str]:
    """Columns of ``flights.parquet``, in order: ids, factors, outcome, metrics."""
    metrics = metric_columns()
    return (list(ID_COLUMNS) + [f.name for f in campaign.factors] + ["status"]
            + list(OUTCOME_COLUMNS) + [c for c in metrics if c != "status"])


def schema(campaign: Campaign, factor_types: Mapping[str, str]) -> Any:
    """The pyarrow schema of the rows; ``factor_types`` maps factor names to numpy kinds."""
    pa, _ = pyarrow_modules()
    kinds = {"f": pa.float64(), "i": pa.int64(), "b": pa.bool_(), "O": pa.string()}
    fields = [pa.field("flight_id", pa.int64()), pa.field("case_id", pa.int64()),
              pa.field("controller", pa.string())]
    fields += [pa.field(f.name, kinds[factor_types[f.name]]) for f in campaign.factors]
    fields += [pa.field("status", pa.string()), pa.field("settled", pa.bool_()),
               pa.field("disturbed", pa.bool_()), pa.field("settling_time", pa.float64()),
               pa.field("recovery_time", pa.float64()), pa.field("samples", pa.int64())]
    fields += [pa.field(c, pa.float64()) for c in metric_columns()
               if c not in ("status", "samples")]
    return pa.schema(fields, metadata={"fuzzysmc_version": __version__,
                                       "campaign_identity": campaign.identity()})


def _atomic_bytes(path: Path, write: Any) -> None:
    """Call ``write(fh)`` on a temporary file beside ``path`` and make it appear as ``path``
    (flushed, fsync-ed, renamed: :func:`fuzzysmc.files.atomic_write`)."""
    from ..files import atomic_write

    with atomic_write(path, "wb") as fh:
        write(fh)


def write_text_atomic(path: Path, text: str) -> None:
    """Write a text file atomically (:func:`fuzzysmc.files.write_text`)."""
    from ..files import write_text

    write_text(path, text)


def _header(campaign: Campaign) -> str:
    return (f"fuzzysmc campaign {campaign.name!r}: {campaign.n_flights} flights "
            f"({campaign.n_cases} cases x {len(campaign.controllers)} controllers)\n"
            "The resolved description this folder was started with; run it again with\n"
            "  fuzzysmc campaign run campaign.toml --out DIR")


def description_text(campaign: Campaign) -> str:
    """``campaign.toml``: the resolved description and a ``[fuzzysmc]`` table (version,
    identity)."""
    from .tomlwrite import dumps

    data = {"fuzzysmc": {"version": __version__, "identity": campaign.identity()},
            **campaign.to_dict()}
    return dumps(data, _header(campaign))


def read_description(folder: str | Path) -> tuple[Campaign, dict[str, Any]]:
    """The campaign stored in ``folder`` and its ``[fuzzysmc]`` table."""
    from ..runconfig import read_toml

    path = Path(folder) / DESCRIPTION
    if not path.exists():
        raise ConfigError(f"{folder}: not a campaign folder (no {DESCRIPTION})")
    data = read_toml(path, "a campaign description")
    meta = data.pop("fuzzysmc", {})
    try:
        campaign = Campaign.from_dict(data)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None
    return campaign, meta


class CampaignStore:
    """The folder of one campaign (module docstring). Use :meth:`open`."""

    def __init__(self, folder: Path, campaign: Campaign) -> None:
        self.folder = folder
        self.campaign = campaign
        self.parts = folder / PARTS
        self.chunk = int(campaign.chunk)
        self.n_chunks = -(-campaign.n_flights // self.chunk)

    # ---------------------------------------------------------------------------------- opening
    @classmethod
    def open(cls, folder: str | Path, campaign: Campaign) -> CampaignStore:
        """Create the folder for ``campaign``, or reopen it to continue the same campaign.

        Raises
        ------
        ConfigError
            The folder holds another campaign, a campaign of another fuzzysmc version, or files
            that are not a campaign; or it cannot be written.
        """
        pyarrow_modules()
        if str(folder) in ("", "-"):
            raise ConfigError(f"--out {str(folder)!r}: expected a folder name")
        path = Path(folder)
        if path.exists() and not path.is_dir():
            raise ConfigError(f"--out {str(path)!r}: exists and is not a folder")
        desc = path / DESCRIPTION
        if desc.exists():
            stored, meta = read_description(path)
            if stored.identity() != campaign.identity():
                raise ConfigError(
                    f"--out {str(path)!r} holds another campaign ({stored.name or 'unnamed'}, "
                    f"{stored.n_flights} flights, {desc}): a different description cannot "
                    "continue it; choose another folder or remove this one")
            version = meta.get("version")
            if version != __version__:
                raise ConfigError(f"--out {str(path)!r}: its campaign was started with "
                                  f"fuzzysmc {version}, this is {__version__}; the flights "
                                  "would not be comparable: start it in another folder")
            campaign = stored  # its chunk size is the one the parts were written with
        elif path.exists() and any(p.name != PARTS for p in path.iterdir()):
            raise ConfigError(f"--out {str(path)!r}: exists and holds files but no "
                              f"{DESCRIPTION}: not a campaign folder; choose a new or empty "
                              "folder")
        try:
            path.mkdir(parents=True, exist_ok=True)
            (path / PARTS).mkdir(exist_ok=True)
            if not desc.exists():
                write_text_atomic(desc, description_text(campaign))
        except OSError as exc:
            raise ConfigError(f"--out {str(path)!r}: cannot write there "
                              f"({exc.strerror or exc})") from None
        store = cls(path, campaign)
        for leftover in store.folder.glob(f".*{_TMP}"):
            leftover.unlink(missing_ok=True)
        for leftover in store.parts.glob(f".*{_TMP}"):
            leftover.unlink(missing_ok=True)
        return store

    # ------------------------------------------------------------------------------------ state
    @property
    def complete(self) -> bool:
        """The marker is there: every flight is in ``flights.parquet``."""
        return (self.folder / MARKER).is_file() and (self.folder / FLIGHTS).is_file()

    def chunk_flights(self, chunk: int) -> range:
        """The flight ids of a chunk."""
        return range(chunk * self.chunk, min((chunk + 1) * self.chunk, self.campaign.n_flights))

    def part_path(self, chunk: int) -> Path:
        return self.parts / f"part-{chunk:06d}.parquet"

    def done_chunks(self) -> set[int]:
        """Chunks whose part is on disk and whole (a part that cannot be read is removed)."""
        if self.complete:
            return set(range(self.n_chunks))
        _, pq = pyarrow_modules()
        done = set()
        for p in self.parts.glob("part-*.parquet"):
            m = _PART.match(p.name)
            if not m:
                continue
            chunk = int(m.group(1))
            try:
                ok = (chunk < self.n_chunks
                      and pq.read_metadata(p).num_rows == len(self.chunk_flights(chunk)))
            except Exception:  # noqa: BLE001 - any unreadable part is redone
                ok = False
            if ok:
                done.add(chunk)
            else:
                p.unlink(missing_ok=True)
        return done

    # ---------------------------------------------------------------------------------- writing
    def write_part(self, chunk: int, table: Any) -> None:
        """Write one chunk's rows (a pyarrow Table) atomically."""
        _, pq = pyarrow_modules()
        _atomic_bytes(self.part_path(chunk), lambda fh: pq.write_table(table, fh))

    def finish(self) -> Path:
        """Stream the parts into ``flights.parquet`` in flight order, write the marker, remove
        the parts. Idempotent: a folder killed half-way through finishes the next time."""
        pa, pq = pyarrow_modules()
        out = self.folder / FLIGHTS
        if not self.complete:
            missing = set(range(self.n_chunks)) - self.done_chunks()
            if missing:
                raise ConfigError(f"{self.folder}: {len(missing)} chunks have not flown yet")
            first = pq.read_schema(self.part_path(0))

            def write(fh: Any) -> None:
                with pq.ParquetWriter(fh, first) as writer:
                    pending: list[Any] = []
                    rows = 0
                    for c in range(self.n_chunks):
                        t = pq.read_table(self.part_path(c))
                        pending.append(t)
                        rows += t.num_rows
                        if rows >= ROW_GROUP:
                            writer.write_table(pa.concat_tables(pending), ROW_GROUP)
                            pending, rows = [], 0
                    if pending:
                        writer.write_table(pa.concat_tables(pending), ROW_GROUP)

            _atomic_bytes(out, write)
            marker = {"kind": "fuzzysmc-campaign", "fuzzysmc_version": __version__,
                      "identity": self.campaign.identity(), "flights": self.campaign.n_flights,
                      "files": [DESCRIPTION, FLIGHTS],
                      "bytes": {FLIGHTS: out.stat().st_size}}
            write_text_atomic(self.folder / MARKER, json.dumps(marker, indent=2) + "\n")
        shutil.rmtree(self.parts, ignore_errors=True)
        return out


# ====================================================================================== reading
def _sources(folder: Path) -> list[Path]:
    if (folder / MARKER).is_file() and (folder / FLIGHTS).is_file():
        return [folder / FLIGHTS]
    parts = sorted(p for p in (folder / PARTS).glob("part-*.parquet") if _PART.match(p.name))
    return parts


def read_flights(folder: str | Path, columns: Sequence[str] | None = None) -> Any:
    """All stored rows of a campaign folder as a pyarrow Table (``flights.parquet``, or the
    parts finished so far while it runs), in flight order."""
    pa, pq = pyarrow_modules()
    path = Path(folder)
    read_description(path)  # a clear error for a folder that is no campaign
    sources = _sources(path)
    if not sources:
        raise ConfigError(f"{path}: no flight has finished yet")
    tables = [pq.read_table(s, columns=list(columns) if columns else None) for s in sources]
    table = pa.concat_tables(tables)
    if len(sources) > 1 and "flight_id" in table.column_names:
        table = table.sort_by("flight_id")
    return table


def read_flight(folder: str | Path, flight_id: int) -> dict[str, Any]:
    """The stored row of one flight, as Python values."""
    _, pq = pyarrow_modules()
    path = Path(folder)
    campaign, _ = read_description(path)
    if not 0 <= flight_id < campaign.n_flights:
        raise ConfigError(f"FLIGHT_ID = {flight_id}: the campaign has flights 0.."
                          f"{campaign.n_flights - 1}")
    for s in _sources(path):
        t = pq.read_table(s, filters=[("flight_id", "=", int(flight_id))])
        if t.num_rows:
            return {k: v[0] for k, v in t.to_pydict().items()}
    raise ConfigError(f"FLIGHT_ID = {flight_id}: this flight has not flown yet in {path}")


def iter_batches(folder: str | Path, columns: Sequence[str] | None = None,
                 batch_size: int = ROW_GROUP) -> Iterator[Any]:
    """Stream the rows of a campaign folder in record batches (memory flat)."""
    _, pq = pyarrow_modules()
    for s in _sources(Path(folder)):
        yield from pq.ParquetFile(s).iter_batches(batch_size=batch_size,
                                                  columns=list(columns) if columns else None)


def columns_as_numpy(table: Any) -> dict[str, np.ndarray]:
    """A pyarrow Table as ``{column: numpy array}`` (strings as object arrays)."""
    out = {}
    for name in table.column_names:
        col = table.column(name)
        try:
            out[name] = col.to_numpy()
        except Exception:  # noqa: BLE001 - chunked string columns
            out[name] = np.array(col.to_pylist(), dtype=object)
    return out
