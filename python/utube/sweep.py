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
|Delta y_sat| over its runs (SPEC 3: accumulation happens in either arm); its error is
the standard error of that mean over the runs (one run: the run's own error). For a
run too short to saturate the same number is simply the late-time mean |Delta y|;
note that |mean| of pure noise is biased above zero by about its standard error.
"""

from __future__ import annotations

import csv
import math
import os
import time
from dataclasses import dataclass, field
from typing import Iterable, Sequence

import numpy as np

from .scene import Scene
from .series import TimeSeries

__all__ = ["Job", "JobResult", "Saturation", "Ensemble", "saturation", "ensemble", "run_job",
           "run_jobs", "write_results", "read_results", "load_results", "DEFAULT_WINDOW"]

DEFAULT_WINDOW = 0.2


@dataclass(frozen=True)
class Job:
    """One run: fill ``scene`` with ``seed``, settle, shake for ``duration`` (t0)
    sampling every ``sample_interval`` (t0). ``tags`` carry what the job stands for
    (e.g. ``(("d_t", 5.5),)``) into its result."""

    scene: Scene
    seed: int
    duration: float
    sample_interval: float = 10.0
    window: float = DEFAULT_WINDOW
    tags: tuple = ()

    def __post_init__(self):
        if not isinstance(self.scene, Scene):
            raise TypeError("Job.scene must be a utube.Scene")
        if not (self.duration > 0):
            raise ValueError(f"Job.duration = {self.duration!r} is invalid: must be > 0")
        if not (0 < self.sample_interval <= self.duration):
            raise ValueError(f"Job.sample_interval = {self.sample_interval!r} is invalid: "
                             f"must be > 0 and <= duration = {self.duration!r}")
        if not (0 < self.window <= 1):
            raise ValueError(f"Job.window = {self.window!r} is invalid: must be in (0, 1]")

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


def saturation(series, window: float = DEFAULT_WINDOW) -> Saturation:
    """The saturation estimate of one run: mean Delta y over its last ``window``
    fraction of time (see the module docstring)."""
    from .fits import statistical_inefficiency

    if not (0 < window <= 1):
        raise ValueError(f"window = {window!r} is invalid: must be in (0, 1]")
    t, dy = np.asarray(series.t, dtype=float), np.asarray(series.dy, dtype=float)
    if len(t) == 0:
        raise ValueError("saturation of an empty series")
    t_from = t[-1] - window * (t[-1] - t[0])
    sel = t >= t_from - 1e-9 * max(1.0, abs(t_from))
    x = dy[sel]
    g = statistical_inefficiency(x)
    err = math.sqrt(g * float(np.var(x, ddof=1)) / len(x)) if len(x) > 1 else float("nan")
    return Saturation(value=float(np.mean(x)), stderr=err, t_from=float(t[sel][0]),
                      t_to=float(t[-1]), n=int(len(x)), inefficiency=g)


@dataclass(frozen=True)
class JobResult:
    job: Job
    series: TimeSeries
    saturation: Saturation
    n_grains: int
    settle_time: float
    settle_converged: bool
    wall_time: float


@dataclass(frozen=True)
class Ensemble:
    """|Delta y_sat| averaged over the runs of one point."""

    mean: float
    stderr: float
    std: float
    n: int
    values: tuple = field(default=())  # signed per-run estimates


def ensemble(results: Sequence[JobResult]) -> Ensemble:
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
    return Ensemble(mean=float(mags.mean()), stderr=err, std=std, n=len(mags),
                    values=tuple(float(v) for v in signed))


def run_job(job: Job) -> JobResult:
    """Run one job in this process."""
    from .simulation import Simulation

    start = time.perf_counter()
    sim = Simulation(job.scene, seed=job.seed)
    settled = sim.settle()
    series = sim.run(job.duration, sample_interval=job.sample_interval, progress=False)
    return JobResult(job=job, series=series, saturation=saturation(series, job.window),
                     n_grains=sim.n_grains, settle_time=settled.time,
                     settle_converged=settled.converged,
                     wall_time=time.perf_counter() - start)


def default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def run_jobs(jobs: Iterable[Job], workers: int | None = None, scheduler=None,
             progress: bool = False) -> list[JobResult]:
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
SUMMARY_COLUMNS = ("value", "runs", "dy_sat_mean_abs", "dy_sat_stderr", "dy_sat_std",
                   "dy_sat_signed", "n_grains", "duration", "window_from")
RUNS_COLUMNS = ("run", "value", "seed", "n_grains", "duration", "dy_sat", "dy_sat_stderr",
                "window_from", "window_to", "dy_initial", "dy_final", "settle_time",
                "settle_converged", "wall_time")


def group_by_value(results: Sequence[JobResult], parameter: str) -> list[tuple[float, list[JobResult]]]:
    """Results grouped by their ``parameter`` tag, in order of first appearance."""
    groups: dict[float, list[JobResult]] = {}
    for r in results:
        tags = r.job.tag_dict
        if parameter not in tags:
            raise ValueError(f"job has no tag {parameter!r} (its tags: {sorted(tags)})")
        groups.setdefault(float(tags[parameter]), []).append(r)
    return list(groups.items())


def write_results(results: Sequence[JobResult], directory: str | os.PathLike, parameter: str,
                  spec_text: str | None = None, basename: str = "") -> dict[str, str]:
    """Write a sweep's results into ``directory``: ``summary.csv`` (one row per value
    of ``parameter``), ``runs.csv`` (one row per run) and ``series.h5`` (every run's
    time series with its scene and seed; layout in docs/sweeps.md). ``basename``
    prefixes the file names. Returns the paths written."""
    import h5py

    from . import __version__

    os.makedirs(directory, exist_ok=True)
    pre = f"{basename}_" if basename else ""
    paths = {k: os.path.join(os.fspath(directory), f"{pre}{k}.{ext}")
             for k, ext in (("summary", "csv"), ("runs", "csv"), ("series", "h5"))}
    groups = group_by_value(results, parameter)
    with open(paths["summary"], "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow((parameter,) + SUMMARY_COLUMNS[1:])
        for value, rs in groups:
            e = ensemble(rs)
            w.writerow([repr(value), e.n, repr(e.mean), repr(e.stderr), repr(e.std),
                        " ".join(repr(v) for v in e.values),
                        " ".join(str(r.n_grains) for r in rs),
                        repr(rs[0].job.duration), repr(rs[0].saturation.t_from)])
    with open(paths["runs"], "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(("run", parameter) + RUNS_COLUMNS[2:])
        for k, r in enumerate(results):
            s = r.saturation
            w.writerow([k, repr(float(r.job.tag_dict[parameter])), r.job.seed, r.n_grains,
                        repr(r.job.duration), repr(s.value), repr(s.stderr), repr(s.t_from),
                        repr(s.t_to), repr(float(r.series.dy[0])), repr(float(r.series.dy[-1])),
                        repr(r.settle_time),
                        int(r.settle_converged), f"{r.wall_time:.3f}"])
    with h5py.File(paths["series"], "w") as f:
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
            g.attrs.update({
                "value": float(r.job.tag_dict[parameter]), "seed": r.job.seed,
                "duration": r.job.duration, "sample_interval": r.job.sample_interval,
                "window": r.job.window, "n_grains": r.n_grains, "dy_sat": s.value,
                "dy_sat_stderr": s.stderr, "window_from": s.t_from,
                "settle_time": r.settle_time, "settle_converged": r.settle_converged,
                "wall_time": r.wall_time, "scene": r.job.scene.to_toml(),
                "tags": repr(r.job.tags),
            })
    return paths


def load_results(path: str | os.PathLike) -> list[JobResult]:
    """The runs of a ``series.h5`` as JobResults (their jobs rebuilt from the stored
    scene, seed, duration, sampling, window and tags), e.g. to re-plot a figure."""
    import ast

    out = []
    for rec in read_results(path):
        job = Job(rec["scene"], seed=int(rec["seed"]), duration=float(rec["duration"]),
                  sample_interval=float(rec["sample_interval"]), window=float(rec["window"]),
                  tags=ast.literal_eval(rec["tags"]))
        out.append(JobResult(job=job, series=rec["series"],
                             saturation=saturation(rec["series"], job.window),
                             n_grains=int(rec["n_grains"]), settle_time=float(rec["settle_time"]),
                             settle_converged=bool(rec["settle_converged"]),
                             wall_time=float(rec["wall_time"])))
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
            rec["series"] = TimeSeries(**{name: g[name][()] for name in
                                          ("t", "dy", "n_left", "n_right", "kinetic_energy")})
            out.append(rec)
    return out


# ---- sweep files --------------------------------------------------------------------------
SPEC_KEYS = ("base", "parameter", "values", "seeds", "duration", "sample_interval", "window",
             "output", "workers", "scheduler", "outer_width")


@dataclass(frozen=True)
class SweepSpec:
    """A sweep read from TOML (docs/sweeps.md): the ``base`` scene, the swept
    ``parameter`` and its ``values``, ``seeds`` per point, run ``duration`` and
    ``sample_interval`` (t0), saturation ``window``, ``output`` folder, and where to
    run (``workers``, ``scheduler``)."""

    base: Scene
    base_name: str
    parameter: str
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

    def scene_for(self, value) -> Scene:
        return _point_scene(self.base, self.parameter, value, self.outer_width)

    def jobs(self) -> list[Job]:
        return [Job(self.scene_for(v), seed=s, duration=self.duration,
                    sample_interval=self.sample_interval, window=self.window,
                    tags=((self.parameter, float(v)),))
                for v in self.values for s in self.seeds]


def _point_scene(base: Scene, parameter: str, value, outer_width: str) -> Scene:
    from .scene import SceneError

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


def load_spec(path: str | os.PathLike) -> SweepSpec:
    """Read and check a sweep TOML file; every scene of the sweep is built (and so
    validated) here, before anything runs. Relative paths are relative to the file."""
    import sys

    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover
        import tomli as tomllib
    from . import scenes
    from .scene import SceneError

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
    for key in ("base", "parameter", "values"):
        if key not in data:
            raise SceneError(f"{path}: {key} is missing (the required keys are base, parameter, values)")
    base_name = data["base"]
    if not isinstance(base_name, str):
        fail("base", base_name, "must be a preset name (" + ", ".join(scenes.PRESETS)
             + ") or the path of a scene TOML file")
    if base_name in scenes.PRESETS:
        base = scenes.paper(base_name)
    else:
        scene_path = os.path.join(here, base_name)
        if not os.path.exists(scene_path):
            fail("base", base_name, "must be a preset name (" + ", ".join(scenes.PRESETS)
                 + ") or the path of an existing scene TOML file")
        base = Scene.from_toml(scene_path)
    parameter = data["parameter"]
    if not isinstance(parameter, str) or not parameter:
        fail("parameter", parameter, "must be a scene field name such as 'd_t' or 'walls.e_w'")
    values = data["values"]
    if (not isinstance(values, list) or not values
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)):
        fail("values", values, "must be a non-empty list of numbers")
    if len(set(values)) != len(values):
        fail("values", values, "must not repeat a value")
    seeds = data.get("seeds", 1)
    if isinstance(seeds, int) and not isinstance(seeds, bool):
        if seeds < 1:
            fail("seeds", seeds, "must be a count >= 1 or a list of seeds")
        seeds = tuple(range(seeds))
    elif isinstance(seeds, list) and seeds and all(isinstance(s, int) and s >= 0 for s in seeds):
        seeds = tuple(seeds)
    else:
        fail("seeds", seeds, "must be a count >= 1 or a non-empty list of integers >= 0")
    duration = data.get("duration", base.output.duration)
    interval = data.get("sample_interval", base.output.sample_interval)
    window = data.get("window", DEFAULT_WINDOW)
    for key, v, ok, allowed in (("duration", duration, lambda x: x > 0, "must be > 0 (t0)"),
                                ("sample_interval", interval, lambda x: 0 < x <= duration,
                                 "must be > 0 and <= duration (t0)"),
                                ("window", window, lambda x: 0 < x <= 1, "must be in (0, 1]")):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not ok(v):
            fail(key, v, allowed)
    workers = data.get("workers")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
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
    spec = SweepSpec(base=base, base_name=base_name, parameter=parameter,
                     values=tuple(values), seeds=seeds, duration=float(duration),
                     sample_interval=float(interval), window=float(window),
                     output=os.path.join(here, output), workers=workers, scheduler=scheduler,
                     outer_width=outer, text=raw.decode("utf-8"))
    for v in spec.values:
        spec.scene_for(v)
    return spec
