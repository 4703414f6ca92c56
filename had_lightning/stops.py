"""Clean stops: SIGTERM and SIGINT unwind a long command instead of killing it mid-write.

Python's default SIGTERM ends the process at once: no ``finally`` runs, so the
temporary files a writer renames into place at the end (``*.partial``, a ``.parts``
folder, a take's ``.npz.`` temporary) stay behind. Inside :func:`clean_stops` the signal
raises :class:`Stopped` (a ``SystemExit``: no traceback, exit status 128 + the signal)
after one ``error:`` line, so every ``except BaseException`` / ``finally`` cleanup runs
on the way out.
"""

from __future__ import annotations

import signal
import sys
import threading
from contextlib import contextmanager
from typing import Iterator

#: The signals a command stops cleanly on.
STOP_SIGNALS = (signal.SIGTERM, signal.SIGINT)
#: Exit status of a process stopped by signal N, as a shell reports it.
SIGNAL_EXIT_BASE = 128


class Stopped(SystemExit):
    """Raised in the main thread by a stop signal; its code is 128 + the signal number."""

    def __init__(self, signum: int) -> None:
        super().__init__(SIGNAL_EXIT_BASE + signum)
        self.signum = signum


@contextmanager
def clean_stops(what: str) -> Iterator[None]:
    """Within the block, SIGTERM/SIGINT print ``error: stopped by SIGTERM: <what>`` and raise ``Stopped``.

    ``what`` says what happens to the partial outputs (the cleanups of the code inside
    make it true). Outside the main thread (where handlers cannot be set) it does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def stop(signum: int, frame) -> None:
        for sig in STOP_SIGNALS:  # a second signal during the cleanup must not cut it short
            signal.signal(sig, signal.SIG_IGN)
        print(f"error: stopped by {signal.Signals(signum).name}: {what}", file=sys.stderr, flush=True)
        raise Stopped(signum)

    previous = {sig: signal.signal(sig, stop) for sig in STOP_SIGNALS}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
