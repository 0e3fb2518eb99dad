"""Progress of a long command on stderr (docs/design.md §8): count, elapsed time, rate and ETA.

On a terminal it is a tqdm bar, drawn once the job has run for :data:`BAR_DELAY_S`; when stderr
is not a terminal (a CI log, ``2> file``) it is one plain line every :data:`PLAIN_EVERY_S`,
formatted by tqdm's own meter so that both read alike; ``--quiet`` silences it.  stdout never
carries progress.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

from tqdm import tqdm

#: Seconds a job runs before its bar appears on a terminal (a quick job draws nothing).
BAR_DELAY_S = 1.0
#: Seconds between the plain progress lines written when stderr is not a terminal.
PLAIN_EVERY_S = 5.0
#: A plain progress line (tqdm's ``bar_format`` fields).
PLAIN_FORMAT = (
    "{desc}: {n_fmt}/{total_fmt} {unit}s ({percentage:.0f} %), {elapsed} elapsed, {rate_fmt}, "
    "ETA {remaining}"
)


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

    def __call__(self, done: int, total: int) -> None:
        self.done, self.total = done, total
        if self.quiet:
            return
        if self.terminal:
            self._draw_bar(done, total)
            return
        now = time.monotonic()
        if now - self.last_line >= PLAIN_EVERY_S:
            self.last_line = now
            self._line(done, total, now - self.start)

    def _draw_bar(self, done: int, total: int) -> None:
        if self.bar is None:
            if time.monotonic() - self.start < BAR_DELAY_S:
                return
            self.bar = tqdm(
                total=total,
                desc=self.label,
                file=self.stream,
                unit=self.unit,
                leave=False,
                dynamic_ncols=True,
            )
            self.bar.start_t = self.start  # the rate and ETA count from the job's start
        self.bar.total = total
        self.bar.update(done - self.bar.n)

    def _line(self, done: int, total: int, elapsed: float) -> None:
        meter = tqdm.format_meter(
            done, total, elapsed, prefix=self.label, unit=self.unit, bar_format=PLAIN_FORMAT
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
