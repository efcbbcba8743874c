"""Progress reporting and chunking of long runs.

A run advances the engine in chunks of a fraction of a second of wall time: short
enough that the bar moves, a Ctrl-C is answered and buffered rows reach the disk
promptly, long enough that the Python round trip between chunks costs nothing.
"""

from __future__ import annotations

import math
import time

# Wall time one chunk of native steps aims at (s). The native step releases the
# GIL, so Python sees a signal only when a chunk returns: this is the latency of
# Ctrl-C and of the progress bar.
CHUNK_WALL = 0.2


class Chunker:
    """Chooses how many steps the next native call takes, from the measured rate."""

    def __init__(self, target_wall: float = CHUNK_WALL, first: int = 100):
        self.target_wall = target_wall
        self.size = first

    def next(self, limit: int) -> int:
        return max(1, min(self.size, limit))

    def record(self, steps: int, wall: float) -> None:
        if steps <= 0:
            return
        if wall <= 0:
            self.size = min(self.size * 4, 1 << 24)
            return
        rate = steps / wall
        # Grow at most 4x per chunk so that one fast, nearly empty chunk (grains in
        # free flight) cannot commit the next one to seconds of dense contacts.
        self.size = max(1, min(int(rate * self.target_wall), self.size * 4))


class Progress:
    """A tqdm bar over simulated time: t0 done of the total, elapsed and remaining
    wall time, steps per second and the current Delta y. ``enabled=False`` gives no
    bar; ``enabled=True`` still lets tqdm switch itself off when stderr is not a
    terminal (``disable=None``)."""

    def __init__(self, duration: float, enabled: bool, initial: float = 0.0, desc: str = "utube"):
        self.bar = None
        self._rate = math.nan
        self._t_last = time.perf_counter()
        if not enabled or duration <= 0:
            return
        from tqdm.auto import tqdm

        self.bar = tqdm(
            total=duration,
            initial=initial,
            unit="t0",
            disable=None,
            desc=desc,
            dynamic_ncols=True,
            bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} t0 "
            "[{elapsed}<{remaining}{postfix}]",
        )

    def update(self, done: float, steps: int, dy: float) -> None:
        """``done``: simulated time since the start of the run (t0); ``steps``: steps
        taken since the last update."""
        now = time.perf_counter()
        wall = now - self._t_last
        self._t_last = now
        if self.bar is None:
            return
        if steps > 0 and wall > 0:
            rate = steps / wall
            self._rate = rate if math.isnan(self._rate) else 0.9 * self._rate + 0.1 * rate
        self.bar.set_postfix_str(f"{self._rate:.3g} steps/s, dy = {dy:+.2f} d", refresh=False)
        self.bar.update(min(done, self.bar.total) - self.bar.n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None
