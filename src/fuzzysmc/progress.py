"""A small dependency-free progress bar on stderr: fraction, count, elapsed time and ETA.

It is silent when the stream is not a terminal (logs, CI, pipes) unless ``force=True``, so a
redirected ``fuzzysmc reproduce`` writes nothing but its one-line summary. The bar's ``update``
method has the ``callback(done, total)`` signature of :func:`fuzzysmc.simulate_many`.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import TextIO

__all__ = ["ProgressBar", "format_duration"]


def format_duration(seconds: float) -> str:
    """Format a duration in s as ``M:SS`` (or ``H:MM:SS``); ``--:--`` when unknown."""
    if not seconds >= 0.0 or seconds == float("inf"):
        return "--:--"
    s = int(round(seconds))
    h, rem = divmod(s, 3600)
    m, s = divmod(rem, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


class ProgressBar:
    """Progress of ``total`` units of work, drawn on one terminal line.

    Parameters
    ----------
    total : int
        Number of units of work (>= 0).
    label : str
        Text before the bar.
    stream : text stream, optional
        Where to draw (default ``sys.stderr``).
    force : bool
        Draw even when ``stream`` is not a TTY.
    enabled : bool
        ``False`` silences the bar completely (``--no-progress``).
    width : int
        Number of characters of the bar itself.
    clock : callable, optional
        Monotonic clock in s (injectable for tests); default :func:`time.monotonic`.

    Examples
    --------
    >>> import io
    >>> buf = io.StringIO()
    >>> bar = ProgressBar(4, "runs", stream=buf, force=True, clock=iter([0.0, 2.0]).__next__)
    >>> bar.update(1)
    >>> buf.getvalue().strip()
    'runs [#####...............]  25%  1/4  elapsed 0:02  ETA 0:06'
    """

    def __init__(self, total: int, label: str = "", *, stream: TextIO | None = None,
                 force: bool = False, enabled: bool = True, width: int = 20,
                 clock: Callable[[], float] | None = None) -> None:
        self.total = max(int(total), 0)
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.width = int(width)
        self._clock = clock if clock is not None else time.monotonic
        isatty = getattr(self.stream, "isatty", None)
        tty = bool(isatty()) if callable(isatty) else False
        self.active = bool(enabled) and (force or tty)
        self.done = 0
        self._start = self._clock() if self.active else 0.0
        self._last_draw = -1.0
        self._last_len = 0

    def render(self, done: int, elapsed: float) -> str:
        """The text of the bar after ``done`` units in ``elapsed`` s (no carriage return)."""
        total = self.total
        frac = 1.0 if total == 0 else min(max(done / total, 0.0), 1.0)
        filled = int(round(frac * self.width))
        bar = "#" * filled + "." * (self.width - filled)
        # Constant-rate extrapolation: the remaining units take as long per unit as the done ones.
        eta = elapsed * (1.0 - frac) / frac if frac > 0.0 else float("nan")
        head = f"{self.label} " if self.label else ""
        return (f"{head}[{bar}] {100.0 * frac:3.0f}%  {done}/{total}  "
                f"elapsed {format_duration(elapsed)}  ETA {format_duration(eta)}")

    def update(self, done: int, total: int | None = None) -> None:
        """Set the progress to ``done`` units (of ``total``, if given) and redraw if due."""
        if total is not None:
            self.total = max(int(total), 0)
        self.done = int(done)
        if not self.active:
            return
        now = self._clock()
        finished = self.done >= self.total
        # Redraw at most ten times a second, but always draw the final state.
        if not finished and self._last_draw >= 0.0 and now - self._last_draw < 0.1:
            return
        self._last_draw = now
        text = self.render(self.done, now - self._start)
        pad = " " * max(self._last_len - len(text), 0)
        self._last_len = len(text)
        self.stream.write("\r" + text + pad)
        self.stream.flush()

    def advance(self, n: int = 1) -> None:
        """Add ``n`` units of done work."""
        self.update(self.done + n)

    def close(self) -> None:
        """End the bar's line (only if it drew anything)."""
        if self.active and self._last_len:
            self.stream.write("\n")
            self.stream.flush()
            self._last_len = 0

    def __enter__(self) -> ProgressBar:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
