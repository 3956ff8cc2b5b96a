"""The exceptions fuzzysmc raises on purpose.

Every error that a user can cause by a bad value or a bad file is one of these, and its message
names the field (or file and line) and the offending value. The CLI prints the message and exits
with status 2 instead of showing a traceback.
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


def require(condition: bool, owner: str, field: str, value: object, rule: str) -> None:
    """Raise :class:`ConfigError` ``"{owner}.{field} = {value!r}: {rule}"`` unless *condition*."""
    if not condition:
        raise ConfigError(f"{owner}.{field} = {value!r}: {rule}")
