"""Runs into files, and resuming them (``utube run``, sweeps).

``run_to_file`` is ``Simulation.run`` with a run file as one of its writers.
``resume`` continues a run file from its checkpoint at any moment of the run: rows
written after the checkpoint are dropped and redone, so the file ends up as if the
run had never stopped, bit for bit; a run stopped while settling (or before) settles
again from its scene and seed, settling being deterministic.
"""

from __future__ import annotations

import glob
import math
import os
import warnings
from dataclasses import dataclass

from .. import timing
from .._core import __version__
from ..scene import Scene
from ..writers import RunInfo
from . import checkpoint as ckpt
from . import files
from .files import RUN_FORMAT, RunFileError
from .readers import read_series
from .runfile import CHECKPOINT_WALL, FLUSH_INTERVAL, RunFile

__all__ = ["run_to_file", "resume", "plan", "whole_steps", "scene_difference", "new_run"]

_FROM_SCENE = object()


def whole_steps(value, dt: float, name: str) -> int:
    """The number of time steps in the interval ``value`` (t0), which must be a positive
    whole number of steps; ValueError naming ``name`` otherwise (``utube.timing.steps``)."""
    return timing.steps(value, dt, name, positive=True)


def plan(
    scene: Scene,
    start_step: int,
    duration,
    sample_interval,
    snapshot_interval,
    names: dict | None = None,
    checkpoint_every=None,
) -> timing.Grid:
    """The Grid of a run of ``duration`` t0 of ``scene`` starting at ``start_step``
    (``utube.timing.plan``)."""
    return timing.plan(
        scene.dt, start_step, duration, sample_interval, snapshot_interval, checkpoint_every, names
    )


def run_to_file(
    sim,
    duration: float,
    sample_interval: float = 1.0,
    progress: bool = True,
    out="run.h5",
    *,
    snapshot_interval=_FROM_SCENE,
    checkpoint_every: float | None = None,
    checkpoint_wall: float = CHECKPOINT_WALL,
    flush_interval: float = FLUSH_INTERVAL,
    overwrite: bool = False,
):
    """Shake ``sim`` for ``duration`` t0 and write the run to ``out`` as it goes (what
    ``Simulation.run(..., out=path)`` does). Returns the samples taken.

    ``out``: a path (a new file; an existing one is refused unless ``overwrite``) or a
    fresh ``RunFile``. ``snapshot_interval``: t0 between position/velocity snapshots
    (default ``scene.output.snapshot_interval``; None: only the first and last state).
    Checkpoints go to ``out + ".ckpt"`` at the start, every ``checkpoint_every`` t0 of
    simulated time (default: every ``checkpoint_wall`` seconds of wall time), on
    SIGINT/SIGTERM and at the end. Rows are flushed at least every ``flush_interval`` s.

    On a SimulationError the file keeps the rows so far, the failed state under
    /failure and status "failed", and the error is raised again. A write error stops
    the run with a WriteError naming the file and the cause. SIGINT/SIGTERM stop the
    run after the current chunk with a final checkpoint and raise ``RunInterrupted``.
    """
    if snapshot_interval is _FROM_SCENE:
        snapshot_interval = sim.scene.output.snapshot_interval
    # Everything is checked before the file is created.
    timing.plan(
        sim.dt, sim.step_count, duration, sample_interval, snapshot_interval, checkpoint_every
    )
    rf = out if isinstance(out, RunFile) else RunFile.create(out, overwrite, flush_interval)
    rf.flush_interval = flush_interval
    rf.checkpoint_wall = None if checkpoint_every is not None else checkpoint_wall
    if rf.started:
        rf.close()
        raise RunFileError(f"{rf.path} already holds a run; continue it with resume()")
    return sim.run(
        duration,
        sample_interval,
        progress,
        writers=[rf],
        snapshot_interval=snapshot_interval,
        checkpoint_every=checkpoint_every,
    )


def new_run(
    path,
    scene: Scene,
    seed: int,
    duration,
    sample_interval,
    snapshot_interval=None,
    checkpoint_every=None,
    *,
    progress: bool = False,
    overwrite: bool = False,
    checkpoint_wall: float = CHECKPOINT_WALL,
    on_settled=None,
):
    """A whole run into a file: fill, settle (recorded, with the plan, so that a kill
    while settling can be resumed), shake. Returns (sim, series of the samples)."""
    from ..simulation import Simulation

    timing.plan(scene.dt, 0, duration, sample_interval, snapshot_interval, checkpoint_every)
    planned = {
        "duration": duration,
        "sample_interval": sample_interval,
        "snapshot_interval": snapshot_interval,
        "checkpoint_every": checkpoint_every,
    }
    rf = RunFile.create(
        path,
        overwrite=overwrite,
        checkpoint_wall=checkpoint_wall,
        scene=scene,
        seed=seed,
        planned=planned,
    )
    with rf:
        sim = Simulation(scene, seed=seed)
        res = rf.settle(sim)
        if on_settled is not None:
            on_settled(sim, res)
        series = run_to_file(
            sim,
            duration,
            sample_interval,
            progress,
            rf,
            snapshot_interval=snapshot_interval,
            checkpoint_every=checkpoint_every,
            checkpoint_wall=checkpoint_wall,
        )
    return sim, series


