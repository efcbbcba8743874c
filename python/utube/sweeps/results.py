"""A sweep's files: ``series.h5`` (every run's series with its scene and seed) and the
per-value tables (docs/sweeps.md, docs/analysis.md).

One format, one writer: ``utube.sweeps.write_sweep`` (``sweeps.report``) writes
``summary.csv``, ``runs.csv`` and ``series.h5`` for ``utube sweep`` and, through its
sweep file, for ``utube figure``; ``write_results`` writes tagged runs through it.
``write_series_file`` writes the ``series.h5`` layout, ``read_results`` /
``load_results`` read one back.
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence

from .. import io
from .._core import __version__
from ..scene import Scene
from ..series import TimeSeries
from .jobs import Job, JobResult
from .report import RUN_COLUMNS, SUMMARY_COLUMNS, write_sweep
from .spec import SweepSpec

# The one format's columns (its writer's, sweeps.report); RUNS_COLUMNS, the old name.
RUNS_COLUMNS = RUN_COLUMNS

__all__ = [
    "write_series_file",
    "write_results",
    "read_results",
    "load_results",
    "group_by_value",
    "SUMMARY_COLUMNS",
    "RUNS_COLUMNS",
]


def write_series_file(path, entries, *, parameter: str = "", spec_text: str | None = None) -> None:
    """Write ``series.h5`` atomically: one group ``/runs/NNN`` per ``(series, attrs)`` of
    ``entries``, in order, with the root's version, parameter, creation time and the
    sweep file's text (``spec_text``)."""

    def write(f):
        f.attrs["utube_version"] = __version__
        f.attrs["parameter"] = parameter
        f.attrs["created"] = time.strftime("%Y-%m-%dT%H:%M:%S%z")
        if spec_text is not None:
            f.attrs["sweep"] = spec_text
        runs = f.create_group("runs")
        width = max(3, len(str(len(entries) - 1)))
        for k, (series, attrs) in enumerate(entries):
            g = runs.create_group(f"{k:0{width}d}")
            for name, arr in series.to_dict().items():
                g.create_dataset(name, data=arr)
            g.attrs.update(attrs)

    io.files.atomic_h5(path, write)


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
    """Write runs tagged with ``parameter`` into ``directory`` as a sweep does:
    ``summary.csv``, ``runs.csv`` and ``series.h5`` with the columns and attributes of
    ``utube sweep`` (docs/sweeps.md), through its one writer,
    :func:`utube.sweeps.write_sweep`, on a sweep of those runs (their first scene as
    base, one unnamed reading). The runs must share their duration, sampling and late
    window. ``basename`` prefixes the file names; ``spec_text`` is stored as the
    sweep's text. Returns the paths written."""
    if not results:
        raise ValueError("write_results: no runs")
    first = results[0].job
    for r in results:
        j = r.job
        if parameter not in j.tag_dict:
            raise ValueError(f"job has no tag {parameter!r} (its tags: {sorted(j.tag_dict)})")
        got = (j.duration, j.sample_interval, j.window, j.window_time)
        want = (first.duration, first.sample_interval, first.window, first.window_time)
        if got != want:
            raise ValueError(
                "write_results: the runs differ in (duration, sample_interval, window, "
                f"window_time): {want} and {got}"
            )
    directory = os.fspath(directory)
    spec = SweepSpec(
        base=first.scene,
        base_name="",
        parameter=parameter,
        values=tuple(v for v, _ in group_by_value(results, parameter)),
        seeds=tuple(sorted({r.job.seed for r in results})),
        duration=first.duration,
        sample_interval=first.sample_interval,
        window=first.window,
        window_time=first.window_time,
        output=directory,
        workers=None,
        scheduler=None,
        outer_width="keep",
        text=spec_text or "",
        prefix=basename,
    )
    return write_sweep(spec, [r.job for r in results], list(results), directory, figure=False)


def load_results(path: str | os.PathLike) -> list[JobResult]:
    """The runs of a ``series.h5`` as JobResults: their jobs rebuilt from the stored
    scene, seed, duration, sampling, window, late-time window and tags, their status,
    error and late-time estimates as the sweep made them (``sweeps.jobs``), e.g. to
    re-plot a figure or recompute a summary from the series alone."""
    import ast
    import math

    from .jobs import _result

    out = []
    for rec in read_results(path):
        window_time = rec.get("window_time", math.nan)
        job = Job(
            rec["scene"],
            seed=int(rec["seed"]),
            duration=float(rec["duration"]),
            sample_interval=float(rec["sample_interval"]),
            window=float(rec["window"]),
            window_time=None if math.isnan(window_time) else float(window_time),
            tags=ast.literal_eval(rec["tags"]),
        )
        fields = {k: rec[k] for k in ("status", "error", "kept") if k in rec}
        if "error" in fields:
            fields["error"] = fields["error"] or None
        if "kept" in fields:
            fields["kept"] = bool(fields["kept"])
        out.append(
            _result(
                job,
                rec["series"],
                n_grains=int(rec["n_grains"]),
                settle_time=float(rec["settle_time"]),
                settle_converged=bool(rec["settle_converged"]),
                wall_time=float(rec["wall_time"]),
                **fields,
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
