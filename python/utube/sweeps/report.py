"""What a sweep file's runs add up to: the summary, the per-run table, the series file
and a figure (docs/sweeps.md).

One summary row per point (variant x swept value), over its seeds:

* late means: each run's mean Delta y (and dy_surface) over its last ``window_time``
  t0 (or ``window`` fraction), signed; the row gives their mean over the seeds with
  the standard error over the seeds (one run: the run's own, correlation-corrected
  error), and the mean of their magnitudes (accumulation may go either way);
* the general relaxation fit Delta y_sat + (Delta y_0 - Delta y_sat) exp(-t/tau) of the
  seed-averaged series, where it converges (``fit_note`` says why not otherwise);
* the cost, in particle-steps per run (deterministic; wall times are in runs.csv).

Every column of the summary is a function of the runs' series alone, so a resumed
sweep writes the same bytes as one never stopped.
"""

from __future__ import annotations

import csv
import math
import os

import numpy as np

from .. import io
from ..analysis.late import ensemble
from .jobs import Job, JobResult
from .spec import SweepSpec

__all__ = [
    "summarise",
    "write_sweep",
    "plot_readings",
    "side_columns",
    "SUMMARY_COLUMNS",
    "SIDE_COLUMNS",
]

SUMMARY_COLUMNS = (
    "reading",
    "changes",
    "runs",
    "failed",
    "seeds",
    "seeds_asked",
    "duration",
    "window_from",
    "n_grains",
    "dy_initial_mean",
    "dy_late_mean",
    "dy_late_stderr",
    "dy_late_abs_mean",
    "dy_late_abs_stderr",
    "dy_surface_late_mean",
    "dy_surface_late_stderr",
    "dy_sat_mean_abs",
    "dy_sat_stderr",
    "dy_sat_std",
    "dy_sat_signed",
    "fit_dy_sat",
    "fit_dy_sat_err",
    "fit_dy_0",
    "fit_tau",
    "fit_tau_err",
    "fit_r2",
    "fit_note",
    "fit_surface_sat",
    "fit_surface_sat_err",
    "fit_surface_tau",
    "fit_surface_tau_err",
    "fit_surface_note",
    "particle_steps_per_run",
    "error",
)
RUN_COLUMNS = (
    "run",
    "reading",
    "seed",
    "status",
    "kept",
    "n_grains",
    "duration",
    "dy_initial",
    "dy_late",
    "dy_late_stderr",
    "dy_surface_late",
    "dy_surface_late_stderr",
    "window_from",
    "window_to",
    "dy_final",
    "settle_time",
    "settle_converged",
    "particle_steps",
    "wall_time",
    "path",
    "error",
)


def _r(x) -> str:
    """A float as the shortest text that reads back to the same bits."""
    if x is None:
        return "nan"
    return repr(float(x))


def _mean_err(values, single_err=None) -> tuple[float, float]:
    v = np.asarray(values, dtype=float)
    if len(v) == 0:
        return math.nan, math.nan
    if len(v) == 1:
        return float(v[0]), math.nan if single_err is None else float(single_err)
    return float(v.mean()), float(v.std(ddof=1) / math.sqrt(len(v)))


def _fit_columns(results: list[JobResult], observable: str) -> dict:
    from ..analysis.fits import FitError, fit_relaxation

    ok = [r for r in results if r.ok and len(r.series)]
    if not ok:
        return {"note": "no complete run"}
    t = ok[0].series.t
    if any(len(r.series.t) != len(t) or not np.array_equal(r.series.t, t) for r in ok):
        return {"note": "the runs were sampled at different times"}
    mean = np.mean([getattr(r.series, observable) for r in ok], axis=0)
    if not np.all(np.isfinite(mean)):
        return {"note": f"{observable} not recorded"}
    try:
        fit = fit_relaxation(t - t[0], mean)
    except FitError as exc:
        return {"note": str(exc)}  # quoted by the csv writer where it has commas
    p, e = fit.params, fit.errors
    return {
        "sat": p["dy_sat"],
        "sat_err": e["dy_sat"],
        "dy_0": p["dy_0"],
        "tau": p["tau"],
        "tau_err": e["tau"],
        "r2": fit.r2,
        "note": "",
    }


SIDE_COLUMNS = (
    "side",
    "dy_side_late_mean",
    "dy_side_late_stderr",
    "side_higher",
    "side_higher_ci_low",
    "side_higher_ci_high",
)


