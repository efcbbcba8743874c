"""Ensembles and parameter sweeps: many (scene, seed, duration) runs, in parallel.

    from utube.sweeps import Job, run_jobs, load_spec, run_sweep, write_sweep
    results = run_jobs([Job(scene, seed=s, duration=1000.0) for s in range(4)])
    spec = load_spec("docs/campaign/readings.toml")     # a sweep file (docs/sweeps.md)
    jobs = spec.job_table(files=True)                   # each run in its own run file
    write_sweep(spec, jobs, run_sweep(jobs, workers=2))

Modules: ``spec`` (the sweep file), ``jobs`` (one run each, and what it gave),
``executor`` (where jobs run: one ``execute`` for a local pool, Dask and any
``concurrent.futures`` executor, behind ``run_jobs`` and ``run_sweep``), ``progress``
(grain-steps read from the run files), ``results`` (``series.h5`` and the per-value
tables), ``report`` (the summary, the per-run table and the figure of a sweep file).

Layer: above the facade, ``utube.io`` and ``utube.analysis``; below the command line.
It never imports ``utube.paper``: presets come from ``utube.catalogue``
(docs/architecture.md).
"""

from __future__ import annotations

from ..analysis.late import DEFAULT_WINDOW, Ensemble, Saturation, ensemble, saturation
from .executor import default_workers, execute, median_wall, run_jobs, run_sweep
from .jobs import InvalidJob, Job, JobResult, finished_result, run_job
from .progress import Progress, grains_of
from .report import SUMMARY_COLUMNS, plot_readings, summarise, write_sweep
from .results import group_by_value, load_results, read_results, write_results, write_series_file
from .spec import SweepSpec, Variant, load_spec

__all__ = [
    "Job",
    "JobResult",
    "InvalidJob",
    "finished_result",
    "run_job",
    "run_jobs",
    "run_sweep",
    "execute",
    "default_workers",
    "median_wall",
    "Progress",
    "grains_of",
    "SweepSpec",
    "Variant",
    "load_spec",
    "summarise",
    "write_sweep",
    "plot_readings",
    "SUMMARY_COLUMNS",
    "write_results",
    "write_series_file",
    "read_results",
    "load_results",
    "group_by_value",
    "Saturation",
    "saturation",
    "Ensemble",
    "ensemble",
    "DEFAULT_WINDOW",
]
