"""The run file: an HDF5 file written as a run goes (a ``utube.writers.Writer``).

Layout (H5MD 1.1 where it fits; docs/output.md): ``/h5md`` metadata, the grains under
``/particles/all`` (position and velocity snapshots as ``{step, time, value}``), the
time series under ``/observables``, the scene and provenance under ``/parameters``.
Rows are buffered for at most ``flush_interval`` seconds, then appended and flushed,
so a killed run leaves a file that opens and holds everything up to its last flush.
After each complete append the group's ``utube_rows`` attribute says how many rows
are whole: readers never return a row that a failed write left half done.

Every write goes through one guard: an OSError (disk full, file too large, I/O error,
permission) becomes a ``WriteError`` naming the file and the cause, the run stops, the
file is marked "write-failed" if that can still be written, and the last checkpoint,
written beside the file and renamed only when whole, stays valid.
"""

from __future__ import annotations

import contextlib
import math
import os
import time
import uuid

import h5py
import numpy as np

from .. import checkpoint as ckpt
from .. import files
from .._core import __version__
from ..files import RunFileError, WriteError
from ..writers import RunInfo, Sample, Writer

__all__ = ["RunFile", "SERIES", "FLUSH_INTERVAL", "CHECKPOINT_WALL", "ROWS_ATTR"]

FLUSH_INTERVAL = 0.5  # seconds of wall time
CHECKPOINT_WALL = 120.0
ROWS_ATTR = "utube_rows"  # rows appended whole, on /observables and /particles/all

SERIES = (  # observable name, Sample/TimeSeries field, dtype, unit
    ("delta_y", "dy", np.float64, "d"),
    ("n_left", "n_left", np.int64, "1"),
    ("n_right", "n_right", np.int64, "1"),
    ("kinetic_energy", "kinetic_energy", np.float64, "m0 g d"),
    ("dy_surface", "dy_surface", np.float64, "d"),
)


def _check_writable(path: str, overwrite: bool) -> None:
    if os.path.isdir(path):
        raise RunFileError(f"output {path} is a directory")
    parent = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(parent):
        what = "is not a directory" if os.path.exists(parent) else "does not exist"
        raise RunFileError(f"cannot write {path}: {parent} {what}")
    if os.path.exists(path) and not overwrite:
        raise RunFileError(
            f"{path} already exists; a run is never overwritten by accident: "
            "resume it (utube run --resume) or pass --overwrite / overwrite=True"
        )
    if not os.access(parent, os.W_OK):
        raise RunFileError(f"cannot write {path}: directory {parent} is not writable")


def _resizable(
    group: h5py.Group, name: str, shape: tuple, dtype, unit: str | None, chunk_rows: int
) -> h5py.Dataset:
    fill = -1 if np.issubdtype(dtype, np.integer) else np.nan
    ds = group.create_dataset(
        name,
        shape=(0,) + shape,
        maxshape=(None,) + shape,
        dtype=dtype,
        chunks=(chunk_rows,) + shape,
        fillvalue=fill,
    )
    if unit is not None:
        ds.attrs["unit"] = unit
    return ds


def _time_dependent(
    parent: h5py.Group,
    name: str,
    shape: tuple,
    dtype,
    unit: str,
    chunk_rows: int,
    share: h5py.Group | None = None,
) -> h5py.Group:
    """An H5MD time-dependent element {step, time, value}; ``share``: another element
    whose step and time datasets this one links to (sampled together: one copy)."""
    g = parent.create_group(name)
    if share is None:
        _resizable(g, "step", (), np.int64, "1", max(chunk_rows, 1024))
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


