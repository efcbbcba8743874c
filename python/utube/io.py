"""Run files and checkpoints in HDF5 (the layout is documented in docs/output.md).

A run file follows H5MD 1.1 where it fits: ``/h5md`` metadata, the grains under
``/particles/all`` (position and velocity snapshots as ``{step, time, value}``), the
Delta y time series under ``/observables``, the scene and provenance under
``/parameters``. It is written as the run goes: rows are buffered for at most
``flush_interval`` seconds, then appended to resizable datasets and flushed, so a
killed run leaves a file that opens and holds everything up to its last flush.

A checkpoint is a separate small HDF5 file (``run.h5.ckpt`` beside a run file)
holding the full dynamical state. It is written to a temporary file in the same
directory, fsynced and renamed over the old one, so it is always whole.
``resume`` truncates the run file back to the checkpoint (rows written after it are
redone) and continues; the result equals a run that was never stopped, bit for bit.
"""

from __future__ import annotations

import functools
import getpass
import glob
import math
import os
import signal
import subprocess
import threading
import time
import uuid
import warnings
from dataclasses import dataclass

import h5py
import numpy as np

from ._core import __version__
from .progress import Chunker, Progress
from .scene import Scene, SceneError
from .series import TimeSeries

__all__ = [
    "RUN_FORMAT",
    "CHECKPOINT_FORMAT",
    "FORMAT_VERSION",
    "RunFileError",
    "RunInterrupted",
    "RunFile",
    "run_to_file",
    "resume",
    "save_checkpoint",
    "load_checkpoint",
    "checkpoint_path",
    "read_series",
    "read_scene",
    "read_snapshots",
    "read_status",
    "read_error",
    "git_revision",
    "plan",
    "whole_steps",
]

RUN_FORMAT = "utube-run"
CHECKPOINT_FORMAT = "utube-checkpoint"
FORMAT_VERSION = 1
CHECKPOINT_SUFFIX = ".ckpt"

# Defaults of the writing policy (seconds of wall time).
FLUSH_INTERVAL = 0.5
CHECKPOINT_WALL = 120.0

_SERIES = (  # observable name, TimeSeries field, dtype, unit
    ("delta_y", "dy", np.float64, "d"),
    ("n_left", "n_left", np.int64, "1"),
    ("n_right", "n_right", np.int64, "1"),
    ("kinetic_energy", "kinetic_energy", np.float64, "m0 g d"),
    ("dy_surface", "dy_surface", np.float64, "d"),
)
_FROM_SCENE = object()


class RunFileError(ValueError):
    """A file that cannot be used as asked: not a utube run or checkpoint, a run of
    another scene, a run that cannot be resumed, an output that cannot be written."""


class RunInterrupted(KeyboardInterrupt):
    """A run stopped cleanly by SIGINT (Ctrl-C) or SIGTERM: its file is flushed and a
    checkpoint is written, so ``resume(path)`` continues it."""

    def __init__(self, path: str, t: float, step: int, signum: int):
        self.path, self.t, self.step, self.signum = path, t, step, signum
        name = signal.Signals(signum).name
        super().__init__(f"stopped by {name} at t = {t:.6g} t0 (step {step}); "
                         f"checkpoint written to {checkpoint_path(path)}")


def checkpoint_path(run_path) -> str:
    """Where the checkpoint of a run file lives: beside it, ``<run>.ckpt``."""
    return os.fspath(run_path) + CHECKPOINT_SUFFIX


# ---- provenance ------------------------------------------------------------------------
@functools.lru_cache(maxsize=None)
def git_revision() -> str:
    """``git rev-parse HEAD`` of the source tree this package was imported from,
    with ``-dirty`` if tracked files differ from it; ``unknown`` for an installed
    copy (not inside its own checkout) or without git."""
    pkg = os.path.dirname(os.path.realpath(__file__))

    def git(*args):
        out = subprocess.run(["git", "-C", pkg, *args], capture_output=True, text=True, timeout=10)
        if out.returncode != 0:
            raise OSError(out.stderr)
        return out.stdout.strip()

    try:
        top = git("rev-parse", "--show-toplevel")
        # A wheel installed into a virtual environment that sits inside some other
        # checkout would otherwise report that checkout's revision.
        if os.path.realpath(os.path.join(top, "python", "utube")) != pkg:
            return "unknown"
        rev = git("rev-parse", "HEAD")
        if git("status", "--porcelain", "--untracked-files=no"):
            rev += "-dirty"
        return rev
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def _author() -> str:
    try:
        return getpass.getuser()
    except (KeyError, OSError):
        return "unknown"


# ---- the plan of a run -----------------------------------------------------------------
def whole_steps(value: float, dt: float, name: str) -> int:
    """The number of time steps in the interval ``value`` (t0), which must be a
    positive whole number of steps; ValueError naming ``name`` otherwise."""
    from .simulation import _steps_for

    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise ValueError(f"{name} = {value!r} must be a positive number of t0")
    n = _steps_for(float(value), dt, name)
    if n < 1:
        raise ValueError(f"{name} = {value!r} is shorter than one time step dt = {dt!r}")
    return n


