"""What runs cost on this machine: one estimate for every ``--dry-run``.

The speed is measured here, on the scene itself (``measured_rate``: its fill shaken
for about half a second of wall time on one core), not assumed from another CPU;
only where a scene cannot be measured (it does not build) does the estimate fall back
to the fixed ``FALLBACK_NS_PER_GRAIN_STEP``, and says so. ``utube figure --dry-run``,
``utube sweep --dry-run`` and ``utube campaign --dry-run`` all price their runs with
``rate_of`` and print the time with ``format_core_time``.

``work_left(jobs)`` gives a sweep's cost per reading (rows in the order of the jobs,
each with its job indices), for ``utube sweep --dry-run`` and ``utube campaign
--dry-run`` to print, or to order otherwise.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

__all__ = [
    "FALLBACK_NS_PER_GRAIN_STEP",
    "Rate",
    "ReadingCost",
    "measured_rate",
    "rate_of",
    "format_core_time",
    "work_left",
    "expected",
]

# The fixed fallback, used only where a scene cannot be measured here: one core of the
# AMD EPYC (Zen 3) of BENCHMARKS.md in a two-worker sweep of the paper's U-tube,
# 2026-12-17 (7.5e7 grain-steps/s for both).
FALLBACK_NS_PER_GRAIN_STEP = 27.0


def measured_rate(scene, seconds: float = 0.5) -> float:
    """Particle-steps per second of ``scene`` on this machine: its fill, shaken for
    about ``seconds`` of wall time after a short warm-up (one core)."""
    from ..simulation import Simulation

    sim = Simulation(scene, seed=0)
    sim.step(200)  # lists built, forces in place
    n, wall = 200, 0.0
    while wall < seconds:
        n *= 2
        t = time.perf_counter()
        sim.step(n)
        wall = time.perf_counter() - t
    return n * sim.n_grains / wall


@dataclass(frozen=True)
class Rate:
    """Grain-steps per second of one core, and whether it was measured here."""

    per_second: float
    measured: bool
    note: str = ""

    def describe(self, scene: str = "the scene") -> str:
        """The speed in words: measured (on ``scene``) or the fixed fallback, and why."""
        if self.measured:
            return (
                f"{self.per_second:.3g} grain-steps/s, measured here just now (a short "
                f"shaken window of {scene}, one core)"
            )
        return (
            f"the fixed fallback of {FALLBACK_NS_PER_GRAIN_STEP:g} ns per grain-step (one AMD "
            f"EPYC Zen 3 core of BENCHMARKS.md), not measured here: {self.note}"
        )


def rate_of(scene, seconds: float = 0.5, cache: dict | None = None) -> Rate:
    """The speed of ``scene`` here (``measured_rate``), or the fixed fallback, named as
    such, when the scene cannot be measured. ``cache``: a dict that keeps the rate of
    each scene already measured (keyed by its TOML)."""
    key = None
    if cache is not None:
        try:
            key = scene.to_toml()
        except Exception:
            key = None
        if key is not None and key in cache:
            return cache[key]
    try:
        rate = Rate(measured_rate(scene, seconds), True)
    except Exception as exc:  # noqa: BLE001 - any failure to measure falls back, said
        rate = Rate(1e9 / FALLBACK_NS_PER_GRAIN_STEP, False, f"{type(exc).__name__}: {exc}")
    if key is not None:
        cache[key] = rate
    return rate


def format_core_time(seconds: float) -> str:
    """A core time in words a reader takes in: seconds below 2 minutes, minutes below
    2 hours, hours above ("40 core-seconds", "12 core-minutes", "3.4 core-hours")."""
    if seconds < 120:
        return f"{seconds:.2g} core-seconds" if seconds < 10 else f"{seconds:.0f} core-seconds"
    if seconds < 7200:
        return f"{seconds / 60:.0f} core-minutes"
    return f"{seconds / 3600:.3g} core-hours"


@dataclass
class ReadingCost:
    """One reading of a sweep (a variant, and the value of its parameter): its runs,
    how many are finished, the grain-steps of shaking left, the speed they run at and
    the core time they take. ``jobs``: the indices of its runs in the job table."""

    reading: str
    runs: int = 0
    finished: int = 0
    grain_steps_left: float = 0.0
    rate: Rate | None = None
    jobs: list = field(default_factory=list)
    left: dict = field(default_factory=dict)  # job index -> its grain-steps left

    @property
    def seconds(self) -> float:
        if not self.grain_steps_left:
            return 0.0
        return self.grain_steps_left / self.rate.per_second


def work_left(jobs, *, measure: bool = True, seconds: float = 0.5) -> list[ReadingCost]:
    """Per reading of a sweep's job table (invalid points left out): its runs finished
    of all, and the grain-steps of shaking left (an unfinished run's file counts what it
    has done), priced at the speed measured here on the reading's first unfinished run's
    scene (``rate_of``; ``measure=False``: the fixed fallback). Reads each run file's
    status only, never its series. Rows in the order of the jobs."""
    from .jobs import InvalidJob, is_finished
    from .progress import Progress

    bar = Progress(jobs, enabled=False)
    bar.poll()
    table: dict[str, ReadingCost] = {}
    first: dict[str, object] = {}
    for k, j in enumerate(jobs):
        if isinstance(j, InvalidJob):
            continue
        name = dict(j.tags).get("variant") or "base"
        name += "".join(f" {key} = {v:g}" for key, v in j.tags if key != "variant")
        row = table.setdefault(name, ReadingCost(name))
        row.runs += 1
        row.jobs.append(k)
        if is_finished(j):  # its status only: a dry run reads no series
            row.finished += 1
        else:
            row.left[k] = bar.total[k] - bar.done_steps.get(k, 0)
            row.grain_steps_left += row.left[k]
            first.setdefault(name, j.scene)
    cache: dict = {}
    fallback = Rate(1e9 / FALLBACK_NS_PER_GRAIN_STEP, False, "measure=False")
    for name, row in table.items():
        if name in first:
            row.rate = rate_of(first[name], seconds, cache) if measure else fallback
    return list(table.values())


@dataclass
class Round:
    """One round of a breadth-first sweep (``executor.breadth_first``): the r-th seed of
    every reading, with the runs of it left and the core time they take."""

    index: int
    seeds: tuple
    runs_left: int = 0
    seconds: float = 0.0


def rounds(rows: list[ReadingCost], jobs) -> list[Round]:
    """The rounds of seeds a sweep runs in, in order, from ``work_left``'s rows: round r
    holds the r-th run of every reading (runs of a reading are in seed order)."""
    out: dict[int, Round] = {}
    for row in rows:
        for r, k in enumerate(row.jobs):
            rd = out.setdefault(r, Round(r + 1, ()))
            if jobs[k].seed not in rd.seeds:
                rd.seeds += (jobs[k].seed,)
            if k in row.left:
                rd.runs_left += 1
                rd.seconds += row.left[k] / row.rate.per_second
    return [out[r] for r in sorted(out)]


def expected(jobs, workers: int | None = None) -> str | None:
    """What a sweep's runs left will take, in one phrase for a start line without a
    terminal: the grain-steps left, the wall time on ``workers`` (default one per
    core) and the core time at the speed measured here on the first run left's scene.
    None when nothing is left."""
    from ..writers import wall_words
    from .executor import default_workers
    from .jobs import InvalidJob, is_finished

    rows = work_left(jobs, measure=False)
    left = sum(r.grain_steps_left for r in rows)
    todo = [j for j in jobs if not isinstance(j, InvalidJob) and not is_finished(j)]
    if not left or not todo:
        return None
    rate = rate_of(todo[0].scene)
    w = max(1, min(workers or default_workers(), len(todo)))
    core = left / rate.per_second
    return (
        f"{left:.3g} grain-steps to run, expected to take about {wall_words(core / w)} on "
        f"{w} worker(s) ({format_core_time(core)} at {rate.describe(_FIRST)})"
    )


_FIRST = "the first run's scene"
