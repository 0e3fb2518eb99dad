"""Progress of a long command on stderr (docs/design.md §8): count, elapsed time, rate and ETA.

On a terminal it is a tqdm bar, drawn once the job has run for :data:`BAR_DELAY_S`; when stderr
is not a terminal (a CI log, ``2> file``) it is one plain line every :data:`PLAIN_EVERY_S`,
formatted by tqdm's own meter so that both read alike; ``--quiet`` silences it.  stdout never
carries progress.

The ETA is ``?`` until it means something.  The first finished item carries the job's warm-up
(imports, the first compilation of a kernel: seconds, against milliseconds for a later case),
so the ETA is estimated from the items finished after it, once there are
:data:`ETA_MIN_ITEMS` of them over at least :data:`ETA_MIN_S`; the rate shown is the average
since the start until then, and the rate the ETA uses afterwards.
"""

from __future__ import annotations

import sys
import time
from functools import cache
from typing import TYPE_CHECKING, TextIO

if TYPE_CHECKING:
    from tqdm import tqdm

#: Seconds a job runs before its bar appears on a terminal (a quick job draws nothing).
BAR_DELAY_S = 1.0
#: Seconds between the plain progress lines written when stderr is not a terminal.
PLAIN_EVERY_S = 5.0
#: Items that must finish after the first one before an ETA is written ...
ETA_MIN_ITEMS = 2
#: ... and the seconds they must span (the first item's warm-up excluded).
ETA_MIN_S = 1.0
#: A plain progress line (tqdm's ``bar_format`` fields; ``eta`` is :meth:`Progress.estimate`'s).
PLAIN_FORMAT = (
    "{desc}: {n_fmt}/{total_fmt} {unit}s ({percentage:.0f} %), {elapsed} elapsed, {rate_fmt}, "
    "ETA {eta}"
)
#: The bar on a terminal: tqdm's own layout with the ETA of :meth:`Progress.estimate`.
BAR_FORMAT = "{l_bar}{bar}| {n_fmt}/{total_fmt} [{elapsed}<{eta}, {rate_fmt}{postfix}]"


@cache
def _tqdm():
    """tqdm, imported when a line or bar is first due (a quick job never loads it)."""
    from tqdm import tqdm

    return tqdm


@cache
def _bar_class():
    """A tqdm bar whose rate and ETA are those of its :class:`Progress`."""

    class _Bar(_tqdm()):
        def __init__(self, progress: Progress, **options) -> None:
            self.progress = progress  # before tqdm draws its first frame
            super().__init__(**options)

        @property
        def format_dict(self):
            values = super().format_dict
            rate, eta = self.progress.estimate(self.n, self.total)
            values["eta"] = eta
            if rate is not None:
                values["rate"] = rate
            return values

    return _Bar


class Progress:
    """``progress(done, total)``: the callback a long job calls after each finished item.

    Parameters
    ----------
    label : str
        Who counts, e.g. ``"hoverkit audit"``.
    unit : str
        What is counted, e.g. ``"case"``.
    quiet : bool
        Write nothing.
    stream : file, optional
        Where to write (default: ``sys.stderr``, looked up when the object is made).
    """

    def __init__(
        self, label: str, *, unit: str = "case", quiet: bool = False, stream: TextIO | None = None
    ):
        self.label = label
        self.unit = unit
        self.quiet = quiet
        self.stream = stream if stream is not None else sys.stderr
        self.terminal = bool(getattr(self.stream, "isatty", lambda: False)())
        self.start = time.monotonic()
        self.last_line = self.start
        self.bar: tqdm | None = None
        self.done = 0
        self.total = 0
        self.lines = 0
        #: ``(time, count)`` when the first item was reported finished: where the ETA's rate
        #: starts (the warm-up is before it).
        self.first: tuple[float, int] | None = None

    def __call__(self, done: int, total: int) -> None:
        self.done, self.total = done, total
        now = time.monotonic()
        if self.first is None and done > 0:
            self.first = (now, done)
        if self.quiet:
            return
        if self.terminal:
            self._draw_bar(done, total, now)
            return
        if now - self.last_line >= PLAIN_EVERY_S:
            self.last_line = now
            self._line(done, total, now - self.start)

    def _draw_bar(self, done: int, total: int, now: float) -> None:
        if self.bar is None:
            if now - self.start < BAR_DELAY_S:
                return
            self.bar = _bar_class()(
                self,
                total=total,
                desc=self.label,
                file=self.stream,
                unit=self.unit,
                leave=False,
                dynamic_ncols=True,
                bar_format=BAR_FORMAT,
            )
            self.bar.start_t = self.start  # the elapsed time counts from the job's start
        self.bar.total = total
        self.bar.update(done - self.bar.n)

    def estimate(self, done: int, total: int, now: float | None = None) -> tuple[float | None, str]:
        """The rate [items/s] of the items finished after the first one and the ETA it gives
        (``MM:SS``), or ``(None, "?")`` while fewer than :data:`ETA_MIN_ITEMS` of them, or less
        than :data:`ETA_MIN_S` of them, are in; ``00:00`` once every item is done."""
        if total and done >= total:
            return None, _tqdm().format_interval(0)
        if self.first is None or not total:
            return None, "?"
        since, count = self.first
        span = (time.monotonic() if now is None else now) - since
        if done - count < ETA_MIN_ITEMS or span < ETA_MIN_S:
            return None, "?"
        rate = (done - count) / span
        return rate, _tqdm().format_interval((total - done) / rate)

    def _line(self, done: int, total: int, elapsed: float) -> None:
        rate, eta = self.estimate(done, total, now=self.start + elapsed)
        meter = _tqdm().format_meter(
            done,
            total,
            elapsed,
            prefix=self.label,
            unit=self.unit,
            rate=rate,
            bar_format=PLAIN_FORMAT,
            eta=eta,
        )
        meter = " ".join(meter.split())  # tqdm pads the rate; "9.8case/s" -> "9.8 cases/s"
        meter = meter.replace(f"{self.unit}/s", f" {self.unit}s/s")
        meter = meter.replace(f"s/{self.unit}", f" s/{self.unit}")  # the slow form
        self.stream.write(meter + "\n")
        self.stream.flush()
        self.lines += 1

    def close(self) -> None:
        """End the bar (its line is cleared) or, when plain lines were written, write the last
        count so that a log ends with the final figure."""
        if self.bar is not None:
            self.bar.close()
            self.bar = None
        elif self.lines and not self.quiet:
            self._line(self.done, self.total, time.monotonic() - self.start)
