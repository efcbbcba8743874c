"""Durations in t0 turned into whole numbers of time steps, and the plan of a run.

Every duration a user gives (a run's length, a sampling or snapshot interval, a
checkpoint interval, a settling limit) goes through :func:`steps`, which refuses what
is not a finite number, is negative (or zero, where a positive interval is needed),
or is not a whole number of time steps dt, naming the argument and its value. A dt
derived from a fraction of the collision time is snapped to a whole fraction of t0
(:func:`snap_dt`), so that every duration in whole t0 (or hundredths of t0) is a whole
number of steps.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

__all__ = ["steps", "steps_near", "snap_dt", "SNAP_DIVISOR", "Grid", "plan"]


def steps(value, dt: float, name: str, *, positive: bool = False) -> int:
    """The number of time steps dt in the interval ``value`` (t0).

    ``value`` must be a real number (not a string or a bool), finite, >= 0 (> 0 and at
    least one step with ``positive``) and a whole number of steps to within 1e-9;
    ValueError naming ``name`` otherwise."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} = {value!r} is invalid: must be a number of t0")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name} = {value!r} is invalid: must be a finite number of t0")
    if v < 0 or (positive and v == 0):
        raise ValueError(
            f"{name} = {value!r} is invalid: must be " + ("> 0" if positive else ">= 0") + " t0"
        )
    n = int(round(v / dt))
    if abs(n * dt - v) > 1e-9 * max(v, dt):
        raise ValueError(f"{name} = {value!r} is not a whole number of time steps dt = {dt!r}")
    if positive and n < 1:
        raise ValueError(f"{name} = {value!r} is shorter than one time step dt = {dt!r}")
    return n


SNAP_DIVISOR = 100  # a snapped dt of 1e-3 t0 or less divides 1/100 t0


def snap_dt(dt_max: float) -> float:
    """The largest time step 1/k t0 not above ``dt_max`` (t0): for dt_max <= 1e-3 t0
    (every dt of the recommended accuracy for Table 1's contact laws) with k a whole
    multiple of ``SNAP_DIVISOR`` = 100, which shortens the step by less than 10 %;
    above, with k any whole number >= 1.

    Then every duration or interval in whole t0 (and, for the finer steps, in
    hundredths of t0) is a whole number of steps, so ``integrator.dt_over_tcol = 0.02``
    runs for 2000 t0 and samples every 0.01 t0 without a hand-picked dt. For the paper's
    law, dt_max = t_col/50 = 3.1416e-4 t0 gives k = 3200: dt = 3.125e-4 t0 =
    t_col/50.26, the dt the campaigns chose by hand."""
    if not (math.isfinite(dt_max) and dt_max > 0):
        raise ValueError(f"dt_max = {dt_max!r} is invalid: must be a finite number > 0 (t0)")
    x = 1.0 / dt_max
    step = SNAP_DIVISOR if x >= 10 * SNAP_DIVISOR else 1
    # the last bits of x may put a whole multiple just above it: 1e-9 of slack
    k = step * math.ceil(x / step * (1.0 - 1e-12) - 1e-9)
    return 1.0 / max(step, k)


def steps_near(value: float, dt: float, minimum: int = 0) -> int:
    """The whole number of steps nearest to ``value`` t0 (at least ``minimum``), for
    limits that need not fall on a step (settling's check interval and time limits)
    and for choosing an interval that does (``steps_near(x, dt) * dt``)."""
    return max(int(minimum), int(round(float(value) / dt)))


@dataclass(frozen=True)
class Grid:
    """When things happen in a run, in steps. ``start``: the step of the first sample;
    samples every ``sample``, snapshots every ``snapshot`` (0: only at the start and
    the end) and checkpoints every ``checkpoint`` (0: by wall time only), all counted
    from ``start``; the run ends at ``end``."""

    start: int
    sample: int
    snapshot: int
    end: int
    checkpoint: int = 0

    def _next(self, step: int, every: int) -> int:
        if every == 0:
            return self.end
        return min(self.start + ((step - self.start) // every + 1) * every, self.end)

    def next_sample(self, step: int) -> int:
        return self._next(step, self.sample)

    def next_snapshot(self, step: int) -> int:
        return self._next(step, self.snapshot)

    def next_checkpoint(self, step: int) -> int | None:
        return None if self.checkpoint == 0 else self._next(step, self.checkpoint)


def plan(
    dt: float,
    start_step: int,
    duration,
    sample_interval,
    snapshot_interval=None,
    checkpoint_every=None,
    names: dict | None = None,
) -> Grid:
    """The Grid of a run of ``duration`` t0 from ``start_step``, every interval
    checked by :func:`steps` before any work starts (``names``: how the caller calls
    each argument, for the messages)."""
    names = {
        "duration": "duration",
        "sample_interval": "sample_interval",
        "snapshot_interval": "snapshot_interval",
        "checkpoint_every": "checkpoint_every",
        **(names or {}),
    }
    n_total = steps(duration, dt, names["duration"])
    n_sample = steps(sample_interval, dt, names["sample_interval"], positive=True)
    n_snap = (
        0
        if snapshot_interval is None
        else steps(snapshot_interval, dt, names["snapshot_interval"], positive=True)
    )
    n_ckpt = (
        0
        if checkpoint_every is None
        else steps(checkpoint_every, dt, names["checkpoint_every"], positive=True)
    )
    return Grid(
        start=start_step,
        sample=n_sample,
        snapshot=n_snap,
        end=start_step + n_total,
        checkpoint=n_ckpt,
    )
