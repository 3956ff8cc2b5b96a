"""CSV input and output of ``fuzzysmc fuzzy eval``: crisp inputs by column name in, the inputs
and the outputs of a system out."""

from __future__ import annotations

import csv
import io
from collections.abc import Sequence
from pathlib import Path
from typing import TextIO

import numpy as np

from ..errors import FileFormatError
from ._io import atomic_write_text, quote_line, read_text

#: Most rows ``read_inputs_csv`` accepts (a guard against a wrong file, ~160 MB of numbers).
MAX_ROWS = 10_000_000


def read_inputs_csv(path: str | Path, input_names: Sequence[str]) -> np.ndarray:
    """Read the columns ``input_names`` of a CSV file with a header row.

    Parameters
    ----------
    path : path of the CSV file (UTF-8, a byte-order mark is accepted).
    input_names : the columns to read, in this order; other columns are ignored.

    Returns
    -------
    np.ndarray
        ``(n_rows, len(input_names))`` floats.

    Raises
    ------
    FileFormatError
        Missing or duplicated column, a cell that is not a number, an empty or unreadable
        file; the message names the file, the line and the column.
    """
    text = read_text(path)
    rows = csv.reader(io.StringIO(text, newline=""))
    try:
        header = [h.strip() for h in next(rows)]
    except StopIteration:
        raise FileFormatError(f"{path}: empty file (expected a header row)") from None
    except csv.Error as exc:
        raise FileFormatError(f"{path}, line 1: {exc}") from None
    seen: set[str] = set()
    for h in header:
        if h in seen:
            raise FileFormatError(f"{path}, line 1: column {quote_line(h)} appears twice")
        seen.add(h)
    missing = [n for n in input_names if n not in seen]
    if missing:
        raise FileFormatError(f"{path}, line 1: missing column(s) {missing} "
                              f"(the system's inputs are {list(input_names)})")
    cols = [header.index(n) for n in input_names]
    values: list[list[float]] = []
    line = 1
    try:
        for row in rows:
            line = rows.line_num
            if not row or all(not c.strip() for c in row):
                continue  # blank line
            if len(values) >= MAX_ROWS:
                raise FileFormatError(f"{path}: more than {MAX_ROWS} rows")
            vals = []
            for name, c in zip(input_names, cols, strict=True):
                cell = row[c].strip() if c < len(row) else ""
                try:
                    vals.append(float(cell))
                except ValueError:
                    raise FileFormatError(f"{path}, line {line}: column {name!r} = "
                                          f"{quote_line(cell)} is not a number") from None
            values.append(vals)
    except csv.Error as exc:
        raise FileFormatError(f"{path}, line {line}: {exc}") from None
    return np.array(values, dtype=np.float64).reshape(len(values), len(input_names))


def format_results_csv(input_names: Sequence[str], output_names: Sequence[str],
                       x: np.ndarray, y: np.ndarray) -> str:
    """The CSV text of inputs ``x`` and outputs ``y`` (numbers in shortest round-trip form)."""
    buf = io.StringIO()
    write_results_csv(buf, input_names, output_names, x, y)
    return buf.getvalue()


def write_results_csv(target: str | Path | TextIO, input_names: Sequence[str],
                      output_names: Sequence[str], x: np.ndarray, y: np.ndarray) -> None:
    """Write the input columns then the output columns; a path is written atomically."""
    if isinstance(target, str | Path):
        atomic_write_text(target, format_results_csv(input_names, output_names, x, y))
        return
    w = csv.writer(target, lineterminator="\n")
    w.writerow(list(input_names) + list(output_names))
    for xi, yi in zip(x, y, strict=True):
        w.writerow([repr(float(v)) for v in xi] + [repr(float(v)) for v in yi])
