"""Ensembles and parameter sweeps: many (scene, seed, duration) runs in parallel.

    jobs = [Job(scene.replace(e_w=e), seed=s, duration=1000.0) for e in (0.3, 0.9) for s in range(4)]
    results = run_jobs(jobs)                 # local process pool, one worker per core
    results = run_jobs(jobs, scheduler="tcp://10.0.0.5:8786")   # a Dask cluster

Each job fills its scene with its seed, settles it (``Simulation.settle``), shakes it
for ``duration`` and returns its TimeSeries and a saturation estimate. A job depends
only on its own fields, so a pool, a cluster or a plain loop give the same bits.

Saturation estimate (our choice; the paper does not say how it averaged): the mean of
the signed Delta y over the last ``window`` fraction of the run (default the last
fifth, i.e. t >= 24000 t0 of a 30000 t0 run, after the paper's "saturated by
t = 23400 t0"), with the standard error of that mean corrected for the correlation of
successive samples (``utube.fits.statistical_inefficiency``). An ensemble averages
abs(Delta y_sat) over its runs (docs/model.md: accumulation happens in either arm); its error is
the standard error of that mean over the runs (one run: the run's own error). For a
run too short to saturate the same number is simply the late-time mean abs(Delta y);
note that abs(mean) of pure noise is biased above zero by about its standard error.
"""

from __future__ import annotations

import csv
import math
import os
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from . import files
from .scene import Scene, SceneError
from .series import TimeSeries

__all__ = [
    "Job",
    "JobResult",
    "Saturation",
    "Ensemble",
    "saturation",
    "ensemble",
    "run_job",
    "run_jobs",
    "write_results",
    "read_results",
    "load_results",
    "DEFAULT_WINDOW",
    "Variant",
    "SweepSpec",
    "InvalidJob",
    "load_spec",
]

DEFAULT_WINDOW = 0.2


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
        from . import timing

        if not (isinstance(self.duration, (int, float)) and self.duration > 0):
            raise ValueError(f"Job.duration = {self.duration!r} is invalid: must be > 0")
        if not (0 < self.sample_interval <= self.duration):
            raise ValueError(
                f"Job.sample_interval = {self.sample_interval!r} is invalid: "
                f"must be > 0 and <= duration = {self.duration!r}"
            )
        dt = self.scene.dt
        timing.steps(self.duration, dt, "Job.duration", positive=True)
        timing.steps(self.sample_interval, dt, "Job.sample_interval", positive=True)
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
class Saturation:
    """Mean signed Delta y (d) over [t_from, t_to] with its standard error."""

    value: float
    stderr: float
    t_from: float
    t_to: float
    n: int
    inefficiency: float

    @property
    def magnitude(self) -> float:
        return abs(self.value)


def saturation(
    series, window: float = DEFAULT_WINDOW, window_time: float | None = None, observable: str = "dy"
) -> Saturation:
    """The saturation estimate of one run: mean Delta y over its last ``window``
    fraction of time, or over its last ``window_time`` t0 when given (see the module
    docstring). ``observable``: ``"dy"`` (centres of mass) or ``"dy_surface"``."""
    from .fits import statistical_inefficiency

    if not (0 < window <= 1):
        raise ValueError(f"window = {window!r} is invalid: must be in (0, 1]")
    if observable not in ("dy", "dy_surface"):
        raise ValueError(f"observable = {observable!r} is invalid: must be 'dy' or 'dy_surface'")
    t, dy = np.asarray(series.t, dtype=float), np.asarray(getattr(series, observable), dtype=float)
    if len(t) == 0:
        raise ValueError("saturation of an empty series")
    if window_time is not None:
        t_from = t[-1] - window_time
    else:
        t_from = t[-1] - window * (t[-1] - t[0])
    sel = t >= t_from - 1e-9 * max(1.0, abs(t_from))
    x = dy[sel]
    g = statistical_inefficiency(x)
    err = math.sqrt(g * float(np.var(x, ddof=1)) / len(x)) if len(x) > 1 else float("nan")
    return Saturation(
        value=float(np.mean(x)),
        stderr=err,
        t_from=float(t[sel][0]),
        t_to=float(t[-1]),
        n=int(len(x)),
        inefficiency=g,
    )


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
        from .timing import steps

        return int(self.n_grains) * steps(self.job.duration, self.job.scene.dt, "duration")


