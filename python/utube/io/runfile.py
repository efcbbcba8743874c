"""The run file: an HDF5 file written as a run goes (a ``utube.writers.Writer``).

Layout (H5MD 1.1 where it fits; docs/output.md): ``/h5md`` metadata, the grains under
``/particles/all`` (position and velocity snapshots as ``{step, time, value}``), the
time series under ``/observables``, the scene and provenance under ``/parameters``, and
with air the gas's pressure at each snapshot under ``/fields/air_pressure``.
Rows are buffered for at most ``flush_interval`` seconds, then written and flushed,
so a killed run leaves a file that opens and holds everything up to its last flush.

A kill at any moment, between any two of HDF5's writes, leaves a file that opens: HDF5
changes a file's structure (a new group, dataset or attribute, a resize) in several
writes, so every such change is made on a copy renamed onto the path; the datasets
are laid out for the whole run when it begins (allocated, holding the fill value), and
while it goes only rows, the groups' ``utube_rows`` counts and the fixed-length status
are written, in place, which changes no structure. ``utube_rows`` is written after the
rows it counts: readers never return a row that a kill or a failed write left half
done (tests/test_crash_consistency.py replays every prefix of a run's writes).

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

from .._core import __version__
from ..writers import RunInfo, Sample, Writer
from . import checkpoint as ckpt
from . import files
from .files import RunFileError, WriteError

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
    group: h5py.Group, name: str, shape: tuple, dtype, unit: str | None, chunk_rows: int, rows: int
) -> h5py.Dataset:
    """A dataset of ``rows`` rows allocated now (filled with the fill value), so that
    writing rows into it later changes no HDF5 structure; resizable for a run that is
    extended."""
    fill = -1 if np.issubdtype(dtype, np.integer) else np.nan
    dcpl = h5py.h5p.create(h5py.h5p.DATASET_CREATE)
    dcpl.set_alloc_time(h5py.h5d.ALLOC_TIME_EARLY)
    ds = group.create_dataset(
        name,
        shape=(rows,) + shape,
        maxshape=(None,) + shape,
        dtype=dtype,
        chunks=(chunk_rows,) + shape,
        fillvalue=fill,
        dcpl=dcpl,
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
    rows: int,
    share: h5py.Group | None = None,
) -> h5py.Group:
    """An H5MD time-dependent element {step, time, value}; ``share``: another element
    whose step and time datasets this one links to (sampled together: one copy)."""
    g = parent.create_group(name)
    if share is None:
        _resizable(g, "step", (), np.int64, "1", max(chunk_rows, 1024), rows)
        _resizable(g, "time", (), np.float64, "t0", max(chunk_rows, 1024), rows)
    else:
        g["step"] = share["step"]
        g["time"] = share["time"]
    _resizable(g, "value", shape, dtype, unit, chunk_rows, rows)
    return g


def rows_after(grid, every: int, step: int) -> int:
    """Rows a run on ``grid`` writes after ``step`` when it samples ``every`` steps
    from the start (0: only at the end): one at each multiple between, one at the end."""
    if step >= grid.end:
        return 0
    if every == 0:
        return 1
    return (grid.end - 1 - grid.start) // every - (step - grid.start) // every + 1


AIR_PRESSURE = "fields/air_pressure"  # with air: p = P / P0 at each snapshot
COLUMN_ATTR = "utube_column"  # on /fields/NAME: a snapshot column a layer above computes

# Snapshot columns that layers above the file layer compute (utube.analysis.fields):
# kind -> factory(group) -> compute(sim), so that a resumed run computes them again.
_COLUMN_KINDS: dict = {}


def register_column(kind: str, factory) -> None:
    """Register how a snapshot column of ``kind`` is computed: ``factory(group)`` (the
    column's HDF5 group, with the attributes and data ``RunFile.add_column`` stored)
    returns ``compute(sim) -> array``. Called by the module that defines the column
    when it is imported; ``resume`` needs it for a file holding such a column."""
    _COLUMN_KINDS[kind] = factory


def _column_names(f: h5py.File) -> list[str]:
    """The added snapshot columns of a file, in the order they are written."""
    if "fields" not in f:
        return []
    g = f["fields"]
    return sorted(k for k in g if COLUMN_ATTR in g[k].attrs)


def _groups(f: h5py.File) -> list[tuple[h5py.Group, list[h5py.Dataset]]]:
    """The two groups of rows and every dataset of each (step and time first); the
    gas's pressure, when the run has air, is a snapshot column counted with the grains'."""
    obs, part = f["observables"], f["particles/all"]
    series = [n for n, *_ in SERIES if n in obs]  # a file from before dy_surface lacks it
    snapshots = [part[n]["value"] for n in ("position", "velocity")]
    if AIR_PRESSURE in f:
        snapshots.append(f[AIR_PRESSURE]["value"])
    snapshots += [f["fields"][name]["value"] for name in _column_names(f)]
    return [
        (obs, [obs["delta_y/step"], obs["delta_y/time"]] + [obs[n]["value"] for n in series]),
        (part, [part["position/step"], part["position/time"]] + snapshots),
    ]


def _open(path: str) -> h5py.File:
    """The run file opened to write (one place: tests record every write through it)."""
    return h5py.File(path, "a")


class RunFile(Writer):
    """A run file open for writing. ``RunFile.create(path)`` makes a new one (before any
    work, so that an unwritable output fails first); ``settle`` records the settling;
    as a writer of ``Simulation.run`` it takes the run; ``utube.io.resume`` reopens one
    at its checkpoint. Statuses (root attribute ``utube_status``): created, settling,
    running, interrupted, failed, write-failed, complete.

    A kill at any moment leaves a file that opens (docs/output.md): every change of the
    file's structure is made on a copy renamed onto the path (``_restructure``); while
    the run goes, rows are written into datasets allocated for the whole run when it is
    laid out, and the row counts and the status are rewritten in place, which changes
    no structure."""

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
        self._resume_rows: tuple[int, int] | None = None
        self._broken: WriteError | None = None
        # Added snapshot columns: name -> (kind, shape, unit, attrs, data) before the
        # run is laid out, and name -> compute(sim) for every column the file holds.
        self._new_columns: dict = {}
        self._compute: dict = {}

    # ---- added snapshot columns ----
    def add_column(
        self, name: str, *, kind: str, shape: tuple, unit: str, attrs: dict, data: dict, compute
    ) -> None:
        """One more array to write at every snapshot, as ``/fields/NAME`` {step, time,
        value} sharing the snapshots' step and time: ``compute(sim)`` gives its value
        (float64, ``shape``). ``attrs`` and ``data`` (arrays) are stored in its group;
        ``kind`` names the ``register_column`` factory that computes it again on resume.
        Only before the run begins."""
        if self.started:
            raise RunFileError(f"{self.path}: columns are added before the run begins")
        if name in self._new_columns or name == "air_pressure":
            raise RunFileError(f"{self.path}: a snapshot column {name!r} is already there")
        self._new_columns[name] = (kind, tuple(shape), unit, dict(attrs), dict(data))
        self._compute[name] = compute

    def _resolve_columns(self) -> None:
        """A compute for each column the file holds (a resumed run: from its kind)."""
        for name in _column_names(self.h5):
            if name in self._compute:
                continue
            group = self.h5["fields"][name]
            kind = files.text(group.attrs[COLUMN_ATTR])
            factory = _COLUMN_KINDS.get(kind)
            if factory is None:
                raise RunFileError(
                    f"{self.path}: its snapshots hold /fields/{name}, computed by {kind}: "
                    f"import {kind} (it registers the column) before resuming"
                )
            self._compute[name] = factory(group)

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

    def _restructure(self, edit, payload: int = 0) -> None:
        """``edit(h5)`` on a copy of the file renamed onto it (``files.atomic_h5``):
        the file is closed meanwhile, so its rows and counts on disk are the latest.
        ``payload``: the bytes the edit allocates (room is checked for them and the
        copy)."""
        with self._writing():
            self.h5.close()
            self.h5 = None
            try:
                files.ensure_room(
                    self.path, os.path.getsize(self.path) + payload, whole_file=True, factor=1.25
                )
                self.h5 = files.atomic_h5(self.path, edit, edit=True, opener=_open)
            finally:
                if self.h5 is None:  # the edit failed: the file at the path is the old one
                    self.h5 = _open(self.path)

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
            h5.attrs["utube_status"] = files.status_value("created")
            md = h5.create_group("h5md")
            md.attrs["version"] = np.array([1, 1], dtype=np.int32)
            md.create_group("author").attrs["name"] = files.author()
            creator = md.create_group("creator")
            creator.attrs["name"] = "utube"
            creator.attrs["version"] = __version__

        try:
            files.ensure_room(path, 64 << 10, whole_file=True)
            h5 = files.atomic_h5(path, header, opener=_open)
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
            h5 = _open(path)
        except OSError as exc:
            raise RunFileError(f"cannot open {path} for writing: {files.h5_reason(exc)}") from None
        return cls(path, h5, flush_interval, checkpoint_wall)

    @property
    def run_id(self) -> str:
        return str(self.h5.attrs["utube_run_id"])

    @property
    def started(self) -> bool:
        return "observables" in self.h5

    # ---- the status ----
    def set_status(self, status: str, error: str | None = None) -> None:
        """The status, rewritten in place where that changes no structure (a status
        stored fixed-length, no error message to add or remove), else on a copy."""
        attrs = self.h5.attrs
        if error is None and "utube_error" not in attrs and self._status_in_place():
            with self._writing():
                attrs.modify("utube_status", files.status_value(status))
                self.h5.flush()
            return
        self._restructure(lambda f: _put_status(f, status, error))

    def _status_in_place(self) -> bool:
        return self.h5.attrs.get_id("utube_status").dtype == files.STATUS_DTYPE

    def _segment_line(self, sim) -> str:
        """Which code ran which stretch of the file."""
        return (
            f"from step {sim.step_count} (t = {sim.t:.6g} t0): utube {__version__}, "
            f"git {files.git_revision()}, vector path {sim.simd}, sort {sim.sort}, "
            f"h5py {h5py.version.version}, HDF5 {h5py.version.hdf5_version}"
        )

    # ---- settling (before the run) ----
    def settle(self, sim, planned: dict | None = None, progress: bool = False):
        """``sim.settle()``, recorded in the file. ``planned``: the run's plan (duration,
        sample_interval, snapshot_interval, checkpoint_every in t0) kept on the root, so
        that a run killed while settling can be started again from its file alone. A
        blow-up while settling is written down like one while shaking. The scene, seed
        and provenance are written before settling, so that a run that fails or is
        killed there still says what it was."""
        from ..simulation import SimulationError

        def before(f):
            if "parameters" not in f:
                files.write_parameters(f, sim.scene, sim.seed)
            for key, value in (planned or {}).items():
                f.attrs[f"planned_{key}"] = math.nan if value is None else float(value)
            _put_status(f, "settling")

        self._restructure(before)
        try:
            res = sim.settle(progress=progress)
        except SimulationError as exc:
            self.record_failure(sim, exc)
            self.close()
            raise

        def after(f):
            f.attrs["settle_time"] = res.time
            f.attrs["settle_kinetic_energy_per_grain"] = res.kinetic_energy_per_grain
            f.attrs["settle_converged"] = res.converged

        self._restructure(after)
        return res

    # ---- the writer ----
    def begin(self, sim, info: RunInfo) -> None:
        grid = info.grid
        line = self._segment_line(sim)
        if info.resumed:
            kept = self._resume_rows or (self.series_rows, self.snapshot_rows)
            step = sim.step_count
            rows = (
                kept[0] + rows_after(grid, grid.sample, step),
                kept[1] + rows_after(grid, grid.snapshot, step),
            )

            def resumed(f):
                for (group, _), n in zip(_groups(f), kept):  # back to the checkpoint's
                    group.attrs[ROWS_ATTR] = np.int64(n)
                if "failure" in f:
                    del f["failure"]
                _set_end(f, grid, info.duration)
                _allocate(f, rows)
                _add_segment(f, line)
                _put_status(f, "running")

            self._resolve_columns()
            self._restructure(resumed, _bytes_to_allocate(self.h5, rows))
            return
        if self.started:
            raise RunFileError(f"{self.path} already holds a run; continue it with resume()")
        rows = tuple(
            1 + rows_after(grid, every, grid.start) for every in (grid.sample, grid.snapshot)
        )

        def layout(f):
            if "parameters" not in f:
                files.write_parameters(f, sim.scene, sim.seed)
            _layout(f, sim, info, os.path.basename(self.checkpoint_path), rows)
            _add_columns(f, self._new_columns, rows[1])
            _add_segment(f, line)
            _put_status(f, "running")

        n = sim.n_grains
        extra = sum(8 * int(np.prod(c[1])) for c in self._new_columns.values())
        self._restructure(layout, rows[0] * 8 * (2 + len(SERIES)) + rows[1] * (n * 16 * 2 + extra))

    def resume_at(self, rows: int, snapshots: int, last_sample: int, last_snapshot: int) -> None:
        """Continue after the checkpoint's rows (the ones after it are redone): checked
        here, written with the rest of the resume by ``begin``."""
        for (group, datasets), n, last_step in zip(
            _groups(self.h5), (rows, snapshots), (last_sample, last_snapshot)
        ):
            held = min(min(d.shape[0] for d in datasets), int(group.attrs.get(ROWS_ATTR, 0)))
            if held < n or (n > 0 and int(datasets[0][n - 1]) != last_step):
                raise RunFileError(
                    f"{self.path} does not hold the {n} rows of {group.name} its "
                    f"checkpoint refers to (it has {held}): the file was damaged"
                )
        self._resolve_columns()
        self._resume_rows = (rows, snapshots)
        self._last_sample_step, self._last_snapshot_step = last_sample, last_snapshot

    def sample(self, sim, row: Sample) -> None:
        self._rows.append(row)
        self._last_sample_step = row.step

    def tick(self, sim) -> None:
        if self._rows and time.monotonic() - self._last_flush >= self.flush_interval:
            self.flush()

    def _put_rows(self, which: int, columns) -> None:
        """Rows written into the allocated datasets of group ``which`` (0: the series,
        1: the snapshots; ``_groups``), then counted (in place)."""
        group, datasets = _groups(self.h5)[which]
        n = int(group.attrs[ROWS_ATTR])
        k = len(columns[0])
        if n + k > datasets[0].shape[0]:  # more rows than planned: never expected
            raise RunFileError(
                f"{self.path}: {group.name} was laid out for {datasets[0].shape[0]} rows, "
                f"the run writes row {n + k}"
            )
        for d, col in zip(datasets, columns):
            d[n : n + k] = col
        group.attrs.modify(ROWS_ATTR, np.int64(n + k))

    def flush(self) -> None:
        """Write the buffered rows and flush the file to the operating system."""
        with self._writing():
            if self._rows:
                obs = self.h5["observables"]
                cols = list(zip(*self._rows))
                columns = [np.array(cols[0], dtype=np.int64), np.array(cols[1], dtype=np.float64)]
                for k, (name, _, dtype, _) in enumerate(SERIES):
                    if name in obs:  # a resumed file from before dy_surface lacks it
                        columns.append(np.array(cols[2 + k], dtype=dtype))
                self._put_rows(0, columns)
                self._rows.clear()
            self.h5.flush()
        self._last_flush = time.monotonic()

    def snapshot(self, sim) -> None:
        with self._writing():
            columns = [
                np.array([sim.step_count]),
                np.array([sim.t]),
                np.ascontiguousarray(sim.positions)[None],
                np.ascontiguousarray(sim.velocities)[None],
            ]
            if AIR_PRESSURE in self.h5:
                columns.append(np.array(sim.air.pressure)[None])
            for name in _column_names(self.h5):
                columns.append(np.asarray(self._compute[name](sim), dtype=np.float64)[None])
            self._put_rows(1, columns)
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
        """Best effort: the status in place (it needs no room), then the message on a
        copy if there is room for one; either way the rows already counted stay
        readable."""
        self._broken = None
        self._rows.clear()
        with contextlib.suppress(Exception):
            if self._status_in_place():
                self.h5.attrs.modify("utube_status", files.status_value("write-failed"))
                self.h5.flush()
            self._restructure(lambda f: _put_status(f, "write-failed", str(error)))
        self._broken = None

    def record_failure(self, sim, exc: BaseException) -> None:
        """Keep the rows so far and the failed state (under /failure) for diagnosis."""
        self.flush()
        state = {
            "position": (np.array(sim.positions), "d"),
            "velocity": (np.array(sim.velocities), "d/t0"),
            "force": (np.array(sim.forces), "m0 g"),
        }

        def failure(f):
            if "failure" in f:
                del f["failure"]
            g = f.create_group("failure")
            g.attrs["message"] = str(exc)
            g.attrs["step"] = sim.step_count
            g.attrs["time"] = sim.t
            for name, (value, unit) in state.items():
                g.create_dataset(name, data=value).attrs["unit"] = unit
            _put_status(f, "failed", str(exc))

        self._restructure(failure, sum(v.nbytes for v, _ in state.values()))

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


# ---- structure: only ever on a copy of the file (RunFile._restructure) -------------------
def _add_columns(f: h5py.File, columns: dict, rows: int) -> None:
    """The added snapshot columns (``RunFile.add_column``), laid out for ``rows``."""
    pos = f["particles/all/position"]
    for name, (kind, shape, unit, attrs, data) in columns.items():
        g = _time_dependent(f, f"fields/{name}", shape, np.float64, unit, 1, rows, share=pos)
        g.attrs[COLUMN_ATTR] = kind
        for key, value in attrs.items():
            g.attrs[key] = value
        for key, value in data.items():
            g.create_dataset(key, data=np.asarray(value))


def _put_status(f: h5py.File, status: str, error: str | None = None) -> None:
    f.attrs["utube_status"] = files.status_value(status)
    if error is not None:
        f.attrs["utube_error"] = error
    elif "utube_error" in f.attrs:
        del f.attrs["utube_error"]


def _add_segment(f: h5py.File, line: str) -> None:
    old = [files.text(s) for s in f.attrs.get("utube_segments", [])]
    f.attrs["utube_segments"] = old + [line]


def _set_end(f: h5py.File, grid, duration: float) -> None:
    run = f["parameters/run"]
    run.attrs["end_step"] = grid.end
    run.attrs["duration"] = float(duration)


def _allocate(f: h5py.File, rows: tuple[int, int]) -> None:
    """Every dataset of the two groups made ``rows`` long (series, snapshots): a run is
    extended, or a file from before the datasets were allocated for the whole run.
    Rows past the counted ones are refilled with the fill value."""
    for (group, datasets), n in zip(_groups(f), rows):
        counted = int(group.attrs.get(ROWS_ATTR, 0))
        for d in datasets:
            d.resize(max(n, counted), axis=0)
            _fill_from(d, counted)


def _fill_from(d: h5py.Dataset, start: int, block_bytes: int = 16 << 20) -> None:
    """Rows ``start:`` set to the fill value, in blocks of whole arrays (h5py writes a
    scalar broadcast to a selection one element at a time), which also allocates their
    chunks in a dataset whose chunks are allocated on first write (older files)."""
    row = d.dtype.itemsize * int(np.prod(d.shape[1:]))
    step = max(1, block_bytes // max(row, 1))
    for a in range(start, d.shape[0], step):
        b = min(a + step, d.shape[0])
        d[a:b] = np.full((b - a,) + d.shape[1:], d.fillvalue, dtype=d.dtype)


def _bytes_to_allocate(f: h5py.File, rows: tuple[int, int]) -> int:
    total = 0
    for (_, datasets), n in zip(_groups(f), rows):
        for d in datasets:
            total += max(0, n - d.shape[0]) * d.dtype.itemsize * int(np.prod(d.shape[1:]))
    return total


def _dt_over_tcol(scene) -> float:
    """dt / t_col of the run (NaN for an overdamped contact law, which has no t_col)."""
    from ..physics import OverdampedError

    try:
        return scene.dt / scene.t_col
    except OverdampedError:
        return math.nan


def _layout(f: h5py.File, sim, info: RunInfo, checkpoint_name: str, rows: tuple[int, int]) -> None:
    scene = sim.scene
    grid = info.grid
    run = f["parameters"].create_group("run")
    run.attrs["dt"] = scene.dt
    run.attrs["dt_over_tcol"] = _dt_over_tcol(scene)
    run.attrs["start_step"] = grid.start
    run.attrs["start_time"] = sim.t
    run.attrs["sample_steps"] = grid.sample
    run.attrs["sample_interval"] = float(info.sample_interval)
    run.attrs["snapshot_steps"] = grid.snapshot
    run.attrs["snapshot_interval"] = (
        math.nan if info.snapshot_interval is None else float(info.snapshot_interval)
    )
    _set_end(f, grid, info.duration)
    run.attrs["checkpoint"] = checkpoint_name

    n = sim.n_grains
    part = f.create_group("particles/all")
    part.attrs[ROWS_ATTR] = np.int64(0)
    box = part.create_group("box")
    box.attrs["dimension"] = np.int32(2)
    box.attrs["boundary"] = np.array([b"none", b"none"])
    edges = box.create_dataset("edges", data=np.array([scene.container.L_x, scene.container.L_y]))
    edges.attrs["unit"] = "d"
    box.attrs["container"] = scene.container.kind
    part.create_dataset("diameter", data=np.array(sim.diameters)).attrs["unit"] = "d"
    part.create_dataset("mass", data=np.array(sim.masses)).attrs["unit"] = "m0"
    pos = _time_dependent(part, "position", (n, 2), np.float64, "d", 1, rows[1])
    _time_dependent(part, "velocity", (n, 2), np.float64, "d/t0", 1, rows[1], share=pos)
    if sim.air is not None:
        air = sim.air
        g = _time_dependent(f, AIR_PRESSURE, air.shape, np.float64, "P0", 1, rows[1], share=pos)
        g.attrs["ambient_pressure"] = scene.air.pressure
        g.attrs["ambient_pressure_unit"] = "Pa"
        for name, edges in (("edges_x", air.edges_x), ("edges_y", air.edges_y)):
            g.create_dataset(name, data=np.array(edges)).attrs["unit"] = "d"

    obs = f.create_group("observables")
    obs.attrs[ROWS_ATTR] = np.int64(0)
    first = None
    for name, _, dtype, unit in SERIES:
        g = _time_dependent(obs, name, (), dtype, unit, 1024, rows[0], share=first)
        if first is None:
            first = g