class RunFile(Writer):
    """A run file open for writing. ``RunFile.create(path)`` makes a new one (before any
    work, so that an unwritable output fails first); ``settle`` records the settling;
    as a writer of ``Simulation.run`` it takes the run; ``utube.io.resume`` reopens one
    at its checkpoint. Statuses (root attribute ``utube_status``): created, settling,
    running, interrupted, failed, write-failed, complete."""

    snapshots = True
    handles_signals = True

    def __init__(
        self,
        path: str,
        h5: h5py.File,
        flush_interval: float = FLUSH_INTERVAL,
        checkpoint_wall: float | None = CHECKPOINT_WALL,
    ):
        self.path = path
        self.checkpoint_path = ckpt.checkpoint_path(path)
        self.h5 = h5
        self.flush_interval = flush_interval
        self.checkpoint_wall = checkpoint_wall
        self._rows: list[Sample] = []
        self._last_flush = time.monotonic()
        self._last_sample_step = -1
        self._last_snapshot_step = -1
        self._broken: WriteError | None = None

    # ---- the guard of every write ----
    @contextlib.contextmanager
    def _writing(self):
        if self._broken is not None:
            raise self._broken
        try:
            yield
        except WriteError as exc:
            self._broken = exc
            raise
        except (OSError, RuntimeError) as exc:
            self._broken = WriteError(self.path, exc)
            raise self._broken from None

    # ---- opening ----
    @classmethod
    def create(
        cls,
        path,
        overwrite: bool = False,
        flush_interval: float = FLUSH_INTERVAL,
        checkpoint_wall: float | None = CHECKPOINT_WALL,
        *,
        scene=None,
        seed=None,
        planned: dict | None = None,
    ) -> RunFile:
        """A new run file. With ``scene`` and ``seed`` (and the run's ``planned``
        duration and intervals, t0) the file holds them from its first moment, so that
        a run killed at any moment, even before settling, can be resumed from it."""
        path = os.fspath(path)
        _check_writable(path, overwrite)

        def header(h5):
            if scene is not None:
                files.write_parameters(h5, scene, int(seed or 0))
            for key, value in (planned or {}).items():
                h5.attrs[f"planned_{key}"] = math.nan if value is None else float(value)
            h5.attrs["utube_format"] = files.RUN_FORMAT
            h5.attrs["utube_format_version"] = files.FORMAT_VERSION
            h5.attrs["utube_run_id"] = uuid.uuid4().hex
            h5.attrs["utube_status"] = "created"
            md = h5.create_group("h5md")
            md.attrs["version"] = np.array([1, 1], dtype=np.int32)
            md.create_group("author").attrs["name"] = files.author()
            creator = md.create_group("creator")
            creator.attrs["name"] = "utube"
            creator.attrs["version"] = __version__

        # The header is written beside the path and renamed onto it: a run killed at
        # any moment leaves either no file or one that opens.
        try:
            files.ensure_room(path, 64 << 10, whole_file=True)
            files.atomic_h5(path, header)
            h5 = h5py.File(path, "a")
        except WriteError:
            raise
        except (OSError, ValueError) as exc:
            raise RunFileError(f"cannot create {path}: {files.h5_reason(exc)}") from None
        if overwrite and os.path.exists(ckpt.checkpoint_path(path)):
            os.unlink(ckpt.checkpoint_path(path))  # it belongs to the run being replaced
        return cls(path, h5, flush_interval, checkpoint_wall)

    @classmethod
    def reopen(
        cls,
        path,
        flush_interval: float = FLUSH_INTERVAL,
        checkpoint_wall: float | None = CHECKPOINT_WALL,
    ) -> RunFile:
        path = os.fspath(path)
        try:
            h5 = h5py.File(path, "a")
        except OSError as exc:
            raise RunFileError(f"cannot open {path} for writing: {files.h5_reason(exc)}") from None
        return cls(path, h5, flush_interval, checkpoint_wall)

    @property
    def run_id(self) -> str:
        return str(self.h5.attrs["utube_run_id"])

    @property
    def started(self) -> bool:
        return "observables" in self.h5

    def set_status(self, status: str, error: str | None = None) -> None:
        with self._writing():
            self.h5.attrs["utube_status"] = status
            if error is not None:
                self.h5.attrs["utube_error"] = error
            elif "utube_error" in self.h5.attrs:
                del self.h5.attrs["utube_error"]
            self.h5.flush()

    def _segment(self, sim) -> None:
        """Note in the file which code ran which stretch of it."""
        line = (
            f"from step {sim.step_count} (t = {sim.t:.6g} t0): utube {__version__}, "
            f"git {files.git_revision()}, vector path {sim.simd}, sort {sim.sort}, h5py {h5py.version.version}, "
            f"HDF5 {h5py.version.hdf5_version}"
        )
        old = [
            s.decode() if isinstance(s, bytes) else str(s)
            for s in self.h5.attrs.get("utube_segments", [])
        ]
        with self._writing():
            self.h5.attrs["utube_segments"] = old + [line]

    def _parameters(self, sim) -> None:
        """The scene, seed and provenance, written once (before settling, so that a run
        that fails or is killed there still says what it was)."""
        if "parameters" not in self.h5:
            with self._writing():
                files.write_parameters(self.h5, sim.scene, sim.seed)
                self.h5.flush()

    # ---- settling (before the run) ----
    def settle(self, sim, planned: dict | None = None, progress: bool = False):
        """``sim.settle()``, recorded in the file. ``planned``: the run's plan (duration,
        sample_interval, snapshot_interval, checkpoint_every in t0) kept on the root, so
        that a run killed while settling can be started again from its file alone. A
        blow-up while settling is written down like one while shaking."""
        from ..simulation import SimulationError

        self._parameters(sim)
        if planned:
            with self._writing():
                for key, value in planned.items():
                    self.h5.attrs[f"planned_{key}"] = math.nan if value is None else float(value)
        self.set_status("settling")
        try:
            res = sim.settle(progress=progress)
        except SimulationError as exc:
            self.record_failure(sim, exc)
            self.close()
            raise
        with self._writing():
            self.h5.attrs["settle_time"] = res.time
            self.h5.attrs["settle_kinetic_energy_per_grain"] = res.kinetic_energy_per_grain
            self.h5.attrs["settle_converged"] = res.converged
            self.h5.flush()
        return res

    # ---- the writer ----
    def begin(self, sim, info: RunInfo) -> None:
        if info.resumed:
            self._set_end(info.grid, info.duration)
            self._segment(sim)
            self.set_status("running")
            return
        if self.started:
            raise RunFileError(f"{self.path} already holds a run; continue it with resume()")
        with self._writing():
            self._layout(sim, info)
        self._segment(sim)
        self.set_status("running")

    def _layout(self, sim, info: RunInfo) -> None:
        f = self.h5
        scene = sim.scene
        self._parameters(sim)
        grid = info.grid
        run = f["parameters"].create_group("run")
        run.attrs["dt"] = scene.dt
        run.attrs["start_step"] = grid.start
        run.attrs["start_time"] = sim.t
        run.attrs["sample_steps"] = grid.sample
        run.attrs["sample_interval"] = float(info.sample_interval)
        run.attrs["snapshot_steps"] = grid.snapshot
        run.attrs["snapshot_interval"] = (
            math.nan if info.snapshot_interval is None else float(info.snapshot_interval)
        )
        self._set_end(grid, info.duration)
        run.attrs["checkpoint"] = os.path.basename(self.checkpoint_path)

        n = sim.n_grains
        part = f.create_group("particles/all")
        part.attrs[ROWS_ATTR] = np.int64(0)
        box = part.create_group("box")
        box.attrs["dimension"] = np.int32(2)
        box.attrs["boundary"] = np.array([b"none", b"none"])
        edges = box.create_dataset(
            "edges", data=np.array([scene.container.L_x, scene.container.L_y])
        )
        edges.attrs["unit"] = "d"
        box.attrs["container"] = scene.container.kind
        part.create_dataset("diameter", data=np.array(sim.diameters)).attrs["unit"] = "d"
        part.create_dataset("mass", data=np.array(sim.masses)).attrs["unit"] = "m0"
        pos = _time_dependent(part, "position", (n, 2), np.float64, "d", 1)
        _time_dependent(part, "velocity", (n, 2), np.float64, "d/t0", 1, share=pos)

        obs = f.create_group("observables")
        obs.attrs[ROWS_ATTR] = np.int64(0)
        first = None
        for name, _, dtype, unit in SERIES:
            g = _time_dependent(obs, name, (), dtype, unit, 1024, share=first)
            if first is None:
                first = g

    def _set_end(self, grid, duration: float) -> None:
        with self._writing():
            run = self.h5["parameters/run"]
            run.attrs["end_step"] = grid.end
            run.attrs["duration"] = float(duration)

    def sample(self, sim, row: Sample) -> None:
        self._rows.append(row)
        self._last_sample_step = row.step

    def tick(self, sim) -> None:
        if self._rows and time.monotonic() - self._last_flush >= self.flush_interval:
            self.flush()

    def flush(self) -> None:
        """Append the buffered rows and flush the file to the operating system."""
        with self._writing():
            files.ensure_room(self.path, 8 * len(SERIES) * len(self._rows) + (64 << 10))
            if self._rows:
                obs = self.h5["observables"]
                cols = list(zip(*self._rows))
                _append(obs["delta_y/step"], np.array(cols[0], dtype=np.int64))
                _append(obs["delta_y/time"], np.array(cols[1], dtype=np.float64))
                for k, (name, _, dtype, _) in enumerate(SERIES):
                    if name in obs:  # a resumed file from before dy_surface lacks it
                        _append(obs[name]["value"], np.array(cols[2 + k], dtype=dtype))
                obs.attrs[ROWS_ATTR] = np.int64(obs["delta_y/step"].shape[0])
                self._rows.clear()
            self.h5.flush()
        self._last_flush = time.monotonic()

    def snapshot(self, sim) -> None:
        with self._writing():
            files.ensure_room(self.path, 32 * sim.n_grains + (64 << 10))
            part = self.h5["particles/all"]
            _append(part["position/step"], [sim.step_count])
            _append(part["position/time"], [sim.t])
            _append(part["position/value"], np.ascontiguousarray(sim.positions)[None])
            _append(part["velocity/value"], np.ascontiguousarray(sim.velocities)[None])
            part.attrs[ROWS_ATTR] = np.int64(part["position/step"].shape[0])
        self._last_snapshot_step = sim.step_count
        self.flush()

    @property
    def series_rows(self) -> int:
        return int(self.h5["observables"].attrs.get(ROWS_ATTR, 0)) + len(self._rows)

    @property
    def snapshot_rows(self) -> int:
        return int(self.h5["particles/all"].attrs.get(ROWS_ATTR, 0))

    def checkpoint(self, sim) -> None:
        """Flush the run, make it durable, then write the checkpoint that points at its
        rows: the checkpoint never refers to rows the file might not hold."""
        self.flush()
        with self._writing():
            files.fsync(self.path)
            ckpt.write_checkpoint(
                self.checkpoint_path,
                sim.scene,
                sim.seed,
                sim.get_state(),
                sim.diameters,
                sim.masses,
                attrs={
                    "run_id": self.run_id,
                    "series_rows": self.series_rows,
                    "last_sample_step": self._last_sample_step,
                    "snapshot_rows": self.snapshot_rows,
                    "last_snapshot_step": self._last_snapshot_step,
                },
            )

    def end(self, sim, status: str, error: BaseException | None = None) -> None:
        try:
            if status == "complete":
                # The final state is always kept, whatever the snapshot interval.
                if self._last_snapshot_step != sim.step_count:
                    self.snapshot(sim)
                self.checkpoint(sim)
                self.set_status("complete")
            elif status == "failed":
                self.record_failure(sim, error)
            elif status == "write-failed":
                self._mark_write_failed(error)
            elif error is None:  # a clean stop (SIGINT, SIGTERM)
                self.checkpoint(sim)
                self.set_status("interrupted")
            else:  # a second Ctrl-C or an error elsewhere: keep what can be kept
                with contextlib.suppress(Exception):
                    self.flush()
                    self.set_status("interrupted")
        finally:
            self.close()

    def _mark_write_failed(self, error) -> None:
        """Best effort: the disk may still take a small attribute (HDF5 reuses freed
        space), or not; either way the rows already counted stay readable."""
        self._broken = None
        self._rows.clear()
        with contextlib.suppress(Exception):
            self.h5.attrs["utube_status"] = "write-failed"
            self.h5.attrs["utube_error"] = str(error)
            self.h5.flush()

    def record_failure(self, sim, exc: BaseException) -> None:
        """Keep the rows so far and the failed state (under /failure) for diagnosis."""
        self.flush()
        with self._writing():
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
        if not self.h5.id.valid:
            return
        try:
            if self._broken is None:
                self.flush()
        except WriteError:
            self._mark_write_failed(self._broken)
        finally:
            with contextlib.suppress(Exception):
                self.h5.close()

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.close()
            return
        # Already failing: keep what can be kept, and let the original error through.
        with contextlib.suppress(Exception):
            self.close()
