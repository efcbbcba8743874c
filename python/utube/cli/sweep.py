"""`utube sweep SWEEP.toml`: an ensemble of runs over readings, a parameter and seeds
(docs/sweeps.md).

Every run writes its own file under the output folder's ``runs/`` with checkpoints:
a sweep stopped at any moment (Ctrl-C, a kill, a power cut) and started again keeps
its finished runs, continues the interrupted ones from their checkpoints and ends
with the same summary as a sweep never stopped.
"""

from __future__ import annotations

import os
import sys
import time


def add_parser(sub) -> None:
    p = sub.add_parser(
        "sweep",
        help="run a sweep of readings, parameter values and seeds from a TOML file",
        description="Run every (variant, value, seed) of a sweep file in a local process pool, "
        "on a Dask cluster or a local Dask cluster, each run resumable in its own "
        "file; then write summary.csv, runs.csv, series.h5 and a figure into the "
        "output folder. Run it again to continue a stopped sweep: finished runs are "
        "kept. The file's format is in docs/sweeps.md.",
    )
    p.add_argument("file", help="the sweep TOML file")
    p.add_argument(
        "-o",
        "--output",
        default=None,
        metavar="DIR",
        help="output folder (default: the file's `output`, else <file stem>-results)",
    )
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="W",
        help="local worker processes (default: the file's `workers`, else one per core)",
    )
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDR",
        help="run on this Dask scheduler, e.g. tcp://host:8786 (default: the file's)",
    )
    p.add_argument(
        "--local-cluster",
        type=int,
        default=None,
        metavar="N",
        help="run on a Dask LocalCluster of N single-threaded worker processes",
    )
    p.add_argument(
        "--dry-run",
        action="store_true",
        help="print the runs, which are already finished and the work left, then stop",
    )
    p.add_argument(
        "--report-only",
        action="store_true",
        help="run nothing: write the summary, runs, series and figure of the runs "
        "finished so far (a long sweep's results while it runs, or after a stop); the "
        "rest are left as they are, for a later `utube sweep FILE` to continue",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar or per-run lines")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..sweeps import InvalidJob, load_spec, run_sweep, write_sweep
    from ..sweeps.spec import first_invalid
    from . import CLIError

    if not os.path.exists(args.file):
        raise CLIError(f"sweep file {args.file} does not exist")
    if os.path.isdir(args.file):
        raise CLIError(f"sweep file {args.file} is a folder, not a TOML file")
    spec = load_spec(args.file)
    if args.output is not None:
        spec = spec.with_output(os.path.abspath(args.output))
    workers = args.workers if args.workers is not None else spec.workers
    if workers is not None and workers < 1:
        raise CLIError(f"--workers = {workers} is invalid: must be >= 1")
    if args.local_cluster is not None and args.local_cluster < 1:
        raise CLIError(f"--local-cluster = {args.local_cluster} is invalid: must be >= 1")
    scheduler = args.scheduler if args.scheduler is not None else spec.scheduler
    if scheduler is not None and args.local_cluster is not None:
        raise CLIError("--scheduler and --local-cluster exclude each other")
    jobs = spec.job_table(files=True)
    n_var = len(spec._variants())
    what = (f"{n_var} reading(s)" if spec.named_variants else "1 scene") + (
        f" x {len(spec.values)} value(s) of {spec.parameter}" if spec.parameter else ""
    )
    more = any(v.seeds is not None for v in spec._variants())
    print(
        f"utube sweep: {what} x {len(spec.seeds)} seed(s)"
        f"{' (some readings name their own)' if more else ''} = {len(jobs)} run(s) of "
        f"{spec.duration:g} t0 on base {spec.base_name!r}; run files in {spec.runs}",
        flush=True,
    )
    for j in first_invalid(jobs):
        print(f"utube sweep: warning: skipped (invalid scene): {j.error}", flush=True)
    finished = _finished(jobs)
    if finished:
        print(
            f"utube sweep: {finished} finished run(s) found in {spec.runs}: kept, not run again",
            flush=True,
        )
    if args.dry_run:
        _print_work_left(jobs)
        invalid = [j for j in jobs if isinstance(j, InvalidJob)]
        if invalid:  # as the run would end: non-zero
            print(
                f"utube sweep: {len(invalid)} run(s) of invalid scenes would fail "
                "(the warnings above); fix the sweep file",
                flush=True,
            )
            return 1
        return 0
    if args.report_only:
        return _report_only(spec, jobs, args.file)
    if not args.no_progress and not sys.stdout.isatty():  # no bar: say what is coming
        from ..sweeps.cost import expected

        said = expected(jobs, None if scheduler or args.local_cluster else workers)
        if said:
            print(
                f"utube sweep: {said}; no terminal, so no bar: a line per finished run, "
                "a status line every 5 min and one at the end",
                flush=True,
            )
    start = time.perf_counter()
    results = run_sweep(
        jobs,
        workers=workers,
        scheduler=scheduler,
        local_cluster=args.local_cluster,
        progress=not args.no_progress,
    )
    paths = write_sweep(spec, jobs, results)
    _print_table(spec, jobs, results)
    kept = sum(1 for r in results if r.kept and r.ok)
    failed = [r for r in results if not r.ok]
    print(
        f"{len(results)} run(s) ({kept} kept from earlier, {len(failed)} failed) in "
        f"{time.perf_counter() - start:.1f} s; wrote " + ", ".join(paths.values()),
        flush=True,
    )
    for r in failed:
        tags = dict(r.job.tags)
        print(f"failed: {tags.get('variant') or 'base'} seed {r.job.seed}: {r.error}", flush=True)
    return 1 if failed else 0


def __getattr__(name: str):
    # NS_PER_GRAIN_STEP: the fixed fallback of a dry run's estimate, where a scene
    # cannot be measured here (utube.sweeps.cost), under its old name.
    if name == "NS_PER_GRAIN_STEP":
        from ..sweeps.cost import FALLBACK_NS_PER_GRAIN_STEP

        return FALLBACK_NS_PER_GRAIN_STEP
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _print_work_left(jobs, prefix: str = "utube sweep") -> list:
    """Per reading: runs finished of all, the grain-steps left (an unfinished run's file
    counts what it has done) and the core time they take at the speed measured here
    (``utube.sweeps.cost.work_left``), then the total on a line that starts with
    ``prefix``. Returns the rows printed (``ReadingCost``, in the table's order)."""
    from ..sweeps.cost import format_core_time, work_left

    rows = work_left(jobs)
    print(f"{'reading':<32} {'finished':>9} {'grain-steps left':>17}  core time left")
    for r in rows:
        when = format_core_time(r.seconds) if r.grain_steps_left else "-"
        print(f"{r.reading:<32} {r.finished:>4} of {r.runs:<2} {r.grain_steps_left:>17.3g}  {when}")
    left = sum(r.grain_steps_left for r in rows)
    seconds = sum(r.seconds for r in rows)
    busy = [r for r in rows if r.grain_steps_left]
    speeds = sorted(r.rate.per_second for r in busy if r.rate.measured)
    fallback = {r.rate.describe() for r in busy if not r.rate.measured}
    if not busy:
        how = "(nothing left to run)"
    elif len(busy) == 1 and not fallback:
        how = "at " + busy[0].rate.describe("the reading's first run's scene")
    else:
        how = "at the speed of each reading's scene" + (
            f" ({speeds[0]:.3g}"
            + (f" to {speeds[-1]:.3g}" if speeds[-1] != speeds[0] else "")
            + " grain-steps/s), measured here just now (a short shaken window, one core)"
            if speeds
            else ""
        )
        if fallback:
            how += ("; " if speeds else ": ") + "; ".join(sorted(fallback))
    print(
        f"{prefix}: {left:.3g} grain-steps left, about {format_core_time(seconds)} {how}",
        flush=True,
    )
    _print_rounds(rows, jobs)
    return rows


def _print_rounds(rows, jobs) -> None:
    """The order the runs start in (breadth-first: a seed of every reading before the
    next seed of any) and the core time of each round of seeds."""
    from ..sweeps.cost import format_core_time, rounds

    todo = [r for r in rounds(rows, jobs) if r.runs_left]
    if len(rows) < 2 or not todo:
        return
    print("order: breadth-first, readings in the table's order within each round of seeds")
    for r in todo:
        seeds = " ".join(str(s) for s in r.seeds)
        print(
            f"  round {r.index} (seed {seeds}): {r.runs_left} run(s) left, "
            f"{format_core_time(r.seconds)}"
        )


def _report_only(spec, jobs, file: str) -> int:
    from ..sweeps import InvalidJob, finished_result, write_sweep
    from ..sweeps.jobs import invalid_result
    from . import CLIError

    done = []
    for j in jobs:
        r = invalid_result(j) if isinstance(j, InvalidJob) else finished_result(j)
        if r is not None:
            done.append((j, r))
    if not any(not isinstance(j, InvalidJob) for j, _ in done):
        raise CLIError(f"no finished run in {spec.runs} yet: nothing to report")
    kept_jobs, results = [j for j, _ in done], [r for _, r in done]
    paths = write_sweep(spec, kept_jobs, results)
    _print_table(spec, kept_jobs, results)
    print(
        f"utube sweep: the report of {len(results)} of {len(jobs)} run(s), those finished "
        f"(the others not run: `utube sweep {file}` continues "
        "them); wrote " + ", ".join(paths.values()),
        flush=True,
    )
    return 0


def _finished(jobs) -> int:
    from .. import io
    from ..sweeps import Job

    n = 0
    for j in jobs:
        if isinstance(j, Job) and os.path.exists(j.path):
            try:
                n += io.read_status(j.path) in ("complete", "failed")
            except Exception:
                pass
    return n


def _print_table(spec, jobs, results) -> None:
    from ..sweeps import summarise

    rows = summarise(spec, jobs, results)
    head = f"{'reading':<24}" + (f" {spec.parameter:>10}" if spec.parameter else "")
    sides = " towards side / d   side higher [95 %]" if spec.has_sides else ""
    print(
        head + f" {'runs':>4} {'late Delta y / d':>18} {'dy_surface / d':>18} "
        f"{'|Delta y_sat| / d':>18}" + sides
    )
    for r in rows:
        line = f"{r['reading']:<24}" + (
            f" {float(r[spec.parameter]):10.4g}" if spec.parameter else ""
        )
        if spec.has_sides and r["side"]:
            line_side = (
                f" {r['side']:>5} {_pm(r['dy_side_late_mean'], r['dy_side_late_stderr']):>16}"
                f"   {r['side_higher']}/{r['runs']} [{float(r['side_higher_ci_low']):.2f}, "
                f"{float(r['side_higher_ci_high']):.2f}]"
            )
        else:
            line_side = ""
        print(
            line + f" {r['runs']:>4} {_pm(r['dy_late_mean'], r['dy_late_stderr']):>18} "
            f"{_pm(r['dy_surface_late_mean'], r['dy_surface_late_stderr']):>18} "
            f"{_pm(r['dy_sat_mean_abs'], r['dy_sat_stderr']):>18}" + line_side + _short(r)
        )


def _short(row) -> str:
    """A mark for a setting with fewer finished runs than the sweep asks (a stopped
    sweep's report)."""
    runs, asked = int(row["runs"]), int(row["seeds_asked"])
    return f"   ({runs} of {asked} seeds)" if runs < asked else ""


def _pm(a: str, b: str) -> str:
    return f"{float(a):+.3f} ± {float(b):.3f}"
