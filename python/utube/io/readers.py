"""Reading run files: the series, the snapshots, the scene, the status (docs/output.md).

Readers return only rows that were written whole: the group's ``utube_rows`` count
(written after the rows it counts; the datasets are laid out for the whole run, so
past it they hold the fill value), bounded by what every dataset holds and cut at the
first row that reads as the fill value (files of older versions, written by appends).
Files that are truncated or corrupt are reported as such.
"""

from __future__ import annotations

import os

import numpy as np

from ..series import TimeSeries
from . import files
from .files import RUN_FORMAT, RunFileError
from .runfile import AIR_PRESSURE, COLUMN_ATTR, ROWS_ATTR, SERIES

__all__ = [
    "read_series",
    "read_snapshots",
    "read_air_pressure",
    "read_scene",
    "read_status",
    "read_error",
    "rows_held",
    "read_column",
]


def rows_held(datasets, committed=None) -> int:
    """Rows present and whole in all of ``datasets`` (the first two: step and time). A
    run killed inside a flush can leave the last row in some datasets and not in
    others, or a row that reads as the fill value (step -1, time NaN, counts -1): such
    trailing rows are cut off; ``committed`` (the group's row count) bounds the rest."""
    n = min(d.shape[0] for d in datasets)
    if committed is not None:
        n = min(n, int(committed))
    if n <= 0:
        return 0
    ok = (datasets[0][:n] >= 0) & np.isfinite(datasets[1][:n])
    for d in datasets[2:]:
        if np.issubdtype(d.dtype, np.integer):
            a = d[:n]
            ok &= (a >= 0).reshape(n, -1).all(axis=1)
    bad = np.flatnonzero(~ok)
    return n if len(bad) == 0 else int(bad[0])


def _reading(path, fn):
    """Run ``fn(h5file)`` on a run file opened to read; HDF5 errors inside say so."""
    with files.reading(path, live=True) as f:
        files.require(f, os.fspath(path), RUN_FORMAT)
        return fn(f)


def read_series(path) -> TimeSeries:
    """The time series of a run file, as far as it was written (also of a run still
    going: then as of its last flush)."""

    def read(f):
        if "observables" not in f:
            return TimeSeries.empty()
        obs = f["observables"]
        held = [(name, fld) for name, fld, *_ in SERIES if name in obs]  # older files lack some
        ds = [obs["delta_y/step"], obs["delta_y/time"]] + [obs[n]["value"] for n, _ in held]
        n = rows_held(ds, obs.attrs.get(ROWS_ATTR))
        return TimeSeries(t=ds[1][:n], **{fld: obs[name]["value"][:n] for name, fld in held})

    return _reading(path, read)


def read_snapshots(path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t (S,), positions (S, N, 2), velocities (S, N, 2)) of a run file."""

    def read(f):
        if "particles/all/position" not in f:
            return np.zeros(0), np.zeros((0, 0, 2)), np.zeros((0, 0, 2))
        part = f["particles/all"]
        ds = [
            part["position/step"],
            part["position/time"],
            part["position/value"],
            part["velocity/value"],
        ]
        n = rows_held(ds, part.attrs.get(ROWS_ATTR))
        return ds[1][:n], ds[2][:n], ds[3][:n]

    return _reading(path, read)


def read_air_pressure(path) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(t (S,), p (S, ny, nx) = P / P0 (NaN outside the gas), edges_x (nx + 1,),
    edges_y (ny + 1,)) at the snapshots of a run with air; a RunFileError for a run
    without."""

    def read(f):
        if AIR_PRESSURE not in f:
            raise RunFileError(f"{path} holds no air pressure (a run without air.model = 'darcy')")
        part, g = f["particles/all"], f[AIR_PRESSURE]
        ds = [g["step"], g["time"], part["position/value"], g["value"]]
        n = rows_held(ds, part.attrs.get(ROWS_ATTR))
        return ds[1][:n], ds[3][:n], g["edges_x"][()], g["edges_y"][()]

    return _reading(path, read)


def read_column(path, name: str, spec=None):
    """(t (S,), values (S, ...), spec(group)) of the snapshot column ``/fields/NAME``
    that a layer above added (``RunFile.add_column``), as far as it was written;
    ``spec``: a function of the column's HDF5 group read with it (None: None)."""

    def read(f):
        key = f"fields/{name}"
        if key not in f or COLUMN_ATTR not in f[key].attrs:
            raise RunFileError(f"{path} holds no snapshot column {name}")
        part, g = f["particles/all"], f[key]
        ds = [g["step"], g["time"], part["position/value"], g["value"]]
        n = rows_held(ds, part.attrs.get(ROWS_ATTR))
        return ds[1][:n], ds[3][:n], None if spec is None else spec(g)

    return _reading(path, read)


def read_scene(path):
    """(scene, seed) of a run file or a checkpoint."""
    with files.reading(path, live=True) as f:
        fmt = f.attrs.get("utube_format")
        if fmt not in (RUN_FORMAT, files.CHECKPOINT_FORMAT) or "parameters" not in f:
            raise RunFileError(
                f"{path} is not a utube run file or checkpoint"
                + (" with its scene (stopped before it was written)" if fmt == RUN_FORMAT else "")
            )
        return files.read_parameters(f, os.fspath(path))


def read_status(path) -> str:
    """The status of a run file: created, settling, running (or killed while running),
    interrupted, failed, write-failed, complete."""
    return _reading(path, lambda f: files.text(f.attrs["utube_status"]))


def read_error(path) -> str | None:
    """The error a failed run file recorded (None if it has none)."""

    def read(f):
        err = f.attrs.get("utube_error")
        return None if err is None else str(err)

    return _reading(path, read)
