"""`utube campaign NAME`: one of the campaigns (``utube.paper.campaign``), its sweep
files run (or resumed) in order and joined into one summary, from any folder.

The sweep files come with the package (kept in docs/campaign/ of the source tree); the
results go to ``--dir``: by default docs/campaign/ when run from the source tree's root
(where the repository keeps them), else ./campaign/."""

from __future__ import annotations

import os

# The results folder when --dir is not given and the current folder is not the source
# tree's root (whose docs/campaign/ holds the repository's results).
DEFAULT_DIR = "campaign"
SOURCE_TREE_DIR = os.path.join("docs", "campaign")


def add_parser(sub) -> None:
    p = sub.add_parser(
        "campaign",
        help="run a campaign's sweep files and join their summaries (mechanisms, figures, air, "
        "arms)",
        description="Run (or resume: finished runs are kept) every sweep file of a campaign "
        "(installed with utube; kept in docs/campaign/ of the source tree) and write "
        "NAME_summary.csv (one row per setting) and NAME_figure.png into the results "
        "folder (--dir). 'mechanisms': what makes grains accumulate without air "
        "(unequal chambers, symmetric boxes, a tilted drive); 'figures': the paper's "
        "figs. 3-5 screened; 'air': the U-tube and Akiyama's box with and without "
        "interstitial air; 'arms': the U-tube with unequal arms (the law in the asymmetry, "
        "the ingredients, the saturation). docs/reproduction.md has the answers.",
    )
    p.add_argument("name", help="the campaign: mechanisms, figures, air or arms")
    p.add_argument(
        "--dir",
        default=None,
        metavar="DIR",
        help="the results folder: the sweeps' summaries and run files and the joined "
        "table go here (created if need be); sweep files in it, when it has them, are "
        "run instead of the installed ones (default: docs/campaign when run from the "
        f"source tree's root, else ./{DEFAULT_DIR})",
    )
    p.add_argument(
        "--report-only",
        action="store_true",
        help="run nothing: join what the sweeps have written so far (unfinished settings "
        "are rows with runs = 0)",
    )
    p.add_argument(
        "--dry-run",
        action="store_true",
        help="run nothing, write nothing: print each sweep file, where its results go, "
        "its runs finished and the core time left (measured here, as `utube sweep "
        "--dry-run`)",
    )
    p.add_argument("--workers", type=int, default=None, metavar="W", help="local workers")
    p.add_argument("--no-progress", action="store_true", help="no progress bar or per-run lines")
    p.set_defaults(func=run)


def results_dir(name: str, given: str | None) -> tuple[str, str]:
    """(folder, how it was chosen): ``--dir`` when given; else docs/campaign/ when the
    current folder is the source tree's root (it holds the campaign's sweep files there),
    else ./campaign/."""
    from ..paper import campaign

    if given is not None:
        return given, "--dir"
    stems = dict.fromkeys(s.sweep for s in campaign.CAMPAIGNS[name])
    if any(os.path.isfile(os.path.join(SOURCE_TREE_DIR, f"{st}.toml")) for st in stems):
        return SOURCE_TREE_DIR, "the default in the source tree's root"
    return DEFAULT_DIR, "the default outside the source tree; --dir names another"


def run(args) -> int:
    from ..paper import campaign
    from . import CLIError

    if args.name not in campaign.CAMPAIGNS:
        raise CLIError(
            f"unknown campaign {args.name!r}; the campaigns are " + ", ".join(campaign.CAMPAIGNS)
        )
    if args.dry_run and args.report_only:
        raise CLIError("--dry-run and --report-only exclude each other")
    if args.workers is not None and args.workers < 1:
        raise CLIError(f"--workers = {args.workers} is invalid: must be >= 1")
    folder, how = results_dir(args.name, args.dir)
    if os.path.exists(folder) and not os.path.isdir(folder):
        raise CLIError(
            f"--dir {folder}: not a folder" if how == "--dir" else f"{folder} ({how}): not a folder"
        )
    if args.dry_run:
        return _dry_run(args.name, folder, how)
    if args.report_only:
        if not os.path.isdir(folder):
            said = f"--dir {folder}" if how == "--dir" else f"{folder} ({how})"
            raise CLIError(
                f"{said}: no such folder, so no results to report: `utube campaign "
                f"{args.name}` runs the campaign"
            )
        paths = campaign.write_campaign(args.name, folder)
    else:
        print(f"utube campaign {args.name}: results in {os.path.abspath(folder)} ({how})")
        paths = campaign.run_campaign(
            args.name, folder, workers=args.workers, progress=not args.no_progress
        )
    rows = campaign.campaign_rows(args.name, folder)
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
    {"mechanisms": _print_tilts, "figures": _print_verdicts, "air": _print_failed}.get(
        args.name, _print_arms
    )(rows)
    print("wrote " + ", ".join(paths.values()))
    return 0


