"""A dependency-free progress bar on stderr (silent when stderr is not a terminal
unless forced), used by long commands."""

from __future__ import annotations

import sys
import time


class Progress:
    def __init__(self, total: int, label: str, enabled: bool | None = None, width: int = 30):
        self.total = max(total, 1)
        self.label = label
        self.width = width
        self.start = time.perf_counter()
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self._last = 0.0

    def update(self, done: int, extra: str = "") -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if done < self.total and now - self._last < 0.2:
            return
        self._last = now
        frac = min(done / self.total, 1.0)
        elapsed = now - self.start
        eta = elapsed / frac - elapsed if frac > 0 else float("nan")
        bar = "#" * int(frac * self.width)
        sys.stderr.write(
            f"\r{self.label} [{bar:<{self.width}}] {frac:4.0%} {done}/{self.total}"
            f" {elapsed:5.1f}s eta {eta:4.0f}s {extra}   "
        )
        if done >= self.total:
            sys.stderr.write("\n")
        sys.stderr.flush()
