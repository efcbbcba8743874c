"""Clean stops: SIGINT and SIGTERM become a request the run loop answers between
chunks, so that no write is cut in half (``Simulation.run`` with a run file)."""

from __future__ import annotations

import signal
import threading

__all__ = ["StopOnSignal", "RunInterrupted"]


class RunInterrupted(KeyboardInterrupt):
    """A run stopped cleanly by SIGINT (Ctrl-C) or SIGTERM: its file is flushed and a
    checkpoint is written, so ``utube.io.resume(path)`` continues it."""

    def __init__(self, path: str, t: float, step: int, signum: int, checkpoint: str = ""):
        self.path, self.t, self.step, self.signum = path, t, step, signum
        name = signal.Signals(signum).name
        super().__init__(
            f"stopped by {name} at t = {t:.6g} t0 (step {step}); "
            f"checkpoint written to {checkpoint or path}"
        )


class StopOnSignal:
    """Turns SIGINT and SIGTERM into a request (``signum``) that the run loop answers at
    the end of the current chunk. A second Ctrl-C raises KeyboardInterrupt at once (the
    file then holds what was flushed). Only in the main thread (elsewhere signals
    cannot be caught); a no-op when ``enabled`` is false."""

    def __init__(self, enabled: bool = True):
        self.enabled = enabled
        self.signum: int | None = None
        self._old: dict = {}

    def __enter__(self):
        if self.enabled and threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum, frame):
        if self.signum is not None and signum == signal.SIGINT:
            raise KeyboardInterrupt
        self.signum = signum

    def __exit__(self, *exc):
        for sig, old in self._old.items():
            signal.signal(sig, old)
        self._old.clear()
