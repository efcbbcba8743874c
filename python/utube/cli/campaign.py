"""`utube campaign NAME`: one of docs/campaign/'s campaigns, its sweep files run (or
resumed) in order and joined into one summary (``utube.paper.campaign``)."""

from __future__ import annotations

import os


def add_parser(sub) -> None:
    p = sub.add_parser(
        "campaign",
        help="run a campaign's sweep files and join their summaries (mechanisms, figures, air)",
        description="Run (or resume: finished runs are kept) every sweep file of a campaign "
        "of docs/campaign/ and write NAME_summary.csv (one row per setting) and "
        "NAME_figure.png beside them. 'mechanisms': what makes grains accumulate "
        "without air (unequal chambers, symmetric boxes, a tilted drive); 'figures': the "
        "paper's figs. 3-5 screened; 'air': the U-tube and Akiyama's box with and without "
        "interstitial air. docs/reproduction.md has the answers.",
    )
    p.add_argument("name", help="the campaign: mechanisms, figures or air")
    p.add_argument(
        "--dir",
        default=os.path.join("docs", "campaign"),
        help="the folder of the campaign's sweep files (default: docs/campaign)",
    )
    p.add_argument(
        "--report-only",
        action="store_true",
        help="run nothing: join what the sweeps have written so far (unfinished settings "
        "are rows with runs = 0)",
    )
    p.add_argument("--workers", type=int, default=None, metavar="W", help="local workers")
    p.add_argument("--no-progress", action="store_true", help="no progress bar or per-run lines")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..paper import campaign
    from . import CLIError

    if args.name not in campaign.CAMPAIGNS:
        raise CLIError(
            f"unknown campaign {args.name!r}; the campaigns are " + ", ".join(campaign.CAMPAIGNS)
        )
    if not os.path.isdir(args.dir):
        raise CLIError(f"--dir {args.dir}: not a folder")
    if args.report_only:
        paths = campaign.write_campaign(args.name, args.dir)
    else:
        paths = campaign.run_campaign(
            args.name, args.dir, workers=args.workers, progress=not args.no_progress
        )
    rows = campaign.campaign_rows(args.name, args.dir)
    for r in rows:
        if r["runs"] == "0":
            failed = r.get("growth_note") or r.get("fit_note") or ""
            said = failed if " failed: " in failed else "not run yet"
            print(f"{r['setting']:<24} {said} ({r['sweep']})")
            continue
        print(
            f"{r['setting']:<24} {r['runs']:>2} runs  late Delta y = "
            f"{float(r['dy_late_mean']):+.3f} ± {float(r['dy_late_stderr']):.3f} d, "
            f"|Delta y| = {float(r['abs_dy_late_mean']):.3f} ± "
            f"{float(r['abs_dy_late_stderr']):.3f} d"
        )
    if args.name == "mechanisms":
        for key in ("drive_tilt", "gravity_tilt"):
            angle = campaign.smallest_resolved_tilt(rows, key)
            said = f"{angle:g} degrees" if angle is not None else "none of the angles run"
            print(f"smallest {key.replace('_', ' ')} with late Delta y beyond 3 s.e.: {said}")
    print("wrote " + ", ".join(paths.values()))
    return 0
