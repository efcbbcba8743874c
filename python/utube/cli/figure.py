"""`utube figure N`: regenerate a paper figure (runs, PNG, data, paper vs ours)."""

from __future__ import annotations

import time


def add_parser(sub) -> None:
    p = sub.add_parser(
        "figure",
        help="regenerate a paper figure (2, 3, 4 or 5): runs, PNG, CSV, paper vs ours",
        description="Run what a paper figure needs, write figN.png and its data (figN_*.csv, "
        "figN_series.h5) and print the paper's statements beside our numbers. "
        "--preset quick (default) takes minutes on two cores and is far shorter "
        "than the paper's runs; --preset paper is the paper's protocol "
        "(30000 t0 per run, ten runs per point: hundreds of CPU-hours).",
    )
    p.add_argument("number", type=int, choices=(2, 3, 4, 5), help="the paper's figure number")
    p.add_argument(
        "--preset",
        choices=("quick", "paper"),
        default="quick",
        help="quick (default: short runs, minutes) or paper (the paper's protocol)",
    )
    p.add_argument(
        "-o",
        "--outdir",
        default=".",
        metavar="DIR",
        help="output folder (default: the current folder); the runs' files go to "
        "DIR/figN_runs/, so a stopped figure resumes",
    )
    p.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="T",
        help="shaking time per run in t0 (default: the preset's)",
    )
    p.add_argument(
        "--runs",
        type=int,
        default=None,
        metavar="K",
        help="seeds per point (default: the preset's)",
    )
    p.add_argument(
        "--values",
        default=None,
        metavar="V1,V2,...",
        help="comma-separated values of the swept parameter, in its unit "
        "(figures 3-5: d_t in d, density in m0/d^2, e_w; default: the preset's: "
        "--preset paper runs every value of the paper's axis (9 for figs. 3 and 4, 11 "
        "for fig. 5), --preset quick 5 of them)",
    )
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="W",
        help="local worker processes (default: one per core)",
    )
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDR",
        help="a Dask scheduler address (tcp://host:port) to run on instead "
        "(default: local processes)",
    )
    p.add_argument(
        "--replot",
        default=None,
        metavar="FIGN_SERIES_H5",
        help="draw the figure again from the runs of an earlier figN_series.h5",
    )
    p.add_argument(
        "--dry-run",
        action="store_true",
        help="print the runs and their cost (particle-steps, and the core time at a "
        "speed measured here in half a second), run nothing",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..paper import figures
    from . import CLIError

    values = None
    if args.values is not None:
        try:
            values = [float(v) for v in args.values.split(",") if v.strip()]
        except ValueError:
            raise CLIError(
                f"--values = {args.values!r} is invalid: must be comma-separated numbers"
            ) from None
    try:
        p = figures.plan(
            args.number, args.preset, args.duration, args.runs, values if args.number != 2 else None
        )
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    if args.number == 2 and values is not None:
        raise CLIError("--values applies to figures 3, 4 and 5")
    if args.workers is not None and args.workers < 1:
        raise CLIError(f"--workers = {args.workers} is invalid: must be >= 1")
    if args.replot is None:
        print(f"utube figure {args.number}: {p.describe()}")
    if args.dry_run:
        _print_cost(p)
        return 0
    if args.replot is not None:
        import os

        if not os.path.exists(args.replot):
            raise CLIError(f"--replot {args.replot}: no such file")
        if any(x is not None for x in (args.duration, args.runs, values)):
            raise CLIError(
                "--replot draws the stored runs: --duration, --runs and --values do not apply"
            )
    if args.replot is None and not args.no_progress and args.scheduler is None:
        import sys

        if not sys.stdout.isatty():
            _print_expected(p, args.workers)
    start = time.perf_counter()
    res = figures.make(
        args.number,
        args.preset,
        args.outdir,
        duration=args.duration,
        runs=args.runs,
        workers=args.workers,
        scheduler=args.scheduler,
        progress=not args.no_progress,
        values=values,
        replot=args.replot,
    )
    wall = time.perf_counter() - start
    if args.replot is not None:
        print(f"utube figure {args.number}: replotted {args.replot}: {res.plan.describe()}")
    print(res.table())
    print(
        f"{len(res.results)} run(s) in {wall:.1f} s; wrote " + ", ".join(sorted(res.paths.values()))
    )
    return 0


def _cost(p):
    """(rows of (value, N, runs, t0 each, particle-steps), total, Rate) of a plan, the
    speed measured here on its first run's scene (``utube.sweeps.cost.rate_of``)."""
    import numpy as np

    from ..fill import make_fill
    from ..paper.figures import jobs_for
    from ..sweeps.cost import rate_of

    rows, total = [], 0.0
    for v in p.values:
        job = [j for j in jobs_for(p) if j.tag_dict[p.parameter] == v][0]
        n = len(make_fill(job.scene, np.random.default_rng(0)).positions)
        cost = n * p.runs * (job.duration + job.scene.settle.max_time) / job.scene.dt
        total += cost
        rows.append((v, n, p.runs, job.duration, cost))
    return rows, total, rate_of(jobs_for(p)[0].scene)


def _print_cost(p) -> None:
    from ..sweeps.cost import format_core_time

    rows, total, rate = _cost(p)
    print(f"{p.parameter:>18} {'N':>6} {'runs':>5} {'t0 each':>9} {'particle-steps':>15}")
    for v, n, runs, duration, cost in rows:
        print(f"{v:18g} {n:6d} {runs:5d} {duration:9g} {cost:15.3g}")
    speed = rate.describe("the first run's scene")
    print(
        f"total {total:.3g} particle-steps (settling counted at its maximum, "
        f"settle.max_time): about {format_core_time(total / rate.per_second)} at "
        f"{speed}"
    )


def _print_expected(p, workers) -> None:
    """The start line of a figure run without a terminal: its expected duration."""
    from ..sweeps import default_workers
    from ..sweeps.cost import format_core_time
    from ..writers import wall_words

    rows, total, rate = _cost(p)
    core = total / rate.per_second
    w = max(1, min(workers or default_workers(), sum(r[2] for r in rows)))
    print(
        f"utube figure {p.figure}: {total:.3g} particle-steps, expected to take at most "
        f"about {wall_words(core / w)} on {w} worker(s) ({format_core_time(core)} at "
        f"{rate.describe(_FIRST)}; settling counted at its "
        "maximum, runs already in the output folder kept); no terminal, so no bar: a "
        "line per finished run and one at the end",
        flush=True,
    )


def __getattr__(name: str):
    # measured_rate lives in utube.sweeps.cost, the one estimate of every --dry-run.
    if name == "measured_rate":
        from ..sweeps.cost import measured_rate

        return measured_rate
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


_FIRST = "the first run's scene"
