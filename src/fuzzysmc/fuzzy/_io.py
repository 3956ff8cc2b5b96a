"""File helpers of the fuzzy package: strict text reads, short quotes of offending lines for
error messages, and the package's shared atomic writes (:mod:`fuzzysmc.files`)."""

from __future__ import annotations

from pathlib import Path

from ..errors import FileFormatError
from ..files import check_output_file, require_regular_file, write_text

#: Longest piece of an offending line quoted in an error message.
QUOTE_LIMIT = 60


def quote_line(text: str, limit: int = QUOTE_LIMIT) -> str:
    """``text`` quoted for an error message, cut to ``limit`` characters (``...`` marks a cut)."""
    return repr(text if len(text) <= limit else text[:limit] + "...")


def check_writable(path: str | Path) -> Path:
    """Fail before any work if ``path`` cannot be written (the shared
    :func:`fuzzysmc.files.check_output_file`)."""
    return check_output_file(path, label="output file")


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8, newlines as given) to ``path`` atomically with the shared
    :func:`fuzzysmc.files.write_text`: a temporary file in the same folder, flushed and
    fsynced, then renamed over ``path``; an existing file is never left half written."""
    return write_text(path, text)


def read_text(path: str | Path) -> str:
    """The UTF-8 text of ``path`` without a leading byte-order mark; unreadable or binary
    files are a :class:`FileFormatError` naming the file."""
    p = Path(path)
    require_regular_file(p, "a text file")
    try:
        data = p.read_bytes()
    except FileNotFoundError:
        raise FileFormatError(f"{p}: no such file") from None
    except IsADirectoryError:
        raise FileFormatError(f"{p}: is a directory, not a file") from None
    except OSError as exc:
        raise FileFormatError(f"{p}: cannot read: {exc.strerror}") from None
    if b"\x00" in data:
        raise FileFormatError(f"{p}: not a text file (contains NUL bytes)")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        raise FileFormatError(f"{p}, line {line}: not UTF-8 text (byte 0x{data[exc.start]:02x})"
                              ) from None
    return text[1:] if text.startswith("\ufeff") else text