@dataclass(frozen=True)
class Grid:
    """When things happen in a run, in steps. ``start``: the step of the first
    sample; samples every ``sample``, snapshots every ``snapshot`` (0: only at the
    start and the end), both counted from ``start``; the run ends at ``end``."""

    start: int
    sample: int
    snapshot: int
    end: int

    def next_sample(self, step: int) -> int:
        return min(self.start + ((step - self.start) // self.sample + 1) * self.sample, self.end)

    def next_snapshot(self, step: int) -> int:
        if self.snapshot == 0:
            return self.end
        return min(self.start + ((step - self.start) // self.snapshot + 1) * self.snapshot, self.end)


def plan(scene: Scene, start_step: int, duration: float, sample_interval: float,
         snapshot_interval: float | None, names: dict[str, str] | None = None) -> Grid:
    """The Grid of a run of ``duration`` t0 starting at ``start_step``; raises
    ValueError, naming the argument (as ``names`` calls it), for intervals that are
    not whole numbers of time steps, before any work starts."""
    from .simulation import _steps_for

    names = {"duration": "duration", "sample_interval": "sample_interval",
             "snapshot_interval": "snapshot_interval", **(names or {})}
    dt = scene.dt
    if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration >= 0):
        raise ValueError(f"{names['duration']} = {duration!r} must be a number of t0 >= 0")
    n_total = _steps_for(float(duration), dt, names["duration"])
    n_sample = whole_steps(sample_interval, dt, names["sample_interval"])
    n_snap = (0 if snapshot_interval is None
              else whole_steps(snapshot_interval, dt, names["snapshot_interval"]))
    return Grid(start=start_step, sample=n_sample, snapshot=n_snap, end=start_step + n_total)


# ---- writing ---------------------------------------------------------------------------
def _check_writable(path: str, overwrite: bool) -> None:
    if os.path.isdir(path):
        raise RunFileError(f"output {path} is a directory")
    parent = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(parent):
        what = "is not a directory" if os.path.exists(parent) else "does not exist"
        raise RunFileError(f"cannot write {path}: {parent} {what}")
    if os.path.exists(path) and not overwrite:
        raise RunFileError(f"{path} already exists; a run is never overwritten by accident: "
                           "resume it (utube run --resume) or pass --overwrite / overwrite=True")
    if not os.access(parent, os.W_OK):
        raise RunFileError(f"cannot write {path}: directory {parent} is not writable")


def _write_parameters(f: h5py.Group, scene: Scene, seed: int) -> None:
    p = f.create_group("parameters")
    p.attrs["scene_toml"] = scene.to_toml()
    p.attrs["seed"] = np.uint64(seed)
    p.attrs["utube_version"] = __version__
    p.attrs["git_revision"] = git_revision()
    sc = p.create_group("scene")
    for name, section in scene.to_dict().items():
        g = sc.create_group(name)
        for key, value in section.items():
            if value is not None:  # as in the TOML: a field that is not set is absent
                g.attrs[key] = value


def _resizable(group: h5py.Group, name: str, shape: tuple, dtype, unit: str | None,
               chunk_rows: int) -> h5py.Dataset:
    fill = -1 if np.issubdtype(dtype, np.integer) else np.nan
    ds = group.create_dataset(name, shape=(0,) + shape, maxshape=(None,) + shape, dtype=dtype,
                              chunks=(chunk_rows,) + shape, fillvalue=fill)
    if unit is not None:
        ds.attrs["unit"] = unit
    return ds


def _time_dependent(parent: h5py.Group, name: str, shape: tuple, dtype, unit: str,
                    chunk_rows: int, share: h5py.Group | None = None) -> h5py.Group:
    """An H5MD time-dependent element {step, time, value}; ``share``: another
    element whose step and time datasets this one links to (they are sampled
    together, so they keep one copy)."""
    g = parent.create_group(name)
    if share is None:
        _resizable(g, "step", (), np.int64, None, max(chunk_rows, 1024))
        _resizable(g, "time", (), np.float64, "t0", max(chunk_rows, 1024))
    else:
        g["step"] = share["step"]
        g["time"] = share["time"]
    _resizable(g, "value", shape, dtype, unit, chunk_rows)
    return g


def _append(ds: h5py.Dataset, values) -> None:
    values = np.asarray(values)
    n = ds.shape[0]
    ds.resize(n + len(values), axis=0)
    ds[n:] = values


def _fsync(path: str) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _atomic_h5(path: str, write) -> None:
    """Write an HDF5 file through ``write(h5file)`` so that ``path`` is replaced
    in one rename: a reader, or a run killed at any moment, sees the old file
    whole or the new one whole."""
    path = os.fspath(path)
    directory = os.path.dirname(os.path.abspath(path))
    tmp = os.path.join(directory, f".{os.path.basename(path)}.{uuid.uuid4().hex[:12]}.tmp")
    # Created by hand rather than with mkstemp, so that the umask sets its mode as
    # for any other output file (mkstemp's is 0600).
    os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
    try:
        with h5py.File(tmp, "w") as f:
            write(f)
        _fsync(tmp)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    dfd = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(dfd)  # makes the rename itself durable
    finally:
        os.close(dfd)


class RunFile:
    """A run file open for writing. ``RunFile.create(path)`` makes a new one (before
    any work, so that an unwritable output fails first); ``run_to_file`` fills it;
    ``resume`` reopens one at its checkpoint. Statuses (root attribute
    ``utube_status``): created, settling, running, interrupted, failed, complete."""

    def __init__(self, path: str, h5: h5py.File, flush_interval: float = FLUSH_INTERVAL):
        self.path = path
        self.checkpoint_path = checkpoint_path(path)
        self.h5 = h5
        self.flush_interval = flush_interval
        self._rows: list[tuple] = []
        self._last_flush = time.monotonic()
        self._last_sample_step = -1
        self._last_snapshot_step = -1
    
    # ---- opening ----
    @classmethod
    def create(cls, path, overwrite: bool = False, flush_interval: float = FLUSH_INTERVAL) -> "RunFile":
        path = os.fspath(path)
        _check_writable(path, overwrite)
        try:
            h5 = h5py.File(path, "w" if overwrite else "w-")
        except (OSError, ValueError) as exc:
            raise RunFileError(f"cannot create {path}: {_h5_reason(exc)}") from None
        if overwrite and os.path.exists(checkpoint_path(path)):
            os.unlink(checkpoint_path(path))  # it belongs to the run being replaced
        rf = cls(path, h5, flush_interval)
        h5.attrs["utube_format"] = RUN_FORMAT
        h5.attrs["utube_format_version"] = FORMAT_VERSION
        h5.attrs["utube_run_id"] = uuid.uuid4().hex
        h5.attrs["utube_status"] = "created"
        md = h5.create_group("h5md")
        md.attrs["version"] = np.array([1, 1], dtype=np.int32)
        md.create_group("author").attrs["name"] = _author()
        creator = md.create_group("creator")
        creator.attrs["name"] = "utube"
        creator.attrs["version"] = __version__
        h5.flush()
        return rf

    @property
    def run_id(self) -> str:
        return str(self.h5.attrs["utube_run_id"])

    @property
    def started(self) -> bool:
        return "observables" in self.h5

    def set_status(self, status: str, error: str | None = None) -> None:
        self.h5.attrs["utube_status"] = status
        if error is not None:
            self.h5.attrs["utube_error"] = error
        elif "utube_error" in self.h5.attrs:
            del self.h5.attrs["utube_error"]
        self.h5.flush()

    def _segment(self, sim) -> None:
        """Note in the file which code ran which stretch of it."""
        line = (f"from step {sim.step_count} (t = {sim.t:.6g} t0): utube {__version__}, "
                f"git {git_revision()}, h5py {h5py.version.version}, HDF5 {h5py.version.hdf5_version}")
        old = [s.decode() if isinstance(s, bytes) else str(s)
               for s in self.h5.attrs.get("utube_segments", [])]
        self.h5.attrs["utube_segments"] = old + [line]

    # ---- settling (utube run) ----
    def settle(self, sim):
        """``sim.settle()``, recorded in the file; a blow-up while settling is
        written down like one while shaking."""
        self._parameters(sim)
        self.set_status("settling")
        try:
            res = sim.settle()
        except _simulation_error() as exc:
            self.record_failure(sim, exc)
            raise
        self.h5.attrs["settle_time"] = res.time
        self.h5.attrs["settle_kinetic_energy_per_grain"] = res.kinetic_energy_per_grain
        self.h5.attrs["settle_converged"] = res.converged
        self.h5.flush()
        return res

    # ---- layout ----
    def start(self, sim, grid: Grid, sample_interval: float, snapshot_interval: float | None,
              duration: float) -> None:
        """Write the scene and provenance and lay out the datasets for ``sim``."""
        f = self.h5
        scene = sim.scene
        self._parameters(sim)
        run = f["parameters"].create_group("run")
        run.attrs["dt"] = scene.dt
        run.attrs["start_step"] = grid.start
        run.attrs["start_time"] = sim.t
        run.attrs["sample_steps"] = grid.sample
        run.attrs["sample_interval"] = float(sample_interval)
        run.attrs["snapshot_steps"] = grid.snapshot
        run.attrs["snapshot_interval"] = math.nan if snapshot_interval is None else float(snapshot_interval)
        self._set_end(grid, duration)
        run.attrs["checkpoint"] = os.path.basename(self.checkpoint_path)

        n = sim.n_grains
        part = f.create_group("particles/all")
        box = part.create_group("box")
        box.attrs["dimension"] = np.int32(2)
        box.attrs["boundary"] = np.array([b"none", b"none"])
        box.create_dataset("edges", data=np.array([scene.container.L_x, scene.container.L_y]))
        box.attrs["container"] = scene.container.kind
        part.create_dataset("diameter", data=np.array(sim.diameters)).attrs["unit"] = "d"
        part.create_dataset("mass", data=np.array(sim.masses)).attrs["unit"] = "m0"
        pos = _time_dependent(part, "position", (n, 2), np.float64, "d", 1)
        _time_dependent(part, "velocity", (n, 2), np.float64, "d/t0", 1, share=pos)

        obs = f.create_group("observables")
        first = None
        for name, _, dtype, unit in _SERIES:
            g = _time_dependent(obs, name, (), dtype, unit, 1024, share=first)
            if first is None:
                first = g
        self._segment(sim)
        self.set_status("running")

    def _parameters(self, sim) -> None:
        """The scene, seed and provenance, written once (before settling, so that a run
        that fails there still says what it was)."""
        if "parameters" not in self.h5:
            _write_parameters(self.h5, sim.scene, sim.seed)
            self.h5.flush()

    def _set_end(self, grid: Grid, duration: float) -> None:
        run = self.h5["parameters/run"]
        run.attrs["end_step"] = grid.end
        run.attrs["duration"] = float(duration)

    # ---- appending ----
    def add_sample(self, sim) -> tuple:
        row = (sim.step_count,) + sim._sample()
        self._rows.append(row)
        self._last_sample_step = row[0]
        return row

    def maybe_flush(self) -> None:
        if self._rows and time.monotonic() - self._last_flush >= self.flush_interval:
            self.flush()

    def flush(self) -> None:
        """Append the buffered rows and flush the file to the operating system."""
        if self._rows:
            cols = list(zip(*self._rows))
            obs = self.h5["observables"]
            _append(obs["delta_y/step"], np.array(cols[0], dtype=np.int64))
            _append(obs["delta_y/time"], np.array(cols[1], dtype=np.float64))
            for k, (name, _, dtype, _) in enumerate(_SERIES):
                if name in obs:  # a resumed file from before dy_surface lacks it
                    _append(obs[name]["value"], np.array(cols[2 + k], dtype=dtype))
            self._rows.clear()
        self.h5.flush()
        self._last_flush = time.monotonic()

    def add_snapshot(self, sim) -> None:
        part = self.h5["particles/all"]
        _append(part["position/step"], [sim.step_count])
        _append(part["position/time"], [sim.t])
        _append(part["position/value"], np.ascontiguousarray(sim.positions)[None])
        _append(part["velocity/value"], np.ascontiguousarray(sim.velocities)[None])
        self._last_snapshot_step = sim.step_count
        self.flush()

    @property
    def series_rows(self) -> int:
        return self.h5["observables/delta_y/step"].shape[0] + len(self._rows)

    @property
    def snapshot_rows(self) -> int:
        return self.h5["particles/all/position/step"].shape[0]

    def checkpoint(self, sim) -> None:
        """Flush the run, make it durable, then write the checkpoint that points at
        its rows: the checkpoint never refers to rows the file might not hold."""
        self.flush()
        _fsync(self.path)
        save_checkpoint(sim, self.checkpoint_path, _run=self)

    def record_failure(self, sim, exc: BaseException) -> None:
        """Keep the rows so far and the failed state (under /failure) for diagnosis."""
        self.flush()
        if "failure" in self.h5:
            del self.h5["failure"]
        g = self.h5.create_group("failure")
        g.attrs["message"] = str(exc)
        g.attrs["step"] = sim.step_count
        g.attrs["time"] = sim.t
        g.create_dataset("position", data=np.array(sim.positions)).attrs["unit"] = "d"
        g.create_dataset("velocity", data=np.array(sim.velocities)).attrs["unit"] = "d/t0"
        g.create_dataset("force", data=np.array(sim.forces)).attrs["unit"] = "m0 g"
        self.set_status("failed", error=str(exc))

    def close(self) -> None:
        if self.h5.id.valid:
            try:
                self.flush()
            finally:
                self.h5.close()

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.close()
            return
        # Already failing: keep what can be kept, and let the original error through.
        try:
            self.close()
        except Exception:
            if self.h5.id.valid:
                self.h5.close()


def _h5_reason(exc: BaseException) -> str:
    text = str(exc)
    low = text.lower()
    if "lock" in low:
        return "it is open in another process (is a run still writing it?)"
    if "signature" in low:
        return "not an HDF5 file"
    if isinstance(exc, OSError) and exc.errno:
        return os.strerror(exc.errno)  # h5py's own text is a paragraph of HDF5 internals
    return text


def _simulation_error():
    from .simulation import SimulationError

    return SimulationError


class _StopOnSignal:
    """Turns SIGINT and SIGTERM into a request the run loop answers at the end of
    the current chunk, so that no write is cut in half. A second Ctrl-C raises
    KeyboardInterrupt at once (the file then holds what was flushed)."""

    def __init__(self):
        self.signum: int | None = None
        self._old: dict = {}

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum, frame):
        if self.signum is not None and signum == signal.SIGINT:
            raise KeyboardInterrupt
        self.signum = signum

    def __exit__(self, *exc):
        for sig, old in self._old.items():
            signal.signal(sig, old)


def _shake(sim, rf: RunFile, grid: Grid, stop: _StopOnSignal, *, progress: bool,
           t_start: float, checkpoint_steps: int | None, checkpoint_wall: float) -> list[tuple]:
    """Advance ``sim`` to ``grid.end``, writing samples, snapshots and checkpoints
    into ``rf``; stop early, with a checkpoint, when ``stop`` caught a signal.
    Returns the rows sampled."""
    eng = sim._engine
    step = sim.step_count
    rows = []
    next_sample = grid.next_sample(step)
    next_snap = grid.next_snapshot(step)

    def next_ckpt(s):
        return None if checkpoint_steps is None else \
            grid.start + ((s - grid.start) // checkpoint_steps + 1) * checkpoint_steps

    ckpt_step = next_ckpt(step)
    last_ckpt = time.monotonic()
    bar = Progress((grid.end - grid.start) * sim.dt, progress, initial=sim.t - t_start)
    chunker = Chunker()
    try:
        while step < grid.end and stop.signum is None:
            target = min(next_sample, next_snap, grid.end,
                         ckpt_step if ckpt_step is not None else grid.end)
            k = chunker.next(target - step)
            wall = time.perf_counter()
            eng.step(k)
            chunker.record(k, time.perf_counter() - wall)
            step = sim.step_count
            if step == next_sample:
                rows.append(rf.add_sample(sim))
                next_sample = grid.next_sample(step)
            if step == next_snap and step < grid.end:
                rf.add_snapshot(sim)
                next_snap = grid.next_snapshot(step)
            if step < grid.end:
                if ckpt_step == step or (checkpoint_steps is None and
                                         time.monotonic() - last_ckpt >= checkpoint_wall):
                    rf.checkpoint(sim)
                    last_ckpt = time.monotonic()
                    ckpt_step = next_ckpt(step)
                rf.maybe_flush()
            bar.update(sim.t - t_start, k, rows[-1][2] if rows else math.nan)
    except _simulation_error() as exc:
        bar.close()
        rf.record_failure(sim, exc)
        raise
    finally:
        bar.close()
    if step == grid.end:
        # The final state is always kept, whatever the snapshot interval.
        if rf._last_snapshot_step != step:
            rf.add_snapshot(sim)
        rf.checkpoint(sim)
        rf.set_status("complete")
    else:
        rf.checkpoint(sim)
        rf.set_status("interrupted")
    if stop.signum is not None:
        # Also when the signal came during the last chunk: the caller asked to stop.
        raise RunInterrupted(rf.path, sim.t, step, stop.signum)
    return rows


def _rows_series(rows) -> TimeSeries:
    if not rows:
        return TimeSeries.empty()
    from .simulation import _rows_to_series

    return _rows_to_series([row[1:] for row in rows])


def run_to_file(sim, duration: float, sample_interval: float = 1.0, progress: bool = True,
                out="run.h5", *, snapshot_interval=_FROM_SCENE, checkpoint_every: float | None = None,
                checkpoint_wall: float = CHECKPOINT_WALL, flush_interval: float = FLUSH_INTERVAL,
                overwrite: bool = False) -> TimeSeries:
    """Shake ``sim`` for ``duration`` t0 and write the run to ``out`` as it goes
    (what ``Simulation.run(..., out=path)`` does). Returns the samples taken, as
    ``Simulation.run`` does without a file.

    ``out``: a path (a new file; an existing one is refused unless ``overwrite``)
    or a fresh ``RunFile``. ``snapshot_interval``: t0 between position/velocity
    snapshots (default ``scene.output.snapshot_interval``; None: only the first and
    the last state). Checkpoints go to ``out + ".ckpt"`` at the start, every
    ``checkpoint_every`` t0 of simulated time (default: every ``checkpoint_wall``
    seconds of wall time), on SIGINT/SIGTERM and at the end. Rows are flushed at
    least every ``flush_interval`` seconds.

    On a SimulationError the file keeps the rows so far, the failed state under
    /failure and status "failed", and the error is raised again. SIGINT/SIGTERM
    stop the run after the current chunk (a fraction of a second) with a final
    checkpoint and raise ``RunInterrupted`` (a KeyboardInterrupt).
    """
    if snapshot_interval is _FROM_SCENE:
        snapshot_interval = sim.scene.output.snapshot_interval
    grid = plan(sim.scene, sim.step_count, duration, sample_interval, snapshot_interval)
    ckpt_steps = None if checkpoint_every is None else whole_steps(checkpoint_every, sim.dt, "checkpoint_every")
    rf = out if isinstance(out, RunFile) else RunFile.create(out, overwrite, flush_interval)
    if rf.started:
        rf.close()
        raise RunFileError(f"{rf.path} already holds a run; continue it with resume()")
    with _StopOnSignal() as stop, rf:
        rf.start(sim, grid, sample_interval, snapshot_interval, duration)
        first = rf.add_sample(sim)
        rf.add_snapshot(sim)
        rf.checkpoint(sim)
        rows = [first] + _shake(sim, rf, grid, stop, progress=progress, t_start=sim.t,
                                checkpoint_steps=ckpt_steps, checkpoint_wall=checkpoint_wall)
    return _rows_series(rows)


# ---- resuming --------------------------------------------------------------------------
def _scene_difference(a: Scene, b: Scene) -> str | None:
    """The first field where two scenes differ, ignoring output.duration (a resumed
    run may be given a new length)."""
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
    grid: Grid
    duration: float
    t_start: float
    rows: int
    last_sample: int
    snapshots: int
    last_snapshot: int


def _check_resumable(path: str, duration, scene, seed) -> _Resumable:
    with _open_read(path) as f:
        _require(f, path, RUN_FORMAT)
        status = str(f.attrs["utube_status"])
        run_id = str(f.attrs["utube_run_id"])
        if status == "failed":
            raise RunFileError(f"{path} failed ({f.attrs.get('utube_error', 'no message')}); "
                               "resuming would repeat the failure: start a new run")
        if "observables" not in f:
            raise RunFileError(f"{path} was stopped before shaking began (status {status}): "
                               "start it again")
        file_scene, file_seed = _read_parameters(f, path)
        version, revision = (str(f["parameters"].attrs["utube_version"]),
                             str(f["parameters"].attrs["git_revision"]))
        run = dict(f["parameters/run"].attrs)
    if scene is not None:
        diff = _scene_difference(file_scene, scene)
        if diff is not None:
            raise RunFileError(f"{path} is a run of another scene: {diff}")
    if seed is not None and int(seed) != file_seed:
        raise RunFileError(f"{path} is a run with seed {file_seed}, not {seed}")
    ckpt = checkpoint_path(path)
    if not os.path.exists(ckpt):
        raise RunFileError(f"{path} has no checkpoint {ckpt}: it cannot be resumed")
    with _open_read(ckpt) as c:
        _require(c, ckpt, CHECKPOINT_FORMAT)
        if str(c.attrs.get("run_id", "")) != run_id:
            raise RunFileError(f"{ckpt} is not the checkpoint of {path} (another run's)")
        counts = [int(c.attrs[k]) for k in ("series_rows", "last_sample_step", "snapshot_rows",
                                             "last_snapshot_step")]
    sim = load_checkpoint(ckpt)
    if _scene_difference(file_scene, sim.scene) is not None or sim.seed != file_seed:
        raise RunFileError(f"{ckpt} does not hold the scene and seed of {path}")
    if duration is None:
        duration = float(run["duration"])
    snap = float(run["snapshot_interval"])
    grid = plan(sim.scene, int(run["start_step"]), duration, float(run["sample_interval"]),
                None if math.isnan(snap) else snap)
    t_start = float(run["start_time"])
    if grid.end < sim.step_count:
        raise RunFileError(f"duration = {duration:g} ends before the checkpoint of {path} "
                           f"at t = {sim.t - t_start:.6g} t0")
    if version != __version__ or revision != git_revision():
        warnings.warn(f"{path} was started by utube {version} (git {revision}), this is "
                      f"{__version__} (git {git_revision()}): the continuation is bit-identical "
                      "only if the engine did not change", RuntimeWarning, stacklevel=3)
    return _Resumable(sim, status, grid, float(duration), t_start, *counts)


def resume(path, duration: float | None = None, progress: bool = True, *,
           scene: Scene | None = None, seed: int | None = None,
           checkpoint_every: float | None = None, checkpoint_wall: float = CHECKPOINT_WALL,
           flush_interval: float = FLUSH_INTERVAL):
    """Continue the run in ``path`` from its checkpoint (``path + ".ckpt"``) to a
    total shaking time ``duration`` (t0 from the run's start; default the one it
    was started with; a longer one extends a finished run). Rows and snapshots
    written after the checkpoint are dropped and redone, so the file ends up as if
    the run had never stopped. ``scene``/``seed``, when given, must be the run's.
    Everything is checked before the file is touched. Returns ``(sim, series)``:
    the simulation at the end and the whole time series.
    """
    path = os.fspath(path)
    r = _check_resumable(path, duration, scene, seed)
    ckpt_steps = None if checkpoint_every is None else whole_steps(checkpoint_every, r.sim.dt,
                                                                   "checkpoint_every")
    if r.grid.end == r.sim.step_count and r.status == "complete":
        return r.sim, read_series(path)  # nothing left to do
    try:
        h5 = h5py.File(path, "a")
    except OSError as exc:
        raise RunFileError(f"cannot open {path} for writing: {_h5_reason(exc)}") from None
    rf = RunFile(path, h5, flush_interval)
    with _StopOnSignal() as stop, rf:
        _truncate(rf, path, r)
        _remove_stale_temporaries(rf.checkpoint_path)
        rf._set_end(r.grid, r.duration)
        rf._segment(r.sim)
        rf.set_status("running")
        _shake(r.sim, rf, r.grid, stop, progress=progress, t_start=r.t_start,
               checkpoint_steps=ckpt_steps, checkpoint_wall=checkpoint_wall)
    return r.sim, read_series(path)


def _truncate(rf: RunFile, path: str, r: _Resumable) -> None:
    """Cut the series and snapshots back to the rows the checkpoint counted."""
    f = rf.h5
    groups = [(f["observables"], [n for n, *_ in _SERIES if n in f["observables"]], r.rows,
               r.last_sample),
              (f["particles/all"], ["position", "velocity"], r.snapshots, r.last_snapshot)]
    for parent, names, n, last_step in groups:
        datasets = [parent[names[0]]["step"], parent[names[0]]["time"]] + [parent[x]["value"] for x in names]
        held = min(d.shape[0] for d in datasets)
        if held < n or (n > 0 and int(datasets[0][n - 1]) != last_step):
            raise RunFileError(f"{path} does not hold the {n} rows of {parent.name} its checkpoint "
                               f"refers to (it has {held}): the file was damaged")
        for d in datasets:
            d.resize(n, axis=0)
    if "failure" in f:
        del f["failure"]
    f.flush()
    rf._last_sample_step, rf._last_snapshot_step = r.last_sample, r.last_snapshot


def _remove_stale_temporaries(ckpt: str) -> None:
    """Temporary files of a checkpoint write that a kill interrupted (the run file
    is open for writing here, so no other run can be writing them)."""
    pattern = "." + glob.escape(os.path.basename(ckpt)) + ".*.tmp"
    for stale in glob.glob(os.path.join(os.path.dirname(os.path.abspath(ckpt)), pattern)):
        os.unlink(stale)


# ---- checkpoints -----------------------------------------------------------------------
def save_checkpoint(sim, path, *, _run: RunFile | None = None) -> None:
    """Write the full dynamical state of ``sim`` to ``path`` atomically (see
    ``Simulation.save_checkpoint``)."""
    eng = sim._engine
    # A zero-step call does what the next step would do first when the state is new
    # or was written to through the NumPy views: compute the forces and build the
    # neighbour list from the current state. Afterwards forces and reference
    # positions are those the next step will use, which is what must be saved.
    eng.step(0)
    state = {"position": np.array(sim.positions), "velocity": np.array(sim.velocities),
             "force": np.array(eng.forces), "reference_position": np.array(eng.reference_positions),
             "diameter": np.array(sim.diameters), "mass": np.array(sim.masses)}

    def write(f):
        f.attrs["utube_format"] = CHECKPOINT_FORMAT
        f.attrs["utube_format_version"] = FORMAT_VERSION
        _write_parameters(f, sim.scene, sim.seed)
        st = f.create_group("state")
        st.attrs["step"] = np.uint64(eng.step_count)
        st.attrs["step_origin"] = np.uint64(eng.step_origin)
        st.attrs["time"] = sim.t
        st.attrs["drive_enabled"] = bool(eng.drive_enabled)
        for name, a in state.items():
            st.create_dataset(name, data=a, chunks=a.shape, fletcher32=True)
        if _run is not None:
            f.attrs["run_id"] = _run.run_id
            f.attrs["series_rows"] = _run.series_rows
            f.attrs["last_sample_step"] = _run._last_sample_step
            f.attrs["snapshot_rows"] = _run.snapshot_rows
            f.attrs["last_snapshot_step"] = _run._last_snapshot_step

    _atomic_h5(os.fspath(path), write)


def load_checkpoint(path):
    """The Simulation saved in the checkpoint ``path``; a run file's path loads
    the run's checkpoint (``path + ".ckpt"``)."""
    from .simulation import Simulation

    path = os.fspath(path)
    with _open_read(path) as f:
        if f.attrs.get("utube_format") == RUN_FORMAT:
            path = checkpoint_path(path)
    with _open_read(path) as f:
        _require(f, path, CHECKPOINT_FORMAT)
        scene, seed = _read_parameters(f, path)
        st = f["state"]
        a = {name: st[name][()] for name in st}
        step, step0 = int(st.attrs["step"]), int(st.attrs["step_origin"])
        drive = bool(st.attrs["drive_enabled"])
    sim = Simulation(scene, seed=seed, positions=a["position"], velocities=a["velocity"],
                     diameters=a["diameter"])
    if not np.array_equal(sim.masses, a["mass"]):
        raise RunFileError(f"{path}: the masses do not follow from the scene's grains.density")
    sim._engine.restore(a["position"], a["velocity"], a["force"], a["reference_position"],
                        step, step0)
    sim._engine.drive_enabled = drive
    return sim


# ---- reading ---------------------------------------------------------------------------
def _open_read(path, live: bool = False) -> h5py.File:
    """Open a utube file to read. ``live``: a file that a running run holds
    locked is opened without the lock, to watch it; what it shows is the state
    of its last flush, possibly with a row in flight (see ``_rows_held``)."""
    path = os.fspath(path)
    if not os.path.exists(path):
        raise FileNotFoundError(f"{path} does not exist")
    if os.path.isdir(path):
        raise RunFileError(f"{path} is a directory, not a utube file")
    try:
        return h5py.File(path, "r")
    except OSError as exc:
        if live and "lock" in str(exc).lower():
            try:
                return h5py.File(path, "r", locking=False)
            except OSError as exc2:
                exc = exc2
        raise RunFileError(f"cannot read {path}: {_h5_reason(exc)}") from None


def _require(f: h5py.File, path: str, kind: str) -> None:
    fmt = f.attrs.get("utube_format")
    if fmt != kind:
        what = "a utube run file" if kind == RUN_FORMAT else "a utube checkpoint"
        raise RunFileError(f"{path} is not {what}" + (f" (it is a {fmt} file)" if fmt else ""))
    version = int(f.attrs.get("utube_format_version", 0))
    if version > FORMAT_VERSION:
        raise RunFileError(f"{path} has format version {version}; this utube reads up to "
                           f"{FORMAT_VERSION}: update utube")


def _read_parameters(f: h5py.File, path: str) -> tuple[Scene, int]:
    p = f["parameters"]
    text = p.attrs["scene_toml"]
    try:
        scene = Scene.from_toml(text.decode() if isinstance(text, bytes) else str(text))
    except SceneError as exc:
        raise RunFileError(f"{path}: its scene is not valid here: {exc}") from None
    return scene, int(p.attrs["seed"])


def _rows_held(datasets) -> int:
    """Rows present in all of ``datasets`` (the first two: step and time). A run
    killed inside a flush can leave the last row in some datasets and not in
    others, or a row that reads as the fill value (step -1, time NaN, counts -1):
    such trailing rows are cut off."""
    n = min(d.shape[0] for d in datasets)
    if n == 0:
        return 0
    ok = (datasets[0][:n] >= 0) & np.isfinite(datasets[1][:n])
    for d in datasets[2:]:
        if np.issubdtype(d.dtype, np.integer):
            a = d[:n]
            ok &= (a >= 0).reshape(n, -1).all(axis=1)
    bad = np.flatnonzero(~ok)
    return n if len(bad) == 0 else int(bad[0])


def read_series(path) -> TimeSeries:
    """The Delta y time series of a run file, as far as it was written (also of
    a run still going: then as of its last flush)."""
    with _open_read(path, live=True) as f:
        _require(f, os.fspath(path), RUN_FORMAT)
        if "observables" not in f:
            return TimeSeries.empty()
        obs = f["observables"]
        held = [(name, fld) for name, fld, *_ in _SERIES if name in obs]  # older files lack some
        ds = [obs["delta_y/step"], obs["delta_y/time"]] + [obs[n]["value"] for n, _ in held]
        n = _rows_held(ds)
        return TimeSeries(t=ds[1][:n], **{fld: obs[name]["value"][:n] for name, fld in held})


def read_snapshots(path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t (S,), positions (S, N, 2), velocities (S, N, 2)) of a run file."""
    with _open_read(path, live=True) as f:
        _require(f, os.fspath(path), RUN_FORMAT)
        if "particles/all" not in f:
            return np.zeros(0), np.zeros((0, 0, 2)), np.zeros((0, 0, 2))
        part = f["particles/all"]
        ds = [part["position/step"], part["position/time"], part["position/value"],
              part["velocity/value"]]
        n = _rows_held(ds)
        return ds[1][:n], ds[2][:n], ds[3][:n]


def read_scene(path) -> tuple[Scene, int]:
    """(scene, seed) of a run file or a checkpoint."""
    with _open_read(path, live=True) as f:
        fmt = f.attrs.get("utube_format")
        if fmt not in (RUN_FORMAT, CHECKPOINT_FORMAT) or "parameters" not in f:
            raise RunFileError(f"{path} is not a utube run file or checkpoint")
        return _read_parameters(f, os.fspath(path))


def read_error(path) -> str | None:
    """The error a failed run file recorded (None if it has none)."""
    with _open_read(path, live=True) as f:
        _require(f, os.fspath(path), RUN_FORMAT)
        err = f.attrs.get("utube_error")
        return None if err is None else str(err)


def read_status(path) -> str:
    """The status of a run file: created, settling, running (or killed while
    running), interrupted, failed, complete."""
    with _open_read(path, live=True) as f:
        _require(f, os.fspath(path), RUN_FORMAT)
        return str(f.attrs["utube_status"])
