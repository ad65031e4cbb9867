"""Progress bars that read well in a terminal and in a log."""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO

from tqdm import tqdm


class LineProgress:
    """tqdm's interface for output that is not a terminal (a log, a pipe): each update on a line of
    its own. tqdm redraws its bar with carriage returns, which a log keeps, so there the bar's
    states run together on one line."""

    def __init__(self, total: int, desc: str, unit: str, initial: int = 0, every: float = 0.0,
                 file: TextIO | None = None) -> None:
        self.total, self.desc, self.unit, self.n, self.every = total, desc.strip(), unit, initial, every
        self.file = file or sys.stderr
        self.postfix = ""
        self.start = self.last = time.perf_counter()

    def update(self, n: int = 1) -> None:
        """A line, unless the last was under `every` seconds ago and this is not the end."""
        self.n += n
        now = time.perf_counter()
        if now - self.last < self.every and self.n < self.total:
            return
        self.last = now
        print(f"{self.desc}: {self.n}/{self.total} {self.unit}s, {now - self.start:.0f} s"
              + (f", {self.postfix}" if self.postfix else ""), file=self.file, flush=True)

    def set_postfix(self, **values: Any) -> None:
        self.postfix = ", ".join(f"{k} {v}" for k, v in values.items())

    def set_postfix_str(self, text: str) -> None:
        self.postfix = text

    def write(self, text: str) -> None:
        print(text, flush=True)

    def close(self) -> None:
        """Nothing to clear: every line was written whole (tqdm's interface)."""


def progress(total: int, desc: str, unit: str, disable: bool = False, initial: int = 0, every: float = 0.0) -> Any:
    """A progress bar: tqdm's on a terminal; elsewhere a line per update, at most one each `every`
    seconds (LineProgress: a training's steps would fill a log)."""
    if disable or sys.stderr.isatty():
        return tqdm(total=total, desc=desc, unit=unit, disable=disable, initial=initial)
    return LineProgress(total, desc, unit, initial, every)