def _print_tilts(rows) -> None:
    """Each tilt against its sweep's plumb control (Welch), the smallest resolved, and
    the tilt's law (tilt_law.csv)."""
    from ..paper import campaign

    for key in ("drive_tilt", "gravity_tilt"):
        for t in campaign.tilt_tests(rows, key):
            print(
                f"{t['setting']:<24} against {t['control']}: {t['diff']:+.3f} ± "
                f"{t['stderr']:.3f} d, Welch dof {t['dof']:.3g}, p = {t['p']:.2g}"
            )
        angle = campaign.smallest_resolved_tilt(rows, key)
        said = f"{angle:g} degrees" if angle is not None else "none of the angles run"
        print(
            f"smallest {key.replace('_', ' ')} resolved from the plumb control (Welch, "
            f"p < {campaign.ALPHA:g} two-sided): {said}"
        )
    print("the tilt's law (Delta y_sat towards the tilted side, tilt_law.csv):")
    for w in campaign.tilt_law(rows):
        pars = f"a = {w['a']:.3g} ± {w['a_err']:.2g}, " + (
            f"b = {w['b']:.3g} ± {w['b_err']:.2g}"
            if w["form"].startswith("sat")
            else f"p = {w['p']:.3g} ± {w['p_err']:.2g}"
        )
        mark = "" if w["primary"] else " (alternative)"
        print(
            f"  {w['tilt']} tilt, {w['form']}{mark}: {pars}, chi2 = {w['chi2']:.3g} / "
            f"{w['dof']:g} dof; 11 d: "
            + (
                f"{w['angle_11d']:.3g} ± {w['angle_11d_err']:.2g} degrees, tau_1 there "
                f"{w['tau_at_11d']:.3g} ± {w['tau_at_11d_err']:.2g} t0 ({w['tau_note']})"
                if w["angle_11d"] == w["angle_11d"]
                else w["angle_11d_note"]
            )
            + (f"; {w['note']}" if w["note"] else "")
        )


def _print_verdicts(rows) -> None:
    from ..paper import campaign

    for v in campaign.figure_verdicts(rows):
        print(
            f"fig. {v['figure']}: {v['test'] or '(no test)'} = {v['value']:+.3g} ± "
            f"{v['stderr']:.2g}"
            + (f", {v['value_2']:+.3g} ± {v['stderr_2']:.2g}" if v["figure"] == 3 else "")
            + f"; {v['verdict']}"
        )


def _print_failed(rows) -> None:
    for r in rows:
        if r["failed_runs"] not in ("", "0"):
            print(
                f"{r['setting']:<24} {r['failed_runs']} failed run(s) at t = {r['failed_at']} "
                f"t0, last Delta y {r['failed_dy_last']} d: {r['failed_error']}"
            )
        if r["settle_unconverged"] not in ("", "0"):
            print(
                f"{r['setting']:<24} {r['settle_unconverged']} run(s) whose settle did not converge"
            )


def _print_arms(rows) -> None:
    """The arms law (arms_law.csv) and part c's growth fit, or that it has not saturated."""
    from ..paper import campaign

    print("arms: Delta y signed towards the wider (right) arm (positive: the wider arm higher)")
    for w in campaign.arms_law(rows):
        if w["c"] != w["c"]:
            print(f"  {w['observable']}, {w['form']}: no fit ({w['note']})")
            continue
        pw = f", p = {w['p']:.3g} ± {w['p_err']:.2g}" if w["p"] == w["p"] else ""
        print(
            f"  {w['observable']}, {w['form']}: c = {w['c']:.3g} ± {w['c_err']:.2g} "
            f"{w['unit']} per d{'^p' if pw else ''}{pw}, chi2 = {w['chi2']:.3g} / "
            f"{w['dof']:g} dof" + (f" ({w['note']})" if w["note"] else "")
        )
    for r in rows:
        if r["part"] != "c" or r["runs"] in ("", "0"):
            continue
        if r["fit_note"]:
            print(f"  c) {r['setting']}: has not saturated by {r['duration']} t0 ({r['fit_note']})")
        else:
            print(
                f"  c) {r['setting']}: Delta y_sat = {float(r['fit_dy_sat']):.3g} ± "
                f"{float(r['fit_dy_sat_err']):.2g} d, tau_1 = {float(r['fit_tau']):.3g} ± "
                f"{float(r['fit_tau_err']):.2g} t0"
            )


def _dry_run(name: str, folder: str, how: str) -> int:
    """Each sweep file of the campaign, where it is read from and where its results
    go, and its work left (``utube sweep --dry-run``'s table, measured here); nothing
    is run, written or created."""
    from ..paper import campaign
    from ..sweeps import InvalidJob, Job
    from ..sweeps.cost import format_core_time
    from ..sweeps.spec import first_invalid
    from .sweep import _print_work_left

    print(f"utube campaign {name}: results in {os.path.abspath(folder)} ({how}); nothing is run")
    left, seconds, invalid = 0.0, 0.0, 0
    seen: set = set()  # run files an earlier sweep file of the campaign counted
    for stem, path, spec in campaign.campaign_specs(name, folder):
        if spec is None:
            print(f"{stem}.toml: not in {folder}: its settings would not run")
            continue
        jobs = spec.job_table(files=True)
        print(
            f"\n{stem}.toml ({path}): {len(jobs)} run(s) of {spec.duration:g} t0; run files in {spec.runs}"
        )
        for j in first_invalid(jobs):
            print(f"utube campaign: warning: skipped (invalid scene): {j.error}")
        invalid += sum(isinstance(j, InvalidJob) for j in jobs)
        shared = [j for j in jobs if isinstance(j, Job) and j.path in seen]
        if shared:
            print(f"  {len(shared)} run(s) shared with an earlier file's runs: counted there")
        jobs = [j for j in jobs if not (isinstance(j, Job) and j.path in seen)]
        seen.update(j.path for j in jobs if isinstance(j, Job))
        rows = _print_work_left(jobs, prefix=f"  {stem}.toml")
        left += sum(r.grain_steps_left for r in rows)
        seconds += sum(r.seconds for r in rows)
    print(
        f"\nutube campaign {name}: {left:.3g} grain-steps left in all, about "
        f"{format_core_time(seconds)} at the speeds measured here (one core; divide by "
        "the workers for the wall time)",
        flush=True,
    )
    return 1 if invalid else 0