def side_columns(late_dy, side: str | None) -> dict:
    """The side columns of a point: its late Delta y signed towards ``side`` (positive:
    that arm higher; Delta y is left minus right), mean over the seeds +- the standard
    error over them; how many runs ended with that arm higher, and the exact
    (Clopper-Pearson) 95 % interval of that fraction (scipy.stats.binomtest)."""
    if side is None:
        return dict.fromkeys(SIDE_COLUMNS, "")
    from scipy.stats import binomtest

    toward = np.asarray(late_dy, dtype=float) * (1.0 if side == "left" else -1.0)
    m, e = _mean_err(toward)
    k, n = int(np.sum(toward > 0)), len(toward)
    lo, hi = (math.nan, math.nan)
    if n:
        ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="exact")
        lo, hi = ci.low, ci.high
    return {
        "side": side,
        "dy_side_late_mean": _r(m),
        "dy_side_late_stderr": _r(e),
        "side_higher": str(k),
        "side_higher_ci_low": _r(lo),
        "side_higher_ci_high": _r(hi),
    }


def summarise(spec: SweepSpec, jobs: list, results: list[JobResult]) -> list[dict]:
    """One dict per point of the sweep (variant x value), in file order, with the
    columns of SUMMARY_COLUMNS (plus the swept parameter's, if any, and, when a reading
    names a side, SIDE_COLUMNS)."""
    groups: dict[tuple, list[int]] = {}
    for k, j in enumerate(jobs):
        tags = dict(j.tags)
        key = (tags.get("variant", ""),) + ((tags[spec.parameter],) if spec.parameter else ())
        groups.setdefault(key, []).append(k)
    by_name = {v.name: v for v in spec._variants()}
    rows = []
    for key, ks in groups.items():
        variant = by_name[key[0]]
        rs = [results[k] for k in ks]
        ok = [r for r in rs if r.ok and r.saturation is not None]
        row = {"reading": variant.name or "base", "changes": variant.changes_text}
        if spec.parameter:
            row[spec.parameter] = _r(key[1])
        late = [r.saturation.value for r in ok]
        m, e = _mean_err(late, ok[0].saturation.stderr if len(ok) == 1 else None)
        am, ae = _mean_err(np.abs(late), ok[0].saturation.stderr if len(ok) == 1 else None)
        surf = [r.surface for r in ok if r.surface is not None]
        sm, se = _mean_err([s.value for s in surf], surf[0].stderr if len(surf) == 1 else None)
        ens = ensemble(ok) if ok else None
        fit = _fit_columns(ok, "dy")
        sfit = _fit_columns(ok, "dy_surface")
        errors = sorted({r.error for r in rs if r.error})
        row.update(
            {
                "runs": str(len(ok)),
                "failed": str(len(rs) - len(ok)),
                "seeds": " ".join(str(r.job.seed) for r in ok),
                # what the sweep file asks: a report of a stopped sweep shows which
                # settings have fewer runs than that (runs < seeds_asked)
                "seeds_asked": str(len(spec.seeds_of(variant))),
                "duration": _r(spec.duration),
                "window_from": _r(ok[0].saturation.t_from) if ok else "nan",
                "n_grains": " ".join(sorted({str(r.n_grains) for r in ok})),
                "dy_initial_mean": _r(np.mean([r.series.dy[0] for r in ok])) if ok else "nan",
                "dy_late_mean": _r(m),
                "dy_late_stderr": _r(e),
                "dy_late_abs_mean": _r(am),
                "dy_late_abs_stderr": _r(ae),
                "dy_surface_late_mean": _r(sm),
                "dy_surface_late_stderr": _r(se),
                "dy_sat_mean_abs": _r(ens.mean) if ens else "nan",
                "dy_sat_stderr": _r(ens.stderr) if ens else "nan",
                "dy_sat_std": _r(ens.std) if ens else "nan",
                "dy_sat_signed": " ".join(_r(v) for v in ens.values) if ens else "",
                "fit_dy_sat": _r(fit.get("sat")),
                "fit_dy_sat_err": _r(fit.get("sat_err")),
                "fit_dy_0": _r(fit.get("dy_0")),
                "fit_tau": _r(fit.get("tau")),
                "fit_tau_err": _r(fit.get("tau_err")),
                "fit_r2": _r(fit.get("r2")),
                "fit_note": fit["note"],
                "fit_surface_sat": _r(sfit.get("sat")),
                "fit_surface_sat_err": _r(sfit.get("sat_err")),
                "fit_surface_tau": _r(sfit.get("tau")),
                "fit_surface_tau_err": _r(sfit.get("tau_err")),
                "fit_surface_note": sfit["note"],
                "particle_steps_per_run": str(int(np.mean([r.particle_steps for r in ok])))
                if ok
                else "0",
                "error": " | ".join(errors),
            }
        )
        if spec.has_sides:
            row.update(side_columns(late, spec.side_of(variant)))
        rows.append(row)
    return rows


def _paths(spec: SweepSpec, directory: str) -> dict[str, str]:
    pre = f"{spec.prefix}_" if spec.prefix else ""
    return {
        k: os.path.join(directory, f"{pre}{k}.{ext}")
        for k, ext in (("summary", "csv"), ("runs", "csv"), ("series", "h5"), ("figure", "png"))
    }


