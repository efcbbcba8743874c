"""`utube sweep SWEEP.toml`: an ensemble of runs over one parameter (docs/sweeps.md)."""

from __future__ import annotations

import time


def add_parser(sub) -> None:
    p = sub.add_parser(
        "sweep", help="run a parameter sweep described by a TOML file",
        description="Run every (value, seed) of a sweep file in a local process pool (or on a "
                    "Dask cluster), then write summary.csv, runs.csv and series.h5 into its "
                    "output folder. The file's format is in docs/sweeps.md.")
    p.add_argument("file", help="the sweep TOML file")
    p.add_argument("-o", "--output", default=None, help="output folder (overrides the file's)")
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes (overrides the file's; default one per core)")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address (overrides the file's)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args) -> int:
    from .cli import CLIError
    from .sweep import ensemble, group_by_value, load_spec, run_jobs, write_results

    spec = load_spec(args.file)
    workers = args.workers if args.workers is not None else spec.workers
    if workers is not None and workers < 1:
        raise CLIError(f"--workers = {workers} is invalid: must be >= 1")
    scheduler = args.scheduler if args.scheduler is not None else spec.scheduler
    outdir = args.output if args.output is not None else spec.output
    jobs = spec.jobs()
    print(f"utube sweep: {spec.parameter} over {len(spec.values)} value(s) x {len(spec.seeds)} "
          f"seed(s) = {len(jobs)} run(s) of {spec.duration:g} t0 on base {spec.base_name!r}")
    start = time.perf_counter()
    results = run_jobs(jobs, workers=workers, scheduler=scheduler, progress=not args.no_progress)
    paths = write_results(results, outdir, spec.parameter, spec_text=spec.text)
    print(f"{'value':>10} {'runs':>5} {'|Delta y_sat| / d':>18} {'stderr':>8}")
    for value, rs in group_by_value(results, spec.parameter):
        e = ensemble(rs)
        print(f"{value:10.4g} {e.n:5d} {e.mean:18.3f} {e.stderr:8.3f}")
    print(f"{len(results)} run(s) in {time.perf_counter() - start:.1f} s; wrote "
          + ", ".join(paths.values()))
    return 0
