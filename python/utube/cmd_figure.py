"""`utube figure N`: regenerate a paper figure (runs, PNG, data, paper vs ours)."""

from __future__ import annotations

import time


def add_parser(sub) -> None:
    p = sub.add_parser(
        "figure", help="regenerate a paper figure (2, 3, 4 or 5): runs, PNG, CSV, paper vs ours",
        description="Run what a paper figure needs, write figN.png and its data (figN_*.csv, "
                    "figN_series.h5) and print the paper's statements beside our numbers. "
                    "--preset quick (default) takes minutes on two cores and is far shorter "
                    "than the paper's runs; --preset paper is the paper's protocol "
                    "(30000 t0 per run, ten runs per point: hundreds of CPU-hours).")
    p.add_argument("number", type=int, choices=(2, 3, 4, 5), help="the paper's figure number")
    p.add_argument("--preset", choices=("quick", "paper"), default="quick")
    p.add_argument("-o", "--outdir", default=".", help="output folder (default: here)")
    p.add_argument("--duration", type=float, default=None,
                   help="shaking time per run in t0 (default: the preset's)")
    p.add_argument("--runs", type=int, default=None, help="seeds per point (default: the preset's)")
    p.add_argument("--values", default=None,
                   help="comma-separated values of the swept parameter (figures 3-5)")
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default: one per core)")
    p.add_argument("--scheduler", default=None,
                   help="a Dask scheduler address (tcp://host:port) to run on instead")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args) -> int:
    from .cli import CLIError
    from . import figures

    values = None
    if args.values is not None:
        try:
            values = [float(v) for v in args.values.split(",") if v.strip()]
        except ValueError:
            raise CLIError(f"--values = {args.values!r} is invalid: must be comma-separated numbers")
    try:
        p = figures.plan(args.number, args.preset, args.duration, args.runs,
                         values if args.number != 2 else None)
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    if args.number == 2 and values is not None:
        raise CLIError("--values applies to figures 3, 4 and 5")
    if args.workers is not None and args.workers < 1:
        raise CLIError(f"--workers = {args.workers} is invalid: must be >= 1")
    print(f"utube figure {args.number}: {p.describe()}")
    start = time.perf_counter()
    res = figures.make(args.number, args.preset, args.outdir, duration=args.duration,
                       runs=args.runs, workers=args.workers, scheduler=args.scheduler,
                       progress=not args.no_progress, values=values)
    wall = time.perf_counter() - start
    print(res.table())
    print(f"{len(res.results)} run(s) in {wall:.1f} s; wrote " + ", ".join(sorted(res.paths.values())))
    return 0
