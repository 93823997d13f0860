"""SIGINT / SIGTERM during a training: immediate while collecting, deferred to the end of an
update or of the collector's start-up (its worker processes must exist to be shut down)."""

from __future__ import annotations

import signal
import sys
import threading
from typing import Any


class Interrupts:
    """``phase`` is set by the loop (``setup``, ``startup``, ``collect``, ``update``); in
    ``update`` and ``startup`` the first signal only sets :attr:`requested` (a second one stops
    at once); elsewhere a signal raises :class:`KeyboardInterrupt`."""

    def __init__(self) -> None:
        self.phase = "setup"
        self.requested = False
        self._old: dict[int, Any] = {}

    def install(self) -> None:
        if threading.current_thread() is not threading.main_thread():
            return
        for sig in (signal.SIGINT, signal.SIGTERM):
            self._old[sig] = signal.signal(sig, self._handle)

    def restore(self) -> None:
        for sig, handler in self._old.items():
            signal.signal(sig, handler)
        self._old.clear()

    def _handle(self, signum, frame) -> None:
        if self.phase not in ("update", "startup") or self.requested:
            raise KeyboardInterrupt
        self.requested = True
        print("\nsrbm: stopping after this update (a checkpoint follows); press Ctrl-C again to stop now, "
              "without saving", file=sys.stderr, flush=True)
