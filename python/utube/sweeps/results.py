"""A sweep's files: ``series.h5`` (every run's series with its scene and seed) and the
per-value tables that the paper figures write (docs/sweeps.md, docs/analysis.md).

``write_series_file`` is the one writer of ``series.h5`` (the sweep report uses it too),
``read_results`` / ``load_results`` read one back.
"""

from __future__ import annotations

import csv
import os
import time
from collections.abc import Sequence

from .. import io
from .._core import __version__
from ..analysis.late import ensemble
from ..scene import Scene
from ..series import TimeSeries
from .jobs import Job, JobResult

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

    os.makedirs(directory, exist_ok=True)
    pre = f"{basename}_" if basename else ""
    paths = {
        k: os.path.join(os.fspath(directory), f"{pre}{k}.{ext}")
        for k, ext in (("summary", "csv"), ("runs", "csv"), ("series", "h5"))
    }
    groups = group_by_value(results, parameter)
    with io.files.replacing(paths["summary"]) as fh:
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
    with io.files.replacing(paths["runs"]) as fh:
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

    entries = [(r.series, _run_attrs(r, parameter)) for r in results]
    write_series_file(paths["series"], entries, parameter=parameter, spec_text=spec_text)
    return paths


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


def _run_attrs(r: JobResult, parameter: str) -> dict:
    """The attributes of one run's group in a figure's ``series.h5``."""
    s = r.saturation
    return {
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
