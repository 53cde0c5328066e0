"""Progress on stderr for the long loops (the search run's simulated seconds, the study
runner's trials): a tqdm bar on a terminal; elsewhere (a log file, a pipe) a plain line at
every ``STEP_PCT`` percent and at the end, so that a log keeps a few tens of lines rather than
thousands of carriage-return redraws. (Studies with a few hundred items at most write one
plain line per finished item instead: ``cyborgsim.runs.outputs.report_progress``.)"""

from __future__ import annotations

import math
import sys
from typing import TextIO

STEP_PCT = 5.0  # a plain line each time this share of the total is passed


def is_terminal(stream: TextIO) -> bool:
    """True when ``stream`` is an interactive terminal."""
    isatty = getattr(stream, "isatty", None)
    return bool(isatty and isatty())


def passes_step(before: float, after: float, total: float) -> bool:
    """True when going from ``before`` to ``after`` items done (of ``total``) passes a
    ``STEP_PCT`` mark or reaches the end."""
    if total <= 0 or after >= total:
        return True
    return math.floor(after * 100.0 / (STEP_PCT * total)) > \
        math.floor(before * 100.0 / (STEP_PCT * total))


class Progress:
    """Items done of ``total`` (``unit``: what an item is, e.g. "sim s", "trial"), shown on
    ``stream`` (default stderr) while ``enabled``: a tqdm bar on a terminal, else plain lines
    ``desc: done/total unit (pct %)[, postfix]``. A context manager; ``close`` ends it (with a
    last plain line if the end was not reached)."""

    def __init__(self, total: float, desc: str, unit: str, initial: float = 0,
                 enabled: bool = True, stream: TextIO | None = None) -> None:
        self.total, self.desc, self.unit = total, desc, unit
        self.done = initial
        self.enabled = enabled
        self.stream = stream if stream is not None else sys.stderr
        self._postfix = ""
        self._printed = initial
        self._bar = None
        if enabled and is_terminal(self.stream):
            from tqdm import tqdm

            self._bar = tqdm(total=total, initial=initial, desc=desc, unit=unit,
                             file=self.stream, dynamic_ncols=True, smoothing=0.1)

    def update(self, n: float = 1) -> None:
        """``n`` more items done."""
        before, self.done = self.done, self.done + n
        if self._bar is not None:
            self._bar.update(n)
        elif self.enabled and passes_step(before, self.done, self.total):
            self._line()

    def set_postfix_str(self, text: str) -> None:
        """Text after the count (e.g. the current phase), shown with the next line."""
        self._postfix = text
        if self._bar is not None:
            self._bar.set_postfix_str(text)

    def close(self) -> None:
        """End the display: close the bar, or write the last count if not written yet."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        elif self.enabled and self._printed != self.done:
            self._line()

    def _line(self) -> None:
        pct = 100.0 * self.done / self.total if self.total > 0 else 100.0
        tail = f", {self._postfix}" if self._postfix else ""
        print(f"{self.desc}: {self.done:g}/{self.total:g} {self.unit} ({pct:.0f} %){tail}",
              file=self.stream, flush=True)
        self._printed = self.done

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
