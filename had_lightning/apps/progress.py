"""Progress of the long commands on stderr: a tqdm bar on a terminal, else a plain line now and then.

A log file (no terminal) gets ``<what>: done/total unit (p %)`` at most every
``LOG_EVERY_S`` seconds, so a run of a few seconds prints nothing and one of hours shows
how far it is; stdout stays the command's result.
"""

from __future__ import annotations

import sys
import time

#: Seconds between two progress lines when stderr is not a terminal.
LOG_EVERY_S = 30.0


class Progress:
    """``update(n)`` as work gets done, ``close()`` at the end (or use it as a context manager)."""

    def __init__(self, total: int, desc: str, unit: str, enabled: bool = True):
        self.total, self.desc, self.unit, self.done = total, desc, unit, 0
        self.bar = None
        self.enabled = enabled
        self.last = time.monotonic()
        if enabled and sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc=desc, unit=unit, mininterval=1.0, leave=False)

    def update(self, count: int = 1) -> None:
        self.done += count
        if self.bar is not None:
            self.bar.update(count)
        elif self.enabled and time.monotonic() - self.last >= LOG_EVERY_S:
            self.last = time.monotonic()
            print(f"{self.desc}: {self.done}/{self.total} {self.unit}s ({100.0 * self.done / max(1, self.total):.1f} %)",
                  file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
