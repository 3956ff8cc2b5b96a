"""File helpers of the fuzzy package: atomic text writes, strict text reads, short quotes of
offending lines for error messages."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from ..errors import ConfigError, FileFormatError

#: Longest piece of an offending line quoted in an error message.
QUOTE_LIMIT = 60


def quote_line(text: str, limit: int = QUOTE_LIMIT) -> str:
    """``text`` quoted for an error message, cut to ``limit`` characters (``...`` marks a cut)."""
    return repr(text if len(text) <= limit else text[:limit] + "...")


def check_writable(path: str | Path) -> Path:
    """Fail early (before any work) if ``path`` cannot be written: an empty name, a directory,
    a missing or unwritable folder. Returns the path."""
    p = Path(path)
    if not str(path).strip():
        raise ConfigError("output path is empty")
    if p.is_dir():
        raise ConfigError(f"cannot write {p}: it is a directory")
    folder = p.parent if str(p.parent) else Path(".")
    if not folder.is_dir():
        raise ConfigError(f"cannot write {p}: folder {folder} does not exist")
    if not os.access(folder, os.W_OK):
        raise ConfigError(f"cannot write {p}: folder {folder} is not writable")
    return p


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically: a temporary file in the same folder,
    flushed and fsynced, then renamed over ``path``; an existing file is never left half
    written. Returns the path; a failure is a :class:`ConfigError` naming it."""
    p = Path(path)
    folder = p.parent if str(p.parent) else Path(".")
    if p.is_dir():
        raise ConfigError(f"cannot write {p}: it is a directory")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=folder)
    except OSError as exc:
        raise ConfigError(f"cannot write {p}: {exc.strerror}") from None
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, p)
    except OSError as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise ConfigError(f"cannot write {p}: {exc.strerror}") from None
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return p


def read_text(path: str | Path) -> str:
    """The UTF-8 text of ``path`` without a leading byte-order mark; unreadable or binary
    files are a :class:`FileFormatError` naming the file."""
    p = Path(path)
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