def write_sweep(
    spec: SweepSpec,
    jobs: list,
    results: list[JobResult],
    directory: str | None = None,
    figure: bool = True,
) -> dict[str, str]:
    """Write ``summary.csv``, ``runs.csv``, ``series.h5`` (and ``figure.png``) of a
    sweep into ``directory`` (default the spec's output), each name prefixed by the
    spec's ``prefix``. Returns the paths written."""

    from .results import write_series_file  # results imports this module

    directory = os.fspath(directory or spec.output)
    os.makedirs(directory, exist_ok=True)
    paths = _paths(spec, directory)
    rows = summarise(spec, jobs, results)
    cols = (
        list(SUMMARY_COLUMNS[:2])
        + ([spec.parameter] if spec.parameter else [])
        + list(SUMMARY_COLUMNS[2:])
        + (list(SIDE_COLUMNS) if spec.has_sides else [])
    )
    with io.files.replacing(paths["summary"]) as fh:
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        w.writerows(rows)
    rcols = (
        list(RUN_COLUMNS[:2]) + ([spec.parameter] if spec.parameter else []) + list(RUN_COLUMNS[2:])
    )
    with io.files.replacing(paths["runs"]) as fh:
        w = csv.DictWriter(fh, fieldnames=rcols)
        w.writeheader()
        for k, (j, r) in enumerate(zip(jobs, results)):
            w.writerow(_run_row(spec, k, j, r))

    entries = []
    for k, (j, r) in enumerate(zip(jobs, results)):
        row = _run_row(spec, k, j, r)
        tags = dict(j.tags)
        entries.append(
            (
                r.series,
                {
                    "reading": row["reading"],
                    "status": r.status,
                    "error": r.error or "",
                    "kept": bool(r.kept),
                    "seed": j.seed,
                    "value": float(tags[spec.parameter]) if spec.parameter else math.nan,
                    "duration": spec.duration,
                    "sample_interval": spec.sample_interval,
                    "window": spec.window,
                    "window_time": math.nan if spec.window_time is None else spec.window_time,
                    "n_grains": r.n_grains,
                    "dy_sat": r.saturation.value if r.saturation else math.nan,
                    "dy_sat_stderr": r.saturation.stderr if r.saturation else math.nan,
                    "window_from": r.saturation.t_from if r.saturation else math.nan,
                    "dy_surface_late": r.surface.value if r.surface else math.nan,
                    "dy_surface_late_stderr": r.surface.stderr if r.surface else math.nan,
                    "settle_time": r.settle_time,
                    "settle_converged": r.settle_converged,
                    "wall_time": r.wall_time,
                    "tags": repr(tuple(j.tags)),
                    "scene": j.scene.to_toml() if isinstance(j, Job) else "",
                    "path": getattr(j, "path", None) or "",
                },
            )
        )
    write_series_file(paths["series"], entries, parameter=spec.parameter or "", spec_text=spec.text)
    if figure:
        try:
            plot_readings(spec, jobs, results, rows, paths["figure"])
        except Exception as exc:  # a figure must not cost the numbers
            print(f"utube sweep: warning: no figure: {exc}")
            paths.pop("figure")
    else:
        paths.pop("figure")
    return paths


def _run_row(spec, k, j, r: JobResult) -> dict:
    tags = dict(j.tags)
    s, sf = r.saturation, r.surface
    row = {
        "run": k,
        "reading": tags.get("variant") or "base",
        "seed": j.seed,
        "status": r.status,
        "kept": int(r.kept),
        "n_grains": r.n_grains,
        "duration": _r(spec.duration),
        "dy_initial": _r(r.series.dy[0]) if len(r.series) else "nan",
        "dy_late": _r(s.value) if s else "nan",
        "dy_late_stderr": _r(s.stderr) if s else "nan",
        "dy_surface_late": _r(sf.value) if sf else "nan",
        "dy_surface_late_stderr": _r(sf.stderr) if sf else "nan",
        "window_from": _r(s.t_from) if s else "nan",
        "window_to": _r(s.t_to) if s else "nan",
        "dy_final": _r(r.series.dy[-1]) if len(r.series) else "nan",
        "settle_time": _r(r.settle_time),
        "settle_converged": int(r.settle_converged),
        "particle_steps": r.particle_steps if r.ok else 0,
        "wall_time": f"{r.wall_time:.1f}",
        "path": os.path.relpath(j.path, spec.output) if getattr(j, "path", None) else "",
        "error": r.error or "",
    }
    if spec.parameter:
        row[spec.parameter] = _r(tags[spec.parameter])
    return row


