"""Jobs: one run each (fill a scene with a seed, settle, shake, sample), and what it gave.

    jobs = [Job(scene.replace(e_w=e), seed=s, duration=1000.0) for e in (0.3, 0.9) for s in range(4)]
    results = utube.sweeps.run_jobs(jobs)    # a local process pool, one worker per core

A job depends only on its own fields, so a pool, a cluster or a plain loop give the
same bits. With a ``path`` the run goes into its own run file with checkpoints
(``utube.io``): a job whose file holds its finished run is read back, not run again,
an interrupted one continues from its checkpoint, a failed one is reported again. The
late-time estimate of each run is ``utube.analysis.late``.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass

import numpy as np

from .. import io
from ..analysis.late import DEFAULT_WINDOW, Saturation, saturation
from ..scene import Scene
from ..series import TimeSeries
from ..simulation import Simulation, SimulationError
from ..timing import steps

__all__ = ["Job", "JobResult", "InvalidJob", "run_job", "failed_result", "invalid_result"]


@dataclass(frozen=True)
class Job:
    """One run: fill ``scene`` with ``seed``, settle, shake for ``duration`` (t0)
    sampling every ``sample_interval`` (t0). ``tags`` carry what the job stands for
    (e.g. ``(("d_t", 5.5),)``) into its result. The saturation estimate averages the
    last ``window`` fraction of the run, or its last ``window_time`` t0 when given.

    ``path``: the run file (utube.io) the job writes as it goes, with checkpoints. A
    job whose file holds a finished run of the same scene and seed is not run again
    (its result is read back); an interrupted one continues from its checkpoint; a
    failed one is reported as failed. Without ``path`` the run stays in memory."""

    scene: Scene
    seed: int
    duration: float
    sample_interval: float = 10.0
    window: float = DEFAULT_WINDOW
    tags: tuple = ()
    window_time: float | None = None
    path: str | None = None
    checkpoint_wall: float = 60.0

    def __post_init__(self):
        if not isinstance(self.scene, Scene):
            raise TypeError("Job.scene must be a utube.Scene")
        if not (isinstance(self.duration, (int, float)) and self.duration > 0):
            raise ValueError(f"Job.duration = {self.duration!r} is invalid: must be > 0")
        if not (0 < self.sample_interval <= self.duration):
            raise ValueError(
                f"Job.sample_interval = {self.sample_interval!r} is invalid: "
                f"must be > 0 and <= duration = {self.duration!r}"
            )
        dt = self.scene.dt
        steps(self.duration, dt, "Job.duration", positive=True)
        steps(self.sample_interval, dt, "Job.sample_interval", positive=True)
        if not (0 < self.window <= 1):
            raise ValueError(f"Job.window = {self.window!r} is invalid: must be in (0, 1]")
        if self.window_time is not None and not (0 < self.window_time <= self.duration):
            raise ValueError(
                f"Job.window_time = {self.window_time!r} is invalid: must be > 0 "
                f"and <= duration = {self.duration!r} (t0)"
            )

    @property
    def tag_dict(self) -> dict:
        return dict(self.tags)


@dataclass(frozen=True)
class JobResult:
    """What a job gave. ``status``: "complete", or "failed" (``error`` says why; the
    series holds what was sampled before, ``saturation`` is None when nothing was).
    ``kept``: a finished run found in the job's file and read back, not run again.
    ``wall_time``: seconds the run took (for a kept or resumed run, as its file
    recorded them). ``particle_steps``: grains times steps of shaking."""

    job: Job
    series: TimeSeries
    saturation: Saturation | None
    n_grains: int
    settle_time: float
    settle_converged: bool
    wall_time: float
    status: str = "complete"
    error: str | None = None
    kept: bool = False
    surface: Saturation | None = None

    @property
    def ok(self) -> bool:
        return self.status == "complete"

    @property
    def particle_steps(self) -> int:
        return int(self.n_grains) * steps(self.job.duration, self.job.scene.dt, "duration")


def _result(job: Job, series: TimeSeries, **fields) -> JobResult:
    """A JobResult with the late-time estimates of ``series`` (none for an empty one;
    no dy_surface estimate where it was not recorded)."""
    sat = surf = None
    if len(series):
        sat = saturation(series, job.window, job.window_time)
        if np.all(np.isfinite(series.dy_surface)):
            surf = saturation(series, job.window, job.window_time, observable="dy_surface")
    return JobResult(job=job, series=series, saturation=sat, surface=surf, **fields)


def run_job(job: Job) -> JobResult:
    """Run one job in this process (with ``job.path``: resumably, in its run file)."""
    if job.path is not None:
        return _run_job_file(job)
    start = time.perf_counter()
    sim = Simulation(job.scene, seed=job.seed)
    settled = sim.settle()
    series = sim.run(job.duration, sample_interval=job.sample_interval, progress=False)
    return _result(
        job,
        series,
        n_grains=sim.n_grains,
        settle_time=settled.time,
        settle_converged=settled.converged,
        wall_time=time.perf_counter() - start,
    )


_WALL_ATTR = "utube_wall_seconds"


def _file_result(
    job: Job, status: str, error: str | None = None, kept: bool = False, extra_wall: float = 0.0
) -> JobResult:
    """The result of a job as its run file holds it."""
    import h5py

    series = io.read_series(job.path)
    with h5py.File(job.path, "r", locking=False) as f:
        wall = float(f.attrs.get(_WALL_ATTR, 0.0)) + extra_wall
        settle_time = float(f.attrs.get("settle_time", math.nan))
        converged = bool(f.attrs.get("settle_converged", False))
        n = int(f["particles/all/diameter"].shape[0]) if "particles/all/diameter" in f else 0
    return _result(
        job,
        series,
        n_grains=n,
        settle_time=settle_time,
        settle_converged=converged,
        wall_time=wall,
        status=status,
        error=error,
        kept=kept,
    )


def _add_wall(path: str, seconds: float) -> float:
    """Add to the wall time a run file records (in place once the attribute exists, so
    that a kill at any moment leaves the file whole: ``files.set_attrs``). Returns the
    seconds it could not record: 0.0, or all of them when another process holds the
    file open (HDF5's lock: a reader that opened the finished run). The run itself is
    whole then, so the job is not failed for its bookkeeping: the result counts the
    time, and a warning says the file's record lacks it."""
    import warnings

    import h5py

    for wait in (0.05, 0.1, 0.2, 0.4, None):
        try:
            with h5py.File(path, "r", locking=False) as f:
                wall = float(f.attrs.get(_WALL_ATTR, 0.0))
            io.files.set_attrs(path, {_WALL_ATTR: np.float64(wall + seconds)})
            return 0.0
        except OSError as exc:
            if "open in another process" not in io.files.h5_reason(exc):
                raise
            if wait is not None:
                time.sleep(wait)
    warnings.warn(
        f"{path}: the run's wall time ({seconds:.3g} s this time) was not added to the "
        "file's record: another process holds the file open; the sweep's results count it",
        RuntimeWarning,
        stacklevel=2,
    )
    return seconds


def _check_same_run(job: Job, path: str) -> None:
    """A file found at a job's path must hold that job's run: same scene (but for the
    length), seed and sampling. Anything else is refused, never overwritten."""
    import h5py

    scene, seed = io.read_scene(path)
    diff = io.scene_difference(scene, job.scene)
    if diff is None and seed != job.seed:
        diff = f"seed = {seed} in the file, {job.seed} given"
    if diff is None:
        with h5py.File(path, "r", locking=False) as f:
            if "parameters/run" in f:
                got = float(f["parameters/run"].attrs["sample_interval"])
                if got != job.sample_interval:
                    diff = f"sample_interval = {got!r} in the file, {job.sample_interval!r} given"
                elif float(f["parameters/run"].attrs["duration"]) > job.duration:
                    diff = (
                        f"duration = {float(f['parameters/run'].attrs['duration'])!r} in the "
                        f"file, {job.duration!r} given"
                    )
    if diff is not None:
        raise io.RunFileError(
            f"{path} holds another run ({diff}); it is not overwritten: "
            "move it away or give the sweep another output folder"
        )


LOCK_WAIT = 20.0  # s: how long a job waits for a run file that another process holds


def _wait_until_free(path: str, seconds: float = LOCK_WAIT) -> None:
    """Wait until no other process holds the run file open for writing (HDF5's lock):
    a worker of a sweep killed a moment ago may still be dying (it stops within
    ``executor.PARENT_POLL`` of its parent). After ``seconds`` the file is still held,
    by a live process: a RunFileError says so (is another sweep running on it?)."""
    import h5py

    deadline = time.monotonic() + seconds
    while os.path.exists(path):
        try:
            with h5py.File(path, "r"):  # a shared lock: refused while a writer holds it
                return
        except OSError as exc:
            if "open in another process" not in io.files.h5_reason(exc):
                return  # not a lock: what is wrong with the file is found below
        if time.monotonic() > deadline:
            raise io.RunFileError(
                f"{path} is held open by another process for {seconds:g} s (another sweep "
                "running on these files?)"
            )
        time.sleep(0.1)


def _file_status(job: Job) -> tuple[str | None, float | None]:
    """The status of the run in a job's file (None: no file, or one to start afresh)
    and the duration it was asked for; a file holding another run is refused."""
    path = job.path
    status = None
    if os.path.exists(path):
        try:
            status = io.read_status(path)
        except (io.RunFileError, OSError, KeyError):
            status = None  # killed before its first flush: start it again
    if status is not None and status != "created":
        try:
            _check_same_run(job, path)
        except io.RunFileError as exc:
            if "stopped before its scene was written" not in str(
                exc
            ) and "with its scene" not in str(exc):
                raise
            status = None
    if status is None or status == "created":
        return None, None
    with _h5(path) as f:
        held = float(f["parameters/run"].attrs["duration"]) if "parameters/run" in f else None
    return status, held


def _finished_status(job: Job) -> str | None:
    """ "complete" or "failed" when the job's file holds its run finished (complete at the
    job's duration, or failed), else None; reads the file's status, not its series."""
    try:
        status, held = _file_status(job)
    except (io.RunFileError, OSError, ValueError):
        return None
    if (status == "complete" and held == job.duration) or status == "failed":
        return status
    return None


def is_finished(job: Job) -> bool:
    """Whether the job's file holds its run finished (what a sweep keeps, not runs)."""
    return _finished_status(job) is not None


def finished_result(job: Job) -> JobResult | None:
    """The job's result read from its file when the file holds it finished (complete at
    the job's duration, or failed), else None: nothing is run or written. For a report
    of the runs a sweep has finished so far (``utube sweep --report-only``)."""
    status = _finished_status(job)
    if status == "complete":
        return _file_result(job, "complete", kept=True)
    if status == "failed":
        return _file_result(job, "failed", error=io.read_error(job.path), kept=True)
    return None


def _run_job_file(job: Job) -> JobResult:
    path = job.path
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    start = time.perf_counter()
    try:
        _wait_until_free(path)
        status, held = _file_status(job)
        if status is not None:
            if status == "complete" and held == job.duration:
                return _file_result(job, "complete", kept=True)
            if status == "failed":
                return _file_result(job, "failed", error=io.read_error(path), kept=True)
            # interrupted, killed, or stopped while settling: resume (settling is redone)
            io.resume(path, job.duration, progress=False, checkpoint_wall=job.checkpoint_wall)
        else:
            io.new_run(
                path,
                job.scene,
                job.seed,
                job.duration,
                job.sample_interval,
                overwrite=True,
                checkpoint_wall=job.checkpoint_wall,
            )
        unrecorded = _add_wall(path, time.perf_counter() - start)
        return _file_result(job, "complete", extra_wall=unrecorded)
    except SimulationError as exc:
        unrecorded = _add_wall(path, time.perf_counter() - start)
        return _file_result(job, "failed", error=str(exc), extra_wall=unrecorded)
    except (io.RunFileError, OSError, ValueError) as exc:
        return failed_result(job, f"{type(exc).__name__}: {exc}")


def _h5(path):
    import h5py

    return h5py.File(path, "r", locking=False)


def failed_result(job: Job, error: str, status: str = "failed") -> JobResult:
    return JobResult(
        job=job,
        series=TimeSeries.empty(),
        saturation=None,
        n_grains=0,
        settle_time=math.nan,
        settle_converged=False,
        wall_time=0.0,
        status=status,
        error=error,
    )


@dataclass(frozen=True)
class InvalidJob:
    """A point of a sweep whose scene does not validate: reported, not run."""

    tags: tuple
    seed: int
    error: str

    @property
    def tag_dict(self) -> dict:
        return dict(self.tags)


def invalid_result(j: InvalidJob) -> JobResult:
    """The failed result that reports an invalid point (status "invalid")."""
    # A placeholder job to carry the tags and seed (its scene is not the point's).
    job = Job(Scene(), seed=j.seed, duration=1.0, sample_interval=1.0, tags=j.tags)
    return failed_result(job, f"invalid scene: {j.error}", status="invalid")