@dataclass(frozen=True)
class Ensemble:
    """abs(Delta y_sat) averaged over the runs of one point."""

    mean: float
    stderr: float
    std: float
    n: int
    values: tuple = field(default=())  # signed per-run estimates


def ensemble(results: Sequence[JobResult]) -> Ensemble:
    """abs(Delta y_sat) averaged over the runs of one point (d), with the standard error
    over the runs (one run: its own error) and the signed per-run values."""
    if not results:
        raise ValueError("ensemble of no runs")
    signed = np.array([r.saturation.value for r in results])
    mags = np.abs(signed)
    if len(mags) > 1:
        std = float(np.std(mags, ddof=1))
        err = std / math.sqrt(len(mags))
    else:
        std = float("nan")
        err = results[0].saturation.stderr
    return Ensemble(
        mean=float(mags.mean()),
        stderr=err,
        std=std,
        n=len(mags),
        values=tuple(float(v) for v in signed),
    )


def _estimates(job: Job, series: TimeSeries):
    if len(series) == 0:
        return None, None
    sat = saturation(series, job.window, job.window_time)
    surf = (
        saturation(series, job.window, job.window_time, observable="dy_surface")
        if np.all(np.isfinite(series.dy_surface))
        else None
    )
    return sat, surf


def run_job(job: Job) -> JobResult:
    """Run one job in this process (with ``job.path``: resumably, in its run file)."""
    from .simulation import Simulation

    if job.path is not None:
        return _run_job_file(job)
    start = time.perf_counter()
    sim = Simulation(job.scene, seed=job.seed)
    settled = sim.settle()
    series = sim.run(job.duration, sample_interval=job.sample_interval, progress=False)
    sat, surf = _estimates(job, series)
    return JobResult(
        job=job,
        series=series,
        saturation=sat,
        surface=surf,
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

    from . import io

    series = io.read_series(job.path)
    with h5py.File(job.path, "r", locking=False) as f:
        wall = float(f.attrs.get(_WALL_ATTR, 0.0)) + extra_wall
        settle_time = float(f.attrs.get("settle_time", math.nan))
        converged = bool(f.attrs.get("settle_converged", False))
        n = int(f["particles/all/diameter"].shape[0]) if "particles/all/diameter" in f else 0
    sat, surf = _estimates(job, series)
    return JobResult(
        job=job,
        series=series,
        saturation=sat,
        surface=surf,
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
            files.set_attrs(path, {_WALL_ATTR: np.float64(wall + seconds)})
            return 0.0
        except OSError as exc:
            if "open in another process" not in files.h5_reason(exc):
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

    from . import io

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


def _run_job_file(job: Job) -> JobResult:
    from . import io
    from .simulation import SimulationError

    path = job.path
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    start = time.perf_counter()
    try:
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
        if status is not None and status != "created":
            with _h5(path) as f:
                held = (
                    float(f["parameters/run"].attrs["duration"]) if "parameters/run" in f else None
                )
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
        return _failed_result(job, f"{type(exc).__name__}: {exc}")


def _h5(path):
    import h5py

    return h5py.File(path, "r", locking=False)


def _failed_result(job: Job, error: str, status: str = "failed") -> JobResult:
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


def default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def run_jobs(
    jobs: Iterable[Job], workers: int | None = None, scheduler=None, progress: bool = False
) -> list[JobResult]:
    """Run jobs and return their results in the order of ``jobs``.

    ``workers``: local processes (default: one per available core; 1 runs the jobs
    one after the other in this process). ``scheduler``: run on Dask instead, given a
    ``dask.distributed.Client`` or a scheduler address such as ``"tcp://host:8786"``
    (needs ``pip install "dask[distributed]"``). ``progress``: a tqdm bar of finished
    jobs on a terminal.
    """
    jobs = list(jobs)
    for j in jobs:
        if not isinstance(j, Job):
            raise TypeError(f"run_jobs takes utube.sweep.Job objects, got {type(j).__name__}")
    if not jobs:
        return []
    if scheduler is not None:
        return _run_dask(jobs, scheduler, progress)
    if workers is None:
        workers = default_workers()
    if not isinstance(workers, (int, np.integer)) or workers < 1:
        raise ValueError(f"workers = {workers!r} is invalid: must be an integer >= 1")
    workers = min(int(workers), len(jobs))
    bar = _bar(len(jobs), progress)
    results: list[JobResult | None] = [None] * len(jobs)
    try:
        if workers == 1:
            for i, j in enumerate(jobs):
                results[i] = run_job(j)
                _tick(bar)
            return results  # type: ignore[return-value]
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor, as_completed

        # spawn, not fork: the parent may hold threads (matplotlib, tqdm, a notebook
        # kernel) and forking a threaded process can deadlock; a worker costs one import.
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
            futures = {pool.submit(run_job, j): i for i, j in enumerate(jobs)}
            for fut in as_completed(futures):
                results[futures[fut]] = fut.result()
                _tick(bar)
        return results  # type: ignore[return-value]
    finally:
        if bar is not None:
            bar.close()


def _run_dask(jobs: list[Job], scheduler, progress: bool) -> list[JobResult]:
    try:
        from dask.distributed import Client, as_completed
    except ImportError:
        raise RuntimeError('scheduler= needs Dask: pip install "dask[distributed]"') from None
    own = not isinstance(scheduler, Client)
    client = Client(scheduler) if own else scheduler
    bar = _bar(len(jobs), progress)
    try:
        # pure=False: two equal jobs are still two runs (Dask would merge them otherwise).
        futures = client.map(run_job, jobs, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        results: list[JobResult | None] = [None] * len(jobs)
        for fut in as_completed(futures):
            results[index[fut.key]] = fut.result()
            _tick(bar)
        return results  # type: ignore[return-value]
    finally:
        if bar is not None:
            bar.close()
        if own:
            client.close()


def _bar(total: int, progress: bool):
    if not progress:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=total, unit="run", disable=None, desc="utube runs")


def _tick(bar) -> None:
    if bar is not None:
        bar.update(1)


# ---- output ------------------------------------------------------------------------------
SUMMARY_COLUMNS = (
    "value",
    "runs",
    "dy_sat_mean_abs",
    "dy_sat_stderr",
    "dy_sat_std",
    "dy_sat_signed",
    "n_grains",
    "duration",
    "window_from",
)
RUNS_COLUMNS = (
    "run",
    "value",
    "seed",
    "n_grains",
    "duration",
    "dy_sat",
    "dy_sat_stderr",
    "window_from",
    "window_to",
    "dy_initial",
    "dy_final",
    "settle_time",
    "settle_converged",
    "wall_time",
)


def group_by_value(
    results: Sequence[JobResult], parameter: str
) -> list[tuple[float, list[JobResult]]]:
    """Results grouped by their ``parameter`` tag, in order of first appearance."""
    groups: dict[float, list[JobResult]] = {}
    for r in results:
        tags = r.job.tag_dict
        if parameter not in tags:
            raise ValueError(f"job has no tag {parameter!r} (its tags: {sorted(tags)})")
        groups.setdefault(float(tags[parameter]), []).append(r)
    return list(groups.items())


def write_results(
    results: Sequence[JobResult],
    directory: str | os.PathLike,
    parameter: str,
    spec_text: str | None = None,
    basename: str = "",
) -> dict[str, str]:
    """Write a sweep's results into ``directory``: ``summary.csv`` (one row per value
    of ``parameter``), ``runs.csv`` (one row per run) and ``series.h5`` (every run's
    time series with its scene and seed; layout in docs/sweeps.md). ``basename``
    prefixes the file names. Returns the paths written."""

    from . import __version__

    os.makedirs(directory, exist_ok=True)
    pre = f"{basename}_" if basename else ""
    paths = {
        k: os.path.join(os.fspath(directory), f"{pre}{k}.{ext}")
        for k, ext in (("summary", "csv"), ("runs", "csv"), ("series", "h5"))
    }
    groups = group_by_value(results, parameter)
    with files.replacing(paths["summary"]) as fh:
        w = csv.writer(fh)
        w.writerow((parameter,) + SUMMARY_COLUMNS[1:])
        for value, rs in groups:
            e = ensemble(rs)
            w.writerow(
                [
                    repr(value),
                    e.n,
                    repr(e.mean),
                    repr(e.stderr),
                    repr(e.std),
                    " ".join(repr(v) for v in e.values),
                    " ".join(str(r.n_grains) for r in rs),
                    repr(rs[0].job.duration),
                    repr(rs[0].saturation.t_from),
                ]
            )
    with files.replacing(paths["runs"]) as fh:
        w = csv.writer(fh)
        w.writerow(("run", parameter) + RUNS_COLUMNS[2:])
        for k, r in enumerate(results):
            s = r.saturation
            w.writerow(
                [
                    k,
                    repr(float(r.job.tag_dict[parameter])),
                    r.job.seed,
                    r.n_grains,
                    repr(r.job.duration),
                    repr(s.value),
                    repr(s.stderr),
                    repr(s.t_from),
                    repr(s.t_to),
                    repr(float(r.series.dy[0])),
                    repr(float(r.series.dy[-1])),
                    repr(r.settle_time),
                    int(r.settle_converged),
                    f"{r.wall_time:.3f}",
                ]
            )

    def write(f):
        f.attrs["utube_version"] = __version__
        f.attrs["parameter"] = parameter
        f.attrs["created"] = time.strftime("%Y-%m-%dT%H:%M:%S%z")
        if spec_text is not None:
            f.attrs["sweep"] = spec_text
        runs = f.create_group("runs")
        width = max(3, len(str(len(results) - 1)))
        for k, r in enumerate(results):
            g = runs.create_group(f"{k:0{width}d}")
            for name, arr in r.series.to_dict().items():
                g.create_dataset(name, data=arr)
            s = r.saturation
            g.attrs.update(
                {
                    "value": float(r.job.tag_dict[parameter]),
                    "seed": r.job.seed,
                    "duration": r.job.duration,
                    "sample_interval": r.job.sample_interval,
                    "window": r.job.window,
                    "n_grains": r.n_grains,
                    "dy_sat": s.value,
                    "dy_sat_stderr": s.stderr,
                    "window_from": s.t_from,
                    "settle_time": r.settle_time,
                    "settle_converged": r.settle_converged,
                    "wall_time": r.wall_time,
                    "scene": r.job.scene.to_toml(),
                    "tags": repr(r.job.tags),
                }
            )

    files.atomic_h5(paths["series"], write)
    return paths


def load_results(path: str | os.PathLike) -> list[JobResult]:
    """The runs of a ``series.h5`` as JobResults (their jobs rebuilt from the stored
    scene, seed, duration, sampling, window and tags), e.g. to re-plot a figure."""
    import ast

    out = []
    for rec in read_results(path):
        job = Job(
            rec["scene"],
            seed=int(rec["seed"]),
            duration=float(rec["duration"]),
            sample_interval=float(rec["sample_interval"]),
            window=float(rec["window"]),
            tags=ast.literal_eval(rec["tags"]),
        )
        out.append(
            JobResult(
                job=job,
                series=rec["series"],
                saturation=saturation(rec["series"], job.window),
                n_grains=int(rec["n_grains"]),
                settle_time=float(rec["settle_time"]),
                settle_converged=bool(rec["settle_converged"]),
                wall_time=float(rec["wall_time"]),
            )
        )
    return out


def read_results(path: str | os.PathLike) -> list[dict]:
    """The runs of a ``series.h5`` written by :func:`write_results`: one dict per run
    with its attributes, ``series`` (a TimeSeries) and ``scene`` (a Scene)."""
    import h5py

    out = []
    with h5py.File(path, "r") as f:
        for key in sorted(f["runs"]):
            g = f["runs"][key]
            rec = {k: (v.item() if hasattr(v, "item") else v) for k, v in g.attrs.items()}
            rec["scene"] = Scene.from_toml(rec["scene"])
            rec["series"] = TimeSeries(
                **{
                    name: g[name][()]
                    for name in ("t", "dy", "n_left", "n_right", "kinetic_energy", "dy_surface")
                    if name in g
                }
            )
            out.append(rec)
    return out


# ---- sweep files --------------------------------------------------------------------------
SPEC_KEYS = (
    "base",
    "parameter",
    "values",
    "seeds",
    "duration",
    "sample_interval",
    "window",
    "window_time",
    "output",
    "prefix",
    "runs",
    "workers",
    "scheduler",
    "outer_width",
    "scene",
    "variants",
    "description",
    "checkpoint_wall",
)
_NAME_CHARS = set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-")


@dataclass(frozen=True)
class Variant:
    """A named reading: a set of scene changes ``{section: {field: value}}`` applied to
    the base scene (after the sweep's common ``scene`` changes)."""

    name: str
    changes: dict
    description: str = ""

    @property
    def changes_text(self) -> str:
        """The changes as one line of TOML-like text: ``walls.model = "soft"; ...``."""
        parts = []
        for section, fields_ in self.changes.items():
            for key, value in fields_.items():
                v = (
                    f'"{value}"'
                    if isinstance(value, str)
                    else repr(value).lower()
                    if isinstance(value, bool)
                    else repr(value)
                )
                parts.append(f"{section}.{key} = {v}")
        return "; ".join(parts) if parts else "(none)"


@dataclass(frozen=True)
class SweepSpec:
    """A sweep read from TOML (docs/sweeps.md): the ``base`` scene with the common
    ``scene`` changes, the ``variants`` (named readings; one unnamed "base" variant
    when the file has none) crossed with the swept ``parameter``'s ``values`` (if
    any) and the ``seeds``; run ``duration`` and ``sample_interval`` (t0); the
    saturation window (``window`` fraction or ``window_time`` t0); where results go
    (``output``, file-name ``prefix``, run files under ``runs``); where to run
    (``workers``, ``scheduler``)."""

    base: Scene
    base_name: str
    parameter: str | None
    values: tuple
    seeds: tuple
    duration: float
    sample_interval: float
    window: float
    output: str
    workers: int | None
    scheduler: str | None
    outer_width: str
    text: str = ""
    variants: tuple = ()
    window_time: float | None = None
    prefix: str = ""
    runs: str = ""
    description: str = ""
    common: dict = field(default_factory=dict)
    runs_explicit: bool = False
    checkpoint_wall: float = 60.0

    def with_output(self, output: str) -> SweepSpec:
        """The same sweep writing into ``output`` (its run files too, unless the file
        named a ``runs`` folder of its own)."""
        import dataclasses

        runs = self.runs if self.runs_explicit else os.path.join(output, "runs")
        return dataclasses.replace(self, output=output, runs=runs)

    @property
    def named_variants(self) -> bool:
        """True when the file lists readings (otherwise one implicit "base" variant)."""
        return bool(self.variants) and self.variants[0].name != ""

    def _variants(self) -> tuple:
        return self.variants or (Variant("", {}),)

    def scene_for(self, value=None, variant: Variant | None = None) -> Scene:
        scene = self.base
        if variant is not None and variant.changes:
            try:
                scene = scene.replace(**variant.changes)
            except (SceneError, TypeError) as exc:
                raise SceneError(f"variant {variant.name!r}: {exc}") from None
        if self.parameter is None:
            return scene
        return _point_scene(scene, self.parameter, value, self.outer_width)

    def points(self) -> list[tuple]:
        """(variant, value) of every point, in file order (value None without a
        parameter)."""
        values = self.values if self.parameter is not None else (None,)
        return [(v, x) for v in self._variants() for x in values]

    def run_path(self, variant: Variant, value, seed: int) -> str:
        parts = [self.runs]
        if variant.name:
            parts.append(variant.name)
        if self.parameter is not None:
            parts.append(f"{self.parameter}={value!r}")
        parts.append(f"seed{seed}.h5")
        return os.path.join(*parts)

    def jobs(self, files: bool = False) -> list[Job]:
        """Every valid job, in order (variants, then values, then seeds). ``files``:
        each job writes its run file under ``runs`` (resumable)."""
        return [j for j in self.job_table(files) if isinstance(j, Job)]

    def job_table(self, files: bool = True) -> list:
        """Every (variant, value, seed) of the sweep, in order: a Job, or for a variant
        whose scene does not validate, an ``InvalidJob`` with the reason."""
        out = []
        for variant, value in self.points():
            tags = (("variant", variant.name),)
            if self.parameter is not None:
                tags += ((self.parameter, float(value)),)
            try:
                scene = self.scene_for(value, variant)
            except SceneError as exc:
                out += [InvalidJob(tags=tags, seed=s, error=str(exc)) for s in self.seeds]
                continue
            for s in self.seeds:
                out.append(
                    Job(
                        scene,
                        seed=s,
                        duration=self.duration,
                        sample_interval=self.sample_interval,
                        window=self.window,
                        window_time=self.window_time,
                        tags=tags,
                        path=self.run_path(variant, value, s) if files else None,
                        checkpoint_wall=self.checkpoint_wall,
                    )
                )
        return out


@dataclass(frozen=True)
class InvalidJob:
    """A point of a sweep whose scene does not validate: reported, not run."""

    tags: tuple
    seed: int
    error: str

    @property
    def tag_dict(self) -> dict:
        return dict(self.tags)


def _point_scene(base: Scene, parameter: str, value, outer_width: str) -> Scene:
    if "." in parameter:
        section, name = parameter.split(".", 1)
        change = {section: {name: value}}
    else:
        change = {parameter: value}
    if outer_width == "paper":
        from .scenes import outer_width as lx

        change = {"container": {"d_t": float(value), "L_x": lx(float(value))}}
    try:
        return base.replace(**change)
    except SceneError as exc:
        raise SceneError(f"{parameter} = {value!r}: {exc}") from None


def _changes_table(path: str, where: str, table) -> dict:
    """A table of scene changes {section: {field: value}} (checked for shape here; the
    fields themselves are checked when the scene is built)."""
    if not isinstance(table, dict):
        raise SceneError(f"{path}: {where} must be a table of scene sections")
    out = {}
    for section, fields_ in table.items():
        if not isinstance(fields_, dict):
            raise SceneError(
                f"{path}: {where}.{section} must be a table of fields "
                f'(e.g. {where}.walls = {{ model = "soft" }})'
            )
        out[section] = dict(fields_)
    return out


def load_spec(path: str | os.PathLike) -> SweepSpec:
    """Read and check a sweep TOML file; every scene of the sweep is built (and so
    validated) here, before anything runs: a bad key, value or common change is an
    error; a variant whose scene does not validate is kept as an invalid point
    (reported in the summary, the rest still runs). Relative paths are relative to
    the file."""
    import sys

    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover
        import tomli as tomllib
    from . import scenes

    path = os.fspath(path)
    with open(path, "rb") as fh:
        raw = fh.read()
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{path}: not valid TOML: {exc}") from None
    here = os.path.dirname(os.path.abspath(path))

    def fail(key, value, allowed):
        raise SceneError(f"{path}: {key} = {value!r} is invalid: {allowed}")

    for key in data:
        if key not in SPEC_KEYS:
            raise SceneError(f"{path}: unknown key {key!r}; the keys are " + ", ".join(SPEC_KEYS))
    required = ("base",) if "variants" in data else ("base", "parameter", "values")
    for key in required:
        if key not in data:
            raise SceneError(
                f"{path}: {key} is missing (the required keys are " + ", ".join(required) + ")"
            )
    if ("parameter" in data) != ("values" in data):
        raise SceneError(f"{path}: parameter and values go together")
    base_name = data["base"]
    if not isinstance(base_name, str):
        fail(
            "base",
            base_name,
            "must be a preset name ("
            + ", ".join(scenes.names())
            + ") or the path of a scene TOML file",
        )
    if base_name in scenes.names():
        base = scenes.get(base_name)
    else:
        scene_path = os.path.join(here, base_name)
        if not os.path.exists(scene_path):
            fail(
                "base",
                base_name,
                "must be a preset name ("
                + ", ".join(scenes.names())
                + ") or the path of an existing scene TOML file",
            )
        base = Scene.from_toml(scene_path)
    common = _changes_table(path, "scene", data.get("scene", {}))
    if common:
        try:
            base = base.replace(**common)
        except (SceneError, TypeError) as exc:
            raise SceneError(f"{path}: [scene]: {exc}") from None
    parameter = data.get("parameter")
    values = data.get("values", [])
    if parameter is not None:
        if not isinstance(parameter, str) or not parameter:
            fail("parameter", parameter, "must be a scene field name such as 'd_t' or 'walls.e_w'")
        if (
            not isinstance(values, list)
            or not values
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
        ):
            fail("values", values, "must be a non-empty list of numbers")
        if len(set(values)) != len(values):
            fail("values", values, "must not repeat a value")
    variants = []
    table = data.get("variants")
    if table is not None:
        if not isinstance(table, dict) or not table:
            fail("variants", table, "must be a table of named readings, [variants.NAME]")
        for name, body in table.items():
            if not name or not set(name) <= _NAME_CHARS:
                fail(
                    f"variants.{name}",
                    name,
                    "a variant's name may hold letters, digits, "
                    "'_' and '-' only (it names a folder of run files; a '.' would nest TOML "
                    "tables)",
                )
            if not isinstance(body, dict):
                fail(f"variants.{name}", body, "must be a table of scene changes")
            body = dict(body)
            desc = body.pop("description", "")
            if not isinstance(desc, str):
                fail(f"variants.{name}.description", desc, "must be a string")
            variants.append(Variant(name, _changes_table(path, f"variants.{name}", body), desc))
    seeds = data.get("seeds", 1)
    if isinstance(seeds, int) and not isinstance(seeds, bool):
        if seeds < 1:
            fail("seeds", seeds, "must be a count >= 1 or a list of seeds")
        seeds = tuple(range(seeds))
    elif isinstance(seeds, list) and seeds and all(isinstance(s, int) and s >= 0 for s in seeds):
        if len(set(seeds)) != len(seeds):
            fail("seeds", seeds, "must not repeat a seed")
        seeds = tuple(seeds)
    else:
        fail("seeds", seeds, "must be a count >= 1 or a non-empty list of integers >= 0")
    duration = data.get("duration", base.output.duration)
    interval = data.get("sample_interval", base.output.sample_interval)
    window = data.get("window", DEFAULT_WINDOW)
    window_time = data.get("window_time")
    for key, v, ok, allowed in (
        ("duration", duration, lambda x: x > 0, "must be > 0 (t0)"),
        (
            "sample_interval",
            interval,
            lambda x: 0 < x <= duration,
            "must be > 0 and <= duration (t0)",
        ),
        ("window", window, lambda x: 0 < x <= 1, "must be in (0, 1]"),
    ):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not ok(v):
            fail(key, v, allowed)
    if window_time is not None and (
        isinstance(window_time, bool)
        or not isinstance(window_time, (int, float))
        or not 0 < window_time <= duration
    ):
        fail("window_time", window_time, "must be > 0 and <= duration (t0)")
    workers = data.get("workers")
    if workers is not None and (
        isinstance(workers, bool) or not isinstance(workers, int) or workers < 1
    ):
        fail("workers", workers, "must be an integer >= 1")
    scheduler = data.get("scheduler")
    if scheduler is not None and not isinstance(scheduler, str):
        fail("scheduler", scheduler, "must be a Dask scheduler address such as 'tcp://host:8786'")
    outer = data.get("outer_width", "keep")
    if outer not in ("keep", "paper"):
        fail("outer_width", outer, "must be 'keep' or 'paper'")
    if outer == "paper" and parameter not in ("d_t", "container.d_t"):
        fail("outer_width", outer, "'paper' needs parameter = 'd_t'")
    stem = os.path.splitext(os.path.basename(path))[0]
    output = data.get("output", f"{stem}-results")
    if not isinstance(output, str) or not output:
        fail("output", output, "must be a folder path")
    output = os.path.normpath(os.path.join(here, output))
    prefix = data.get("prefix", "")
    if not isinstance(prefix, str) or not set(prefix) <= _NAME_CHARS:
        fail("prefix", prefix, "must be a file-name prefix (letters, digits, '_', '-')")
    runs = data.get("runs")
    if runs is not None and (not isinstance(runs, str) or not runs):
        fail("runs", runs, "must be a folder path")
    runs_explicit = runs is not None
    runs = (
        os.path.join(output, "runs") if runs is None else os.path.normpath(os.path.join(here, runs))
    )
    description = data.get("description", "")
    if not isinstance(description, str):
        fail("description", description, "must be a string")
    ckpt = data.get("checkpoint_wall", 60.0)
    if isinstance(ckpt, bool) or not isinstance(ckpt, (int, float)) or not ckpt > 0:
        fail(
            "checkpoint_wall",
            ckpt,
            "must be > 0 (seconds of wall time between a run's checkpoints)",
        )
    spec = SweepSpec(
        base=base,
        base_name=base_name,
        parameter=parameter,
        values=tuple(values),
        seeds=seeds,
        duration=float(duration),
        sample_interval=float(interval),
        window=float(window),
        output=output,
        workers=workers,
        scheduler=scheduler,
        outer_width=outer,
        text=raw.decode("utf-8"),
        variants=tuple(variants),
        window_time=None if window_time is None else float(window_time),
        prefix=prefix,
        runs=runs,
        description=description,
        common=common,
        runs_explicit=runs_explicit,
        checkpoint_wall=float(ckpt),
    )
    if parameter is not None:
        for v in spec.values:  # the swept values themselves must be valid on the base
            _point_scene(spec.base, parameter, v, outer)
    table = spec.job_table(files=False)
    if not any(isinstance(j, Job) for j in table):
        raise SceneError(
            f"{path}: no point of the sweep has a valid scene: " + next(j.error for j in table)
        )
    return spec
