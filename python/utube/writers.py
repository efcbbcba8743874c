"""Writers: what ``Simulation.run`` hands its samples, snapshots and checkpoint
moments to (HOOMD-blue's writers are the model).

``Simulation.run`` is the one time loop of the package. It steps the engine in chunks
of a fraction of a second and, at the moments a run's plan (``utube.timing.Grid``)
says, calls each writer:

    begin(sim, info)        once, before the first step (info: a RunInfo)
    sample(sim, row)        every sample_interval (row: a Sample), also at the start
    snapshot(sim)           every snapshot_interval (writers with ``snapshots = True``)
    checkpoint(sim)         every checkpoint interval, and when a wall-time one is due
    tick(sim)               after every chunk (flush buffers, move a progress bar)
    end(sim, status)        once: "complete", "interrupted" or "failed"

The in-memory series (``SeriesWriter``), the progress bar (``ProgressWriter``) and the
HDF5 run file (``utube.io.RunFile``) are writers; a user's own (a custom observable, a
live plot) subclasses :class:`Writer` and is passed as ``sim.run(..., writers=[w])``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .series import TimeSeries

__all__ = ["Writer", "Sample", "RunInfo", "SeriesWriter", "ProgressWriter"]


class Sample(NamedTuple):
    """One sample of a run: the engine's step counter, t (t0), Delta y (d), the grains
    in each arm, the kinetic energy (m0 g d, tube frame) and dy_surface (d)."""

    step: int
    t: float
    dy: float
    n_left: int
    n_right: int
    kinetic_energy: float
    dy_surface: float


@dataclass(frozen=True)
class RunInfo:
    """What a run is about to do: its plan in steps, the time of its start (t0, the
    run's t = 0 for a resumed one), its length and intervals (t0), and whether it
    continues an earlier one (then the first sample is not taken again)."""

    grid: object
    t_start: float
    duration: float
    sample_interval: float
    snapshot_interval: float | None
    resumed: bool = False


class Writer:
    """Base class of the writers (module docstring). Every method does nothing."""

    #: True: the run loop stops at snapshot moments for this writer.
    snapshots = False
    #: True: the run loop turns SIGINT/SIGTERM into a clean stop with a checkpoint.
    handles_signals = False
    #: Seconds of wall time between checkpoints (None: only at steps the plan names).
    checkpoint_wall: float | None = None

    def begin(self, sim, info: RunInfo) -> None:
        pass

    def sample(self, sim, row: Sample) -> None:
        pass

    def snapshot(self, sim) -> None:
        pass

    def checkpoint(self, sim) -> None:
        pass

    def tick(self, sim) -> None:
        pass

    def end(self, sim, status: str, error: BaseException | None = None) -> None:
        pass


class SeriesWriter(Writer):
    """Keeps the samples in memory; ``series`` is them as a TimeSeries."""

    def __init__(self):
        self.rows: list[Sample] = []

    def sample(self, sim, row: Sample) -> None:
        self.rows.append(row)

    @property
    def series(self) -> TimeSeries:
        return rows_to_series(self.rows)


def rows_to_series(rows) -> TimeSeries:
    if not rows:
        return TimeSeries.empty()
    c = list(zip(*rows))
    return TimeSeries(
        t=np.array(c[1], dtype=float),
        dy=np.array(c[2], dtype=float),
        n_left=np.array(c[3], dtype=np.int64),
        n_right=np.array(c[4], dtype=np.int64),
        kinetic_energy=np.array(c[5], dtype=float),
        dy_surface=np.array(c[6], dtype=float),
    )


def wall_words(seconds: float) -> str:
    """A wall time as a reader takes it in: "40 s", "3.5 min", "2.1 h"."""
    if seconds < 100:
        return f"{seconds:.0f} s"
    if seconds < 6000:
        return f"{seconds / 60:.1f} min"
    return f"{seconds / 3600:.1f} h"


class ProgressWriter(Writer):
    """A tqdm bar over simulated time: t0 done of the total, elapsed and remaining wall
    time, steps per second and the current Delta y. ``enabled=False`` gives no bar;
    ``enabled=True`` still lets tqdm switch itself off when stderr is not a terminal.

    Without a terminal (the bar off, ``enabled=True``) a long run is not silent: once
    ``LOG_AFTER`` s of wall time have shown its pace, a run expected to take more than
    ``LONG`` s says so on ``stream`` (default stderr, the bar's) in one line, with the
    expected wall time, and says when it ends in another."""

    LOG_AFTER = 2.0  # s of wall time whose pace gives the expected duration
    LONG = 10.0  # s: runs expected to take longer are announced

    def __init__(self, enabled: bool, desc: str = "utube", stream=None):
        self.enabled = enabled
        self.desc = desc
        self.stream = stream
        self.bar = None
        self._rate = math.nan
        self._last = (time.perf_counter(), 0)
        self._dy = math.nan
        self._log = False
        self._decided = self._announced = False

    def begin(self, sim, info: RunInfo) -> None:
        self.t_start = info.t_start
        self._last = (time.perf_counter(), sim.step_count)
        total = info.duration
        self.total = total
        self._log = False
        self._decided = self._announced = False
        if not self.enabled or total <= 0:
            return
        from tqdm.auto import tqdm

        self.bar = tqdm(
            total=total,
            initial=min(sim.t - info.t_start, total),
            unit="t0",
            disable=None,
            desc=self.desc,
            dynamic_ncols=True,
            bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} t0 "
            "[{elapsed}<{remaining}{postfix}]",
        )
        if self.bar.disable:  # no terminal: a line at the start and one at the end
            self.bar = None
            self._log = True
            self._began = (time.perf_counter(), sim.t)
            self._n = sim.n_grains

    def _print(self, text: str) -> None:
        import sys

        print(f"{self.desc}: {text}", file=self.stream or sys.stderr, flush=True)

    def sample(self, sim, row: Sample) -> None:
        self._dy = row.dy

    def tick(self, sim) -> None:
        now, step = time.perf_counter(), sim.step_count
        wall, k = now - self._last[0], step - self._last[1]
        self._last = (now, step)
        if self._log and not self._decided:
            spent, done = now - self._began[0], sim.t - self._began[1]
            if spent >= self.LOG_AFTER and done > 0:
                left = self.t_start + self.total - sim.t
                expected = spent + left * spent / done
                self._decided = True
                if expected > self.LONG:
                    self._announced = True
                    self._print(
                        f"shaking {self.total:g} t0 ({self._n} grains), expected to take "
                        f"about {wall_words(expected)} (the pace of its first "
                        f"{spent:.0f} s; no terminal, so no bar: a line when it ends)"
                    )
        if self.bar is None:
            return
        if k > 0 and wall > 0:
            rate = k / wall
            self._rate = rate if math.isnan(self._rate) else 0.9 * self._rate + 0.1 * rate
        self.bar.set_postfix_str(f"{self._rate:.3g} steps/s, dy = {self._dy:+.2f} d", refresh=False)
        self.bar.update(min(sim.t - self.t_start, self.bar.total) - self.bar.n)

    def end(self, sim, status: str, error=None) -> None:
        if self._log and self._announced:
            spent = time.perf_counter() - self._began[0]
            self._print(
                f"{status} at t = {sim.t:.6g} t0 after {wall_words(spent)}"
                + (f", Delta y = {self._dy:+.3f} d" if math.isfinite(self._dy) else "")
            )
        self._log = False
        if self.bar is not None:
            self.bar.close()
            self.bar = None