# ---- resuming ------------------------------------------------------------------------------
def scene_difference(a: Scene, b: Scene) -> str | None:
    """The first field where two scenes differ, ignoring output.duration (a resumed run
    may be given a new length)."""
    da, db = a.to_dict(), b.to_dict()
    for section in da:
        for key in da[section]:
            if (section, key) == ("output", "duration"):
                continue
            if da[section][key] != db[section][key]:
                return f"{section}.{key} = {da[section][key]!r} in the file, {db[section][key]!r} given"
    return None


@dataclass(frozen=True)
class _Resumable:
    """What the checks of a run file and its checkpoint found (nothing changed yet)."""

    sim: object
    status: str
    grid: timing.Grid
    duration: float
    t_start: float
    sample_interval: float
    snapshot_interval: float | None
    rows: int
    last_sample: int
    snapshots: int
    last_snapshot: int


def _planned(f, key):
    v = f.attrs.get(f"planned_{key}")
    return None if v is None or (isinstance(v, float) and math.isnan(v)) else float(v)


def _check_resumable(path: str, duration, scene, seed, checkpoint_every):
    """The checks of a resume, before anything is changed: a _Resumable, or for a run
    stopped before shaking began, ("restart", scene, seed, plan)."""
    from ..simulation import Simulation

    with files.reading(path) as f:
        files.require(f, path, RUN_FORMAT)
        status = files.text(f.attrs["utube_status"])
        run_id = str(f.attrs["utube_run_id"])
        if status == "failed":
            raise RunFileError(
                f"{path} failed ({f.attrs.get('utube_error', 'no message')}); "
                "resuming would repeat the failure: start a new run"
            )
        if "parameters" not in f:
            raise RunFileError(
                f"{path} was stopped before its scene was written (status {status}): start it again"
            )
        file_scene, file_seed = files.read_parameters(f, path)
        # Killed after laying out the run but before its first checkpoint counts as
        # stopped before shaking: nothing of the shaking can be continued.
        started = (
            "observables" in f
            and "parameters/run" in f
            and os.path.exists(ckpt.checkpoint_path(path))
        )
        if started:
            run = dict(f["parameters/run"].attrs)
        planned = {
            k: _planned(f, k)
            for k in ("duration", "sample_interval", "snapshot_interval", "checkpoint_every")
        }
        version, revision = (
            str(f["parameters"].attrs["utube_version"]),
            str(f["parameters"].attrs["git_revision"]),
        )
        f_keys = set(f.keys())
    if scene is not None:
        diff = scene_difference(file_scene, scene)
        if diff is not None:
            raise RunFileError(f"{path} is a run of another scene: {diff}")
    if seed is not None and int(seed) != file_seed:
        raise RunFileError(f"{path} is a run with seed {file_seed}, not {seed}")
    if version != __version__ or revision != files.git_revision():
        warnings.warn(
            f"{path} was started by utube {version} (git {revision}), this is "
            f"{__version__} (git {files.git_revision()}): the continuation is "
            "bit-identical only if the engine did not change",
            RuntimeWarning,
            stacklevel=4,
        )
    if not started:
        if planned["sample_interval"] is None:
            what = (
                "has no checkpoint " + ckpt.checkpoint_path(path)
                if "observables" in f_keys
                else f"was stopped before shaking began (status {status})"
            )
            raise RunFileError(
                f"{path} {what} and does not record its plan: it cannot be resumed; start it again"
            )
        if duration is None:
            duration = planned["duration"]
        if checkpoint_every is None:
            checkpoint_every = planned["checkpoint_every"]
        timing.plan(
            file_scene.dt,
            0,
            duration,
            planned["sample_interval"],
            planned["snapshot_interval"],
            checkpoint_every,
        )
        return (
            "restart",
            file_scene,
            file_seed,
            dict(
                duration=duration,
                sample_interval=planned["sample_interval"],
                snapshot_interval=planned["snapshot_interval"],
                checkpoint_every=checkpoint_every,
            ),
        )
    ckpt_file = ckpt.checkpoint_path(path)
    if not os.path.exists(ckpt_file):
        raise RunFileError(f"{path} has no checkpoint {ckpt_file}: it cannot be resumed")
    with files.reading(ckpt_file) as c:
        files.require(c, ckpt_file, files.CHECKPOINT_FORMAT)
        if str(c.attrs.get("run_id", "")) != run_id:
            raise RunFileError(f"{ckpt_file} is not the checkpoint of {path} (another run's)")
        counts = [
            int(c.attrs[k])
            for k in ("series_rows", "last_sample_step", "snapshot_rows", "last_snapshot_step")
        ]
    sim = Simulation.load_checkpoint(ckpt_file)
    if scene_difference(file_scene, sim.scene) is not None or sim.seed != file_seed:
        raise RunFileError(f"{ckpt_file} does not hold the scene and seed of {path}")
    if duration is None:
        duration = float(run["duration"])
    snap = float(run["snapshot_interval"])
    snap = None if math.isnan(snap) else snap
    grid = timing.plan(
        sim.dt,
        int(run["start_step"]),
        duration,
        float(run["sample_interval"]),
        snap,
        checkpoint_every,
    )
    t_start = float(run["start_time"])
    if grid.end < sim.step_count:
        raise RunFileError(
            f"duration = {duration:g} ends before the checkpoint of {path} "
            f"at t = {sim.t - t_start:.6g} t0"
        )
    return _Resumable(
        sim, status, grid, float(duration), t_start, float(run["sample_interval"]), snap, *counts
    )


