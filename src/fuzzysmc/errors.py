"""The exceptions fuzzysmc raises on purpose.

Every error that a user can cause by a bad value, a bad file or an output that cannot be written
is one of these, and its message names the field (or file and line) and the offending value. The
CLI prints the message as one line and exits with status 2 instead of showing a traceback.
"""

from __future__ import annotations


class FuzzysmcError(Exception):
    """Base class of every error fuzzysmc raises on purpose."""


class ConfigError(FuzzysmcError, ValueError):
    """An invalid parameter, scenario, controller or fuzzy-system definition.

    The message names the field and the value, e.g. ``QuadrotorParams.m = -1.0: must be > 0``.
    """


class FileFormatError(ConfigError):
    """A malformed input file (``.fis``, ``.fll``, ``.toml``, ``.csv``); the message gives the
    file name and, where it applies, the line number."""


class OutputError(FuzzysmcError):
    """An output file or folder cannot be written: an empty or ``-`` path where a folder is
    needed, a folder given where a file is needed (or the reverse), no permission, a full disk.
    The message names the path and the reason. Files are written atomically, so whatever was
    there before is left as it was."""


def require(condition: bool, owner: str, field: str, value: object, rule: str) -> None:
    """Raise :class:`ConfigError` ``"{owner}.{field} = {value!r}: {rule}"`` unless *condition*."""
    if not condition:
        raise ConfigError(f"{owner}.{field} = {value!r}: {rule}")
