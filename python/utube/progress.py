"""Chunking of long runs (the progress bar is a writer: utube.writers.ProgressWriter).

A run advances the engine in chunks of a fraction of a second of wall time: short
enough that the bar moves, a Ctrl-C is answered and buffered rows reach the disk
promptly, long enough that the Python round trip between chunks costs nothing.
"""

from __future__ import annotations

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