def resume(
    path,
    duration: float | None = None,
    progress: bool = True,
    *,
    scene: Scene | None = None,
    seed: int | None = None,
    checkpoint_every: float | None = None,
    checkpoint_wall: float = CHECKPOINT_WALL,
    flush_interval: float = FLUSH_INTERVAL,
    announce=None,
):
    """Continue the run in ``path`` from its checkpoint (``path + ".ckpt"``) to a total
    shaking time ``duration`` (t0 from the run's start; default the one it was started
    with; a longer one extends a finished run). Rows and snapshots written after the
    checkpoint are dropped and redone, so the file ends up as if the run had never
    stopped; a run stopped while settling settles again. ``scene``/``seed``, when given,
    must be the run's. Everything is checked before the file is touched. Returns
    ``(sim, series)``: the simulation at the end and the whole time series.
    ``announce``: called once the checks have passed, before any work, as
    ``announce(what, t, t_end)`` with ``what`` "resume" (from the checkpoint at ``t``),
    "finished" (the file holds the run to ``t_end`` already: nothing is done) or
    "restart" (stopped before shaking: settled again); ``t``, ``t_end`` in t0."""
    path = os.fspath(path)
    r = _check_resumable(path, duration, scene, seed, checkpoint_every)
    if isinstance(r, tuple):  # stopped before shaking began: settle again, in the same file
        _, file_scene, file_seed, p = r
        if announce is not None:
            announce("restart", 0.0, float(p["duration"]))
        sim, _ = new_run(
            path,
            file_scene,
            file_seed,
            p["duration"],
            p["sample_interval"],
            p["snapshot_interval"],
            p["checkpoint_every"],
            progress=progress,
            overwrite=True,
            checkpoint_wall=checkpoint_wall,
        )
        return sim, read_series(path)
    if r.grid.end == r.sim.step_count and r.status == "complete":
        if announce is not None:
            announce("finished", r.sim.t, r.t_start + r.duration)
        return r.sim, read_series(path)  # nothing left to do
    if announce is not None:
        announce("resume", r.sim.t, r.t_start + r.duration)
    rf = RunFile.reopen(
        path, flush_interval, None if checkpoint_every is not None else checkpoint_wall
    )
    try:
        rf.resume_at(r.rows, r.snapshots, r.last_sample, r.last_snapshot)
        _remove_stale_temporaries(rf.checkpoint_path)
    except BaseException:
        rf.close()
        raise
    info = RunInfo(
        grid=r.grid,
        t_start=r.t_start,
        duration=r.duration,
        sample_interval=r.sample_interval,
        snapshot_interval=r.snapshot_interval,
        resumed=True,
    )
    from ..writers import ProgressWriter

    r.sim.run_grid(r.grid, info, [ProgressWriter(progress), rf])
    return r.sim, read_series(path)


def _remove_stale_temporaries(ckpt_path: str) -> None:
    """Temporary files of a checkpoint write that a kill interrupted (the run file is
    open for writing here, so no other run can be writing them)."""
    pattern = "." + glob.escape(os.path.basename(ckpt_path)) + ".*.tmp"
    for stale in glob.glob(os.path.join(os.path.dirname(os.path.abspath(ckpt_path)), pattern)):
        os.unlink(stale)
