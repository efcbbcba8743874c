"""Progress of a sweep in grain-steps of shaking, read from the run files themselves.

The files are flushed every half second, so the same bar works for a local pool, Dask
or MPI, as long as they are on a filesystem this process sees (docs/sweeps.md).
"""

from __future__ import annotations

import math
import os
import sys
import time

from ..timing import steps
from .jobs import Job, JobResult

__all__ = ["Progress", "grains_of"]


def grains_of(scene) -> int:
    """N of a scene's fill (cheap: the lattice, no engine)."""
    import numpy as np

    from ..fill import make_fill

    return len(make_fill(scene, np.random.default_rng(0)).positions)


class Progress:
    """Progress of a sweep in grain-steps of shaking: a tqdm bar on a terminal, one
    line per finished run (and a status line every ``line_every`` s) otherwise."""

    def __init__(self, jobs: list, enabled: bool, stream=None, line_every: float = 300.0):
        self.jobs = jobs
        self.stream = stream or sys.stdout
        self.enabled = enabled
        cache: dict = {}
        self.total = {}
        for k, j in enumerate(jobs):
            if isinstance(j, Job):
                key = (j.scene.container, j.scene.grains)
                if key not in cache:
                    cache[key] = grains_of(j.scene)
                self.total[k] = cache[key] * steps(j.duration, j.scene.dt, "duration")
        self.grand = sum(self.total.values())
        self.done_steps: dict[int, int] = {}
        self.finished: dict[int, JobResult] = {}
        self.line_every = line_every
        self._last_line = time.monotonic()
        self.start = time.monotonic()
        self.bar = None
        self.tty = enabled and hasattr(self.stream, "isatty") and self.stream.isatty()
        if self.tty:
            from tqdm.auto import tqdm

            self.bar = tqdm(
                total=self.grand,
                unit=" grain-steps",
                unit_scale=True,
                desc="utube sweep",
                dynamic_ncols=True,
                file=self.stream,
            )

    def _counts(self) -> tuple[int, int, int, int]:
        done = sum(1 for r in self.finished.values() if r.ok)
        failed = sum(1 for r in self.finished.values() if not r.ok)
        kept = sum(1 for r in self.finished.values() if r.kept)
        running = sum(1 for k in self.done_steps if k not in self.finished)
        return done, running, failed, kept

    def poll(self) -> None:
        """Read how far each unfinished run's file has got. The files are opened
        without HDF5's file lock: a reader's lock would stop a worker from reopening
        its file to resume it."""
        import h5py

        for k, j in enumerate(self.jobs):
            if k in self.finished or not isinstance(j, Job) or j.path is None:
                continue
            if not os.path.exists(j.path):
                continue
            try:
                with h5py.File(j.path, "r", locking=False) as f:
                    # the datasets are laid out for the whole run: the counted rows
                    rows = int(f["observables"].attrs.get("utube_rows", 0))
                    times = f["observables/delta_y/time"]
                    last = float(times[rows - 1]) if rows else 0.0
            except Exception:  # a file being created, settling or cut short: look later
                continue
            if math.isfinite(last):
                self.done_steps[k] = int(min(1.0, last / j.duration) * self.total[k])
        self._show()

    def finish(self, k: int, result: JobResult) -> None:
        self.finished[k] = result
        self.done_steps[k] = self.total.get(k, 0)
        if self.enabled and not self.tty:
            j = self.jobs[k]
            tags = dict(j.tags)
            name = tags.get("variant") or "base"
            extra = "".join(f", {key} = {v:g}" for key, v in tags.items() if key != "variant")
            if result.ok:
                sat = result.saturation
                what = (
                    f"complete{' (kept)' if result.kept else ''}, late Delta y = "
                    f"{sat.value:+.3f} ± {sat.stderr:.3f} d"
                    if sat
                    else "complete"
                )
            else:
                what = f"FAILED: {result.error}"
            n_done = len(self.finished)
            print(
                f"[{n_done}/{len(self.jobs)}] {name}{extra}, seed {j.seed}: {what} "
                f"({result.wall_time:.0f} s)",
                file=self.stream,
                flush=True,
            )
        self._show()

    def _show(self) -> None:
        done_steps = sum(self.done_steps.values())
        done, running, failed, kept = self._counts()
        if self.bar is not None:
            self.bar.set_postfix_str(
                f"runs {done} done ({kept} kept), {running} running, {failed} failed", refresh=False
            )
            self.bar.update(done_steps - self.bar.n)
        elif self.enabled and time.monotonic() - self._last_line >= self.line_every:
            self._last_line = time.monotonic()
            elapsed = time.monotonic() - self.start
            frac = done_steps / self.grand if self.grand else 1.0
            rate = done_steps / elapsed if elapsed > 0 else 0.0
            eta = (
                f"{(self.grand - done_steps) / rate / 60:.0f} min left"
                if rate > 0
                else "time left unknown"
            )
            print(
                f"utube sweep: {100 * frac:.1f} % of {self.grand:.3g} grain-steps "
                f"({rate:.3g}/s); runs {done} done, {running} running, {failed} failed; "
                f"{elapsed / 60:.1f} min, {eta}",
                file=self.stream,
                flush=True,
            )

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None
