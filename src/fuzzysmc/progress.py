"""Progress bars of the long commands (reproduce, envelope, campaign, tune), drawn by tqdm.

One policy for all of them: ``enabled=None`` draws only when the stream is a terminal (logs,
CI and pipes stay clean: a redirected ``fuzzysmc reproduce`` writes nothing but its summary),
``True`` forces the bar, ``False`` (``--no-progress``) silences it.
"""

from __future__ import annotations

import sys
from typing import Any, TextIO

__all__ = ["Progress", "progress_bar"]

# "campaign:  40%|####      | 400/1000 flights [00:12<00:18, 33.1 flights/s, best 0.12]"
_FORMAT = ("{desc}: {percentage:3.0f}%|{bar}| {n_fmt}/{total_fmt}{unit} "
           "[{elapsed}<{remaining}, {rate_fmt}{postfix}]")


class Progress:
    """A progress bar of ``total`` units; a no-op when disabled.

    ``update(done)`` sets the absolute count (the ``callback(done, total)`` signature of
    :func:`fuzzysmc.simulate_many`), ``advance(n)`` adds to it, ``set_postfix(text)`` shows a
    short status (e.g. the best objective so far).

    Examples
    --------
    >>> import io
    >>> buf = io.StringIO()
    >>> with Progress(4, "runs", unit="runs", enabled=True, stream=buf) as bar:
    ...     bar.update(1)
    ...     bar.advance(3)
    >>> "4/4" in buf.getvalue() and "runs" in buf.getvalue()
    True
    >>> quiet = io.StringIO()           # not a terminal, not forced: silent
    >>> Progress(4, "runs", stream=quiet).update(2); quiet.getvalue()
    ''
    """

    def __init__(self, total: int, desc: str = "", *, unit: str = "it", initial: int = 0,
                 enabled: bool | None = None, stream: TextIO | None = None) -> None:
        stream = stream if stream is not None else sys.stderr
        if enabled is None:
            isatty = getattr(stream, "isatty", None)
            enabled = bool(isatty()) if callable(isatty) else False
        self.total = max(int(total), 0)
        self.done = int(initial)
        self._bar: Any = None
        if enabled:
            from tqdm import tqdm

            self._bar = tqdm(total=self.total, initial=self.done, desc=desc, unit=f" {unit}",
                             file=stream, dynamic_ncols=True, smoothing=0.1, leave=True,
                             mininterval=0.1, bar_format=_FORMAT)

    @property
    def active(self) -> bool:
        """Whether the bar draws anything."""
        return self._bar is not None

    def update(self, done: int, total: int | None = None) -> None:
        """Set the progress to ``done`` units (of ``total``, if given)."""
        if total is not None and int(total) != self.total:
            self.total = max(int(total), 0)
            if self._bar is not None:
                self._bar.total = self.total
                self._bar.refresh()
        step = int(done) - self.done
        self.done = int(done)
        if self._bar is not None and step:
            self._bar.update(step)

    def advance(self, n: int = 1) -> None:
        """Add ``n`` units of done work."""
        self.update(self.done + n)

    def set_postfix(self, text: str) -> None:
        """Show ``text`` after the bar (e.g. ``best 0.123``)."""
        if self._bar is not None:
            self._bar.set_postfix_str(text)

    def close(self) -> None:
        """End the bar's line."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def progress_bar(total: int, desc: str, *, unit: str = "it", initial: int = 0,
                 enabled: bool | None = None) -> Progress:
    """A :class:`Progress` on stderr (the form the commands use)."""
    return Progress(total, desc, unit=unit, initial=initial, enabled=enabled)