def plot_readings(
    spec: SweepSpec, jobs: list, results: list[JobResult], rows: list[dict], path: str
) -> str:
    """The sweep on one page: (a) each point's seed-averaged Delta y(t) (dashed:
    dy_surface / 2, which a uniform column makes equal to Delta y), (b) each point's
    late means of Delta y and dy_surface with the standard error over seeds."""
    from ..analysis.plotting import _pyplot

    plt = _pyplot()
    n = len(rows)
    fig, (ax1, ax2) = plt.subplots(
        1, 2, figsize=(13, max(4.5, 0.38 * n + 1.5)), gridspec_kw={"width_ratios": [1.4, 1]}
    )
    labels = _panel_runs(ax1, spec, jobs, results)
    _panel_late(ax2, spec, rows, labels)
    title = spec.description or f"utube sweep on {spec.base_name}"
    fig.suptitle(f"{title} — {len(spec.seeds)} seed(s) x {spec.duration:g} t0", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _panel_runs(ax1, spec: SweepSpec, jobs: list, results: list[JobResult]) -> list[str]:
    """(a) each point's seed-averaged Delta y(t), dashed dy_surface / 2; the labels."""
    from ..analysis.plotting import _pyplot

    plt = _pyplot()
    cmap = plt.get_cmap("tab20")
    groups: dict[str, list[JobResult]] = {}
    for j, r in zip(jobs, results):
        tags = dict(j.tags)
        key = (tags.get("variant") or "base") + (
            f", {spec.parameter} = {tags[spec.parameter]:g}" if spec.parameter else ""
        )
        groups.setdefault(key, []).append(r)
    labels = list(groups)
    for k, label in enumerate(labels):
        ok = [r for r in groups[label] if r.ok and len(r.series)]
        if not ok or any(len(r.series) != len(ok[0].series) for r in ok):
            continue
        t = ok[0].series.t
        color = cmap(k % 20)
        ax1.plot(
            t,
            np.mean([r.series.dy for r in ok], axis=0),
            color=color,
            lw=1.2,
            label=f"{label} ({len(ok)})",
        )
        surf = np.mean([r.series.dy_surface for r in ok], axis=0)
        if np.all(np.isfinite(surf)):
            ax1.plot(t, surf / 2, color=color, lw=0.7, ls="--")
    ax1.axhline(0, color="k", lw=0.5)
    if spec.reference is not None:
        value, label = spec.reference
        ax1.axhline(value, color="0.5", lw=0.8, ls=":")
        ax1.text(
            t[-1] if len(results) and len(results[0].series) else 1,
            value + 0.2,
            label,
            ha="right",
            va="bottom",
            color="0.4",
            fontsize=8,
        )
    ax1.set_xlabel(r"$t$ / $t_0$")
    ax1.set_ylabel(r"$\Delta y$ / $d$ (mean over seeds; dashed: $\Delta y_{surface}/2$)")
    ax1.legend(fontsize=7, loc="upper right", ncol=1)
    ax1.set_title("(a) relaxation, mean over seeds", fontsize=10)
    return labels


def _panel_late(ax2, spec: SweepSpec, rows: list[dict], labels: list[str]) -> None:
    """(b) each point's late means of Delta y and dy_surface / 2, +- s.e. over seeds."""
    n = len(rows)
    y = np.arange(n)[::-1]

    def col(name):
        return np.array([float(r[name]) for r in rows])

    ax2.errorbar(
        col("dy_late_mean"),
        y + 0.15,
        xerr=np.nan_to_num(col("dy_late_stderr")),
        fmt="o",
        ms=4,
        capsize=3,
        label=r"$\Delta y$ (centres of mass)",
    )
    ax2.errorbar(
        col("dy_surface_late_mean") / 2,
        y - 0.15,
        xerr=np.nan_to_num(col("dy_surface_late_stderr")) / 2,
        fmt="s",
        ms=4,
        capsize=3,
        label=r"$\Delta y_{surface}/2$",
    )
    for yk, r in zip(y, rows):
        if r["runs"] == "0":  # every run failed or was invalid: say so where its point would be
            why = (
                "blew up"
                if "runaway" in r["error"] or "left the container" in r["error"]
                else "no run"
            )
            ax2.text(
                0.0,
                yk,
                f"  {why} ({r['failed']} of {r['failed']})",
                va="center",
                fontsize=7,
                color="firebrick",
            )
    ax2.axvline(0, color="k", lw=0.5)
    if spec.reference is not None:
        ax2.axvline(spec.reference[0], color="0.5", lw=0.8, ls=":")
    ax2.set_yticks(y)
    ax2.set_yticklabels(labels, fontsize=8)
    late = (
        f"last {spec.window_time:g} t0" if spec.window_time else f"last {spec.window:g} of each run"
    )
    ax2.set_xlabel(rf"late mean / $d$ ({late}; ± standard error over seeds)")
    ax2.legend(fontsize=8, loc="lower right")
    ax2.set_title("(b) plateau per reading", fontsize=10)
