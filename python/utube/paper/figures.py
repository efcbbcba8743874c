"""One function per paper figure (docs/reproduction.md): run what it needs, write the PNG and the
data behind it, and set the paper's statements beside our numbers.

``figure2(preset, outdir)`` ... ``figure5(preset, outdir)``, or ``make(n, ...)``;
the command line is ``utube figure N``. Presets:

* ``paper``: the paper's parameters, 30000 t0 per run (the paper's fig. 2 runs to
  beyond t = 23400 t0), its sweep values (``utube.scenes.sweep_values``) and ten runs
  per point; fig. 2 is one run per start, as the paper shows. Hundreds of CPU-hours.
* ``quick``: the same scenes and physics, but 500 t0 per fig. 2 run, 200 t0 per sweep
  run, five sweep values and one run per point: minutes on two cores. These runs are
  far shorter than the growth time the paper reports (tau_1 ~ 1e4 t0), so a quick
  figure shows the early evolution, not the saturation; the plot says so.

Each figure writes, with ``figN`` as prefix: ``figN.png``; ``figN_data.csv`` (every
plotted line or point, in long form: ``line, x, y, yerr``); ``figN_summary.csv``,
``figN_runs.csv`` and ``figN_series.h5`` (``utube.sweeps.write_results``);
``figN_comparison.csv`` (statement, paper, ours). Fig. 2 adds ``fig2_fits.csv``.

Sampling: four samples per drive period (2 pi / omega, rounded to whole time steps),
so that averages over whole periods weigh the phases of the drive equally; at most a
tenth of the duration for very short runs. The saturation estimate is
``utube.analysis.late`` (mean Delta y over the last fifth of each run).
"""

from __future__ import annotations

import csv
import math
import os
import textwrap
from dataclasses import dataclass, field

import numpy as np

from ..analysis.fits import FitError, fit_decay, fit_growth, fit_relaxation
from ..analysis.late import DEFAULT_WINDOW, ensemble
from ..sweeps import Job, group_by_value, load_results, run_sweep, write_results
from ..timing import steps_near
from . import presets as scenes

__all__ = [
    "Plan",
    "plan",
    "FigureResult",
    "figure2",
    "figure3",
    "figure4",
    "figure5",
    "make",
    "PRESETS",
    "FIGURES",
]

PRESETS = ("quick", "paper")
FIGURES = (2, 3, 4, 5)

_QUICK_VALUES = {
    "fig3": (5.5, 8.5, 11.0, 14.0, 16.67),
    "fig4": (0.32, 0.75, 1.27, 2.0, 3.16),
    "fig5": (0.05, 0.3, 0.6, 0.8, 1.0),
}
_PAPER_DURATION = 30000.0
_QUICK_DURATION = {2: 500.0, 3: 200.0, 4: 200.0, 5: 200.0}
_FIG2_STARTS = (0.0, 20.86)  # Delta y_0 of fig. 2a and 2b
_PAPER_SAYS = {
    3: "peak near d_t = 11 d, ~0 at d_t = 5.5 and 16.7 (ten runs per point)",
    4: "decreases with increasing density (d_t = 11, ten runs per point)",
    5: "small for low e_w, almost constant above e_w ~ 0.6",
}
_XLABEL = {
    "d_t": r"tube width $d_t$ / $d$",
    "density": r"grain density $\rho$ / $\rho_0$",
    "e_w": r"grain-wall restitution $e_w$",
}


@dataclass(frozen=True)
class Plan:
    """What a figure runs: ``values`` of the swept parameter (fig. 2: the starts
    Delta y_0), ``runs`` seeds per value, each ``duration`` t0 long."""

    figure: int
    preset: str
    parameter: str
    values: tuple[float, ...]
    runs: int
    duration: float
    sample_interval: float
    window: float = DEFAULT_WINDOW

    @property
    def is_paper(self) -> bool:
        """True when the plan is the paper's protocol in full."""
        ref = plan(self.figure, "paper")
        return self.values == ref.values and self.runs == ref.runs and self.duration == ref.duration

    def describe(self) -> str:
        ref = plan(self.figure, "paper")
        what = (
            f"{self.preset} preset: {self.duration:g} t0 per run, {self.runs} run(s) per "
            f"point, {len(self.values)} point(s)"
        )
        if self.is_paper:
            return what + " (the paper's protocol)"
        return what + (
            f" — NOT the paper's protocol ({ref.duration:g} t0, {ref.runs} run(s), "
            f"{len(ref.values)} point(s))"
        )


def _sample_interval(scene, duration: float) -> float:
    dt = scene.dt
    period = 2 * math.pi / scene.drive.omega
    target = min(period / 4, duration / 10)
    return steps_near(target, dt, minimum=1) * dt


def plan(
    figure: int,
    preset: str = "quick",
    duration: float | None = None,
    runs: int | None = None,
    values=None,
) -> Plan:
    """The runs behind a figure for a preset, with optional overrides."""
    if figure not in FIGURES:
        raise ValueError(f"figure = {figure!r} is invalid: must be one of 2, 3, 4, 5")
    if preset not in PRESETS:
        raise ValueError(f"preset = {preset!r} is invalid: must be 'quick' or 'paper'")
    if figure == 2:
        parameter, vals = "height_difference", _FIG2_STARTS
        n_runs = 1
    else:
        parameter, paper_vals = scenes.sweep_values(f"fig{figure}")
        vals = (
            tuple(float(v) for v in paper_vals)
            if preset == "paper"
            else _QUICK_VALUES[f"fig{figure}"]
        )
        n_runs = 10 if preset == "paper" else 1
    dur = (
        (_PAPER_DURATION if preset == "paper" else _QUICK_DURATION[figure])
        if duration is None
        else float(duration)
    )
    if not (dur > 0):
        raise ValueError(f"duration = {duration!r} is invalid: must be > 0 (t0)")
    if runs is not None:
        if not isinstance(runs, (int, np.integer)) or runs < 1:
            raise ValueError(f"runs = {runs!r} is invalid: must be an integer >= 1")
        n_runs = int(runs)
    if values is not None:
        vals = tuple(float(v) for v in values)
        if not vals:
            raise ValueError("values is empty")
    return Plan(
        figure=figure,
        preset=preset,
        parameter=parameter,
        values=tuple(vals),
        runs=n_runs,
        duration=dur,
        sample_interval=_sample_interval(scenes.paper("fig2a"), dur),
    )


def _scene(figure: int, value: float):
    if figure == 2:
        return scenes.paper("fig2a" if value == 0.0 else "fig2b").replace(
            grains={"height_difference": float(value)}
        )
    return scenes.paper_point(f"fig{figure}", value)


def jobs_for(p: Plan, run_dir: str | None = None) -> list[Job]:
    """The runs of a figure's plan; with ``run_dir`` each writes its run file there
    (``<parameter>=<value>/seed<k>.h5``), so a stopped figure resumes (docs/sweeps.md)."""
    return [
        Job(
            _scene(p.figure, v),
            seed=s,
            duration=p.duration,
            sample_interval=p.sample_interval,
            window=p.window,
            tags=((p.parameter, v),),
            path=None
            if run_dir is None
            else os.path.join(run_dir, f"{p.parameter}={v!r}", f"seed{s}.h5"),
        )
        for v in p.values
        for s in range(p.runs)
    ]


@dataclass
class FigureResult:
    """What a figure function made: ``figure`` (the matplotlib Figure), ``paths`` of
    the files written, ``lines`` (name -> (x, y, yerr) arrays, exactly what was
    plotted and written to ``figN_data.csv``), ``comparison`` rows (statement, paper,
    ours), the ``results`` of the runs and, for fig. 2, the ``fits``."""

    plan: Plan
    figure: object
    paths: dict
    lines: dict
    comparison: list
    results: list
    fits: dict = field(default_factory=dict)

    def table(self) -> str:
        w0 = max(len(r[0]) for r in self.comparison)
        w1 = max(len(r[1]) for r in self.comparison)
        head = f"{'statement':<{w0}}  {'paper':<{w1}}  ours"
        rows = [f"{a:<{w0}}  {b:<{w1}}  {c}" for a, b, c in self.comparison]
        return "\n".join([head, "-" * len(head)] + rows)


# ---- output helpers ------------------------------------------------------------------
def _new_figure(figsize):
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, layout="constrained")


def _plot(ax, lines, name, x, y, *args, yerr=None, **kw):
    """Plot a line and remember exactly what was plotted under ``name``."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if yerr is None:
        (artist,) = ax.plot(x, y, *args, **kw)
        artist.set_gid(name)
        lines[name] = (x, y, np.full(len(x), np.nan))
    else:
        yerr = np.asarray(yerr, dtype=float)
        cont = ax.errorbar(x, y, *args, yerr=np.where(np.isfinite(yerr), yerr, 0.0), **kw)
        cont.lines[0].set_gid(name)
        lines[name] = (x, y, yerr)


def _write_lines(path, lines):
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(("line", "x", "y", "yerr"))
        for name, (x, y, e) in lines.items():
            for a, b, c in zip(x, y, e):
                w.writerow((name, repr(float(a)), repr(float(b)), repr(float(c))))


def read_lines(path) -> dict:
    """``figN_data.csv`` back as name -> (x, y, yerr) arrays."""
    out: dict[str, list] = {}
    with open(path, newline="") as fh:
        for row in csv.DictReader(fh):
            out.setdefault(row["line"], []).append(
                (float(row["x"]), float(row["y"]), float(row["yerr"]))
            )
    return {k: tuple(np.array(c) for c in zip(*v)) for k, v in out.items()}


def _write_comparison(path, rows):
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(("statement", "paper", "ours"))
        w.writerows(rows)


def _pm(v, e, unit=""):
    """value ± error [unit]; without a finite error, the value and a note saying so."""
    from ..analysis.fits import _pm as pm

    suffix = f" {unit}" if unit else ""
    if not np.isfinite(e):
        return f"{v:.3g}{suffix} (no error estimate)"
    return pm(v, e) + suffix


def _annotate(fig, p: Plan):
    color = "0.2" if p.is_paper else "firebrick"
    fig.suptitle(p.describe(), fontsize="small", color=color)


def _finish(fig, p: Plan, outdir, name, lines, comparison, results, spec_text=None):
    os.makedirs(outdir, exist_ok=True)
    paths = write_results(results, outdir, p.parameter, spec_text=spec_text, basename=name)
    paths["png"] = os.path.join(outdir, f"{name}.png")
    paths["data"] = os.path.join(outdir, f"{name}_data.csv")
    paths["comparison"] = os.path.join(outdir, f"{name}_comparison.csv")
    _annotate(fig, p)
    fig.savefig(paths["png"], dpi=120)
    _write_lines(paths["data"], lines)
    _write_comparison(paths["comparison"], comparison)
    return paths


# ---- fig. 2 ------------------------------------------------------------------------------
def _try(fit, t, y):
    try:
        return fit(t, y)
    except FitError as exc:
        return str(exc)


def _aligned_mean(results, flip: bool):
    """Mean Delta y(t) over runs; with ``flip`` each run is first turned so that its
    late-time Delta y is positive (a leveled start accumulates in either arm)."""
    t = results[0].series.t
    ys = []
    for r in results:
        if len(r.series.t) != len(t) or not np.array_equal(r.series.t, t):
            raise ValueError("runs of one point must share their sampling times")
        sign = -1.0 if (flip and r.saturation.value < 0) else 1.0
        ys.append(sign * np.asarray(r.series.dy))
    return t, np.mean(ys, axis=0)


def figure2(
    preset: str = "quick",
    outdir: str = ".",
    duration: float | None = None,
    runs: int | None = None,
    workers: int | None = None,
    scheduler=None,
    progress: bool = False,
    replot=None,
) -> FigureResult:
    """Paper fig. 2: Delta y(t) from (a) a leveled start and (b) Delta y_0 = 20.86 d,
    with the growth fit on (a) and the paper's decay fit (and the general relaxation
    fit) on (b). With several runs per start the fits use the mean of the runs, each
    turned so that its late-time Delta y is positive for (a). ``replot``: the
    ``fig2_series.h5`` of an earlier run of this figure, drawn again without running."""
    p, results = _plan_and_results(
        2, preset, duration, runs, None, workers, scheduler, progress, replot, outdir=outdir
    )
    groups = dict(group_by_value(results, p.parameter))
    fig = _new_figure((11, 4.6))
    axes = fig.subplots(1, 2, sharey=False)
    lines: dict = {}
    fits: dict = {}
    for ax, (panel, start) in zip(axes, (("a", _FIG2_STARTS[0]), ("b", _FIG2_STARTS[1]))):
        rs = groups[float(start)]
        for k, r in enumerate(rs):
            _plot(
                ax,
                lines,
                f"{panel}/run{k}_seed{r.job.seed}",
                r.series.t,
                r.series.dy,
                "-",
                lw=0.8,
                alpha=0.8 if len(rs) == 1 else 0.5,
                label=f"seed {r.job.seed}" if len(rs) <= 4 else None,
            )
        t, y = (
            (rs[0].series.t, np.asarray(rs[0].series.dy))
            if len(rs) == 1
            else _aligned_mean(rs, flip=(panel == "a"))
        )
        if len(rs) > 1:
            _plot(ax, lines, f"{panel}/mean", t, y, "-", color="k", lw=1.2, label="mean of runs")
        models = (
            (("growth", fit_growth),)
            if panel == "a"
            else (("decay", fit_decay), ("relaxation", fit_relaxation))
        )
        tt = np.linspace(float(t[0]), float(t[-1]), 300)
        refusals = []
        for (model, fn), style in zip(models, ("--", ":")):
            res = _try(fn, t, y)
            fits[f"{panel}/{model}"] = res
            if not isinstance(res, str):
                _plot(
                    ax,
                    lines,
                    f"{panel}/fit_{model}",
                    tt,
                    res.curve(tt),
                    style,
                    color="k",
                    lw=1.4,
                    label=res.label,
                )
            else:
                why = res.split(": ", 1)[1] if res.startswith(f"{model} fit: ") else res
                refusals.append(textwrap.fill(f"{model} fit refused: {why}", 80))
        if refusals:
            # Below the axes, where it cannot cover the curves.
            ax.text(
                0.0,
                -0.16,
                "\n".join(refusals),
                transform=ax.transAxes,
                fontsize=6.5,
                color="firebrick",
                va="top",
                ha="left",
            )
        ax.axhline(0.0, color="0.6", lw=0.5)
        ax.set_xlabel(r"$t$ / $t_0$")
        ax.set_ylabel(r"$\Delta y$ / $d$")
        ax.set_title(
            f"({panel}) "
            + (
                "leveled start"
                if panel == "a"
                else rf"unbalanced start, $\Delta y_0$ = {start:g} d"
            ),
            fontsize="medium",
        )
        ax.legend(loc="upper right", fontsize="x-small")
    comparison = _fig2_comparison(groups, fits, p)
    paths = _finish(fig, p, outdir, "fig2", lines, comparison, results)
    paths["fits"] = os.path.join(outdir, "fig2_fits.csv")
    _write_fits(paths["fits"], fits)
    return FigureResult(
        plan=p,
        figure=fig,
        paths=paths,
        lines=lines,
        comparison=comparison,
        results=results,
        fits=fits,
    )


def _write_fits(path, fits):
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(
            (
                "panel",
                "model",
                "status",
                "dy_sat",
                "dy_sat_err",
                "tau",
                "tau_err",
                "dy_0",
                "dy_0_err",
                "reduced_chi2",
                "r2",
                "inefficiency",
                "n",
                "message",
            )
        )
        for key, res in fits.items():
            panel, model = key.split("/")
            if isinstance(res, str):
                w.writerow((panel, model, "refused") + ("",) * 10 + (res,))
                continue
            e = res.errors
            d0, d0e = (res.params["dy_0"], e["dy_0"]) if "dy_0" in res.params else (res.dy_0, "")
            w.writerow(
                (
                    panel,
                    model,
                    "ok",
                    repr(res.dy_sat),
                    repr(e["dy_sat"]),
                    repr(res.tau),
                    repr(e["tau"]),
                    repr(d0),
                    repr(d0e) if d0e != "" else "",
                    repr(res.reduced_chi2),
                    repr(res.r2),
                    repr(res.inefficiency),
                    res.n,
                    str(res),
                )
            )


def _fig2_comparison(groups, fits, p: Plan):
    rows = []
    sat = {}
    for panel, start in (("a", _FIG2_STARTS[0]), ("b", _FIG2_STARTS[1])):
        rs = groups[float(start)]
        e = ensemble(rs)
        sat[panel] = e
        s0 = rs[0].saturation
        rows.append(
            (
                f"({panel}) Delta y at t = 0 (after settling)",
                "0 d" if panel == "a" else "20.86 d",
                ", ".join(f"{r.series.dy[0]:.2f}" for r in rs) + " d",
            )
        )
        rows.append(
            (
                f"({panel}) late-time mean |Delta y| (t >= {s0.t_from:.0f} t0)",
                "~ 11 d (saturation)",
                _pm(e.mean, e.stderr, "d"),
            )
        )
    ga = fits.get("a/growth")
    db = fits.get("b/decay")
    rb = fits.get("b/relaxation")

    def fit_txt(res, key="dy_sat", unit="d", absval=False):
        if isinstance(res, str):
            return "fit refused: " + res
        v, er = res.params[key], res.errors[key]
        return _pm(abs(v) if absval else v, er, unit)

    rows.append(("(a) growth fit |Delta y_sat|", "~ 11 d", fit_txt(ga, absval=True)))
    rows.append(("(b) paper-form decay fit Delta y_sat", "~ 11 d", fit_txt(db)))
    rows.append(("(b) general relaxation fit Delta y_sat", "~ 11 d (same as (a))", fit_txt(rb)))
    rows.append(("(a) tau_1", "~ 1e4 t0 (d/tau_1 ~ 1e-4)", fit_txt(ga, "tau", "t0")))
    rows.append(("(b) tau_2 (paper form)", "~ 1e3 t0 (d/tau_2 ~ 1e-3)", fit_txt(db, "tau", "t0")))
    rows.append(("(b) tau (general relaxation fit)", "~ 1e3 t0", fit_txt(rb, "tau", "t0")))
    for name, res, paper in (("d/tau_1", ga, "~ 1e-4 / t0"), ("d/tau_2", db, "~ 1e-3 / t0")):
        if isinstance(res, str) or res is None:
            rows.append((name, paper, "no fit"))
        else:
            rows.append((name, paper, _pm(1 / res.tau, res.tau_err / res.tau**2, "/ t0")))
    if isinstance(ga, str) or isinstance(db, str) or ga is None or db is None:
        rows.append(("tau_1 > tau_2", "yes", "undetermined (a fit was refused)"))
    else:
        diff = ga.tau - db.tau
        err = math.hypot(ga.tau_err, db.tau_err)
        rows.append(
            (
                "tau_1 > tau_2",
                "yes",
                f"{'yes' if diff > 0 else 'no'}: tau_1 - tau_2 = " + _pm(diff, err, "t0"),
            )
        )
    if isinstance(ga, str) or ga is None:
        rows.append(("saturated by (3 tau_1, 95 %)", "t ~ 23400 t0", "no fit"))
    else:
        rows.append(
            ("saturated by (3 tau_1, 95 %)", "t ~ 23400 t0", _pm(3 * ga.tau, 3 * ga.tau_err, "t0"))
        )
    rows.append(("run length", f"{_PAPER_DURATION:g} t0 (our paper preset)", f"{p.duration:g} t0"))
    return rows


# ---- figs. 3-5 ------------------------------------------------------------------------------
def _plan_and_results(
    figure, preset, duration, runs, values, workers, scheduler, progress, replot, outdir="."
):
    if replot is None:
        p = plan(figure, preset, duration, runs, values)
        # Each run in its own file under figN_runs/: progress in grain-steps read from
        # the files, and a stopped figure continues where it was (finished runs kept).
        jobs = jobs_for(p, os.path.join(outdir, f"fig{figure}_runs"))
        results = run_sweep(jobs, workers=workers, scheduler=scheduler, progress=progress)
        failed = [r for r in results if not r.ok]
        if failed:
            raise RuntimeError(
                f"{len(failed)} run(s) of figure {figure} failed, the first: {failed[0].error}"
            )
        return p, results
    results = load_results(replot)
    if not results:
        raise ValueError(f"{replot} holds no runs")
    p = plan(figure, preset, duration, runs, values)
    key = p.parameter
    if any(key not in r.job.tag_dict for r in results):
        raise ValueError(
            f"{replot} is not the output of figure {figure} (its runs have no {key!r} tag)"
        )
    durations = {r.job.duration for r in results}
    if len(durations) != 1:
        raise ValueError(f"{replot} mixes run durations {sorted(durations)}")
    groups = group_by_value(results, key)
    p = Plan(
        figure=figure,
        preset=preset,
        parameter=key,
        values=tuple(v for v, _ in groups),
        runs=max(len(rs) for _, rs in groups),
        duration=durations.pop(),
        sample_interval=results[0].job.sample_interval,
        window=results[0].job.window,
    )
    return p, results


def _sweep_figure(
    figure: int,
    preset,
    outdir,
    duration,
    runs,
    workers,
    scheduler,
    progress,
    values=None,
    replot=None,
) -> FigureResult:
    p, results = _plan_and_results(
        figure, preset, duration, runs, values, workers, scheduler, progress, replot, outdir=outdir
    )
    groups = group_by_value(results, p.parameter)
    x = np.array([v for v, _ in groups])
    ens = [ensemble(rs) for _, rs in groups]
    mean = np.array([e.mean for e in ens])
    err = np.array([e.stderr for e in ens])
    fig = _new_figure((7, 4.8))
    ax = fig.add_subplot()
    lines: dict = {}
    rx = np.array([float(r.job.tag_dict[p.parameter]) for r in results])
    ry = np.array([r.saturation.magnitude for r in results])
    if p.runs > 1:
        _plot(ax, lines, "runs", rx, ry, "o", ms=3, color="0.6", label="single runs")
    _plot(
        ax,
        lines,
        "mean",
        x,
        mean,
        fmt="o-",
        yerr=err,
        capsize=3,
        lw=1,
        label=rf"mean $|\Delta y|$ over the last {p.window:.0%} of each run",
    )
    ax.axhline(0.0, color="0.6", lw=0.5)
    ax.set_xlabel(_XLABEL[p.parameter])
    ax.set_ylabel(r"$|\Delta y_{sat}|$ / $d$")
    ax.set_title(
        f"Fig. {figure}: "
        + {
            3: r"$\Delta y_{sat}$ vs tube width",
            4: r"$\Delta y_{sat}$ vs grain density",
            5: r"$\Delta y_{sat}$ vs grain-wall restitution",
        }[figure],
        fontsize="medium",
    )
    ax.text(
        0.98,
        0.02,
        "paper: " + _PAPER_SAYS[figure],
        transform=ax.transAxes,
        ha="right",
        va="bottom",
        fontsize="x-small",
        color="0.3",
    )
    ax.legend(loc="best", fontsize="x-small")
    comparison = _sweep_comparison(figure, x, mean, err, p)
    dy0 = np.array([abs(float(r.series.dy[0])) for r in results])
    k = int(np.argmax(dy0))
    comparison.insert(
        -1,
        (
            "|Delta y| at t = 0 (leveled start, after settling)",
            "0",
            f"up to {dy0[k]:.2f} d (at {p.parameter} = {rx[k]:g})",
        ),
    )
    paths = _finish(fig, p, outdir, f"fig{figure}", lines, comparison, results)
    return FigureResult(
        plan=p, figure=fig, paths=paths, lines=lines, comparison=comparison, results=results
    )


def _slope(x, y, e):
    """Least-squares slope of y(x) with its standard error (weights 1/e^2 where the
    errors are known, otherwise unweighted with the scatter as noise)."""
    x, y, e = map(np.asarray, (x, y, e))
    if len(x) < 3:
        return float("nan"), float("nan")
    w = 1 / e**2 if np.all(np.isfinite(e) & (e > 0)) else None
    coef, cov = np.polyfit(x, y, 1, w=None if w is None else np.sqrt(w), cov=True)
    return float(coef[0]), float(math.sqrt(cov[0, 0]))


def _sweep_comparison(figure, x, mean, err, p: Plan):
    def at(v):
        k = int(np.argmin(np.abs(x - v)))
        return f"{_pm(mean[k], err[k], 'd')} at {x[k]:g}"

    rows = []
    if figure == 3:
        k = int(np.argmax(mean))
        rows.append(
            (
                "peak of Delta y_sat",
                "near d_t = 11 d",
                f"at d_t = {x[k]:g} ({_pm(mean[k], err[k], 'd')})",
            )
        )
        rows.append(("Delta y_sat at d_t = 5.5", "~ 0 (practically no unbalance)", at(5.5)))
        rows.append(("Delta y_sat at d_t = 16.7", "~ 0 (practically no unbalance)", at(16.67)))
    elif figure == 4:
        s, se = _slope(x, mean, err)
        rows.append(
            (
                "trend with density",
                "decreases",
                f"slope {_pm(s, se, 'd per rho0')}" if np.isfinite(s) else "needs >= 3 points",
            )
        )
        rows.append(("Delta y_sat at lowest density", "largest", at(x.min())))
        rows.append(("Delta y_sat at highest density", "smallest", at(x.max())))
    else:
        sel = x >= 0.6 - 1e-9
        s, se = _slope(x[sel], mean[sel], err[sel])
        rows.append(("Delta y_sat at low e_w", "small (accumulation frustrated)", at(x.min())))
        rows.append(("Delta y_sat at high e_w", "plateau", at(x.max())))
        rows.append(
            (
                "slope for e_w >= 0.6",
                "~ 0 (flat)",
                f"{_pm(s, se, 'd')}" if np.isfinite(s) else "needs >= 3 points at e_w >= 0.6",
            )
        )
    rows.append(
        (
            "points x runs x duration",
            "ten runs per point",
            f"{len(x)} x {p.runs} x {p.duration:g} t0",
        )
    )
    return rows


def figure3(
    preset="quick",
    outdir=".",
    duration=None,
    runs=None,
    workers=None,
    scheduler=None,
    progress=False,
    values=None,
    replot=None,
) -> FigureResult:
    """Paper fig. 3: abs(Delta y_sat) against the tube width d_t (L_x from the paper's
    widths, N for a fill to L_y/2; ``utube.scenes.paper_point``)."""
    return _sweep_figure(
        3, preset, outdir, duration, runs, workers, scheduler, progress, values, replot
    )


def figure4(
    preset="quick",
    outdir=".",
    duration=None,
    runs=None,
    workers=None,
    scheduler=None,
    progress=False,
    values=None,
    replot=None,
) -> FigureResult:
    """Paper fig. 4: abs(Delta y_sat) against the grain density, d_t = 11."""
    return _sweep_figure(
        4, preset, outdir, duration, runs, workers, scheduler, progress, values, replot
    )


def figure5(
    preset="quick",
    outdir=".",
    duration=None,
    runs=None,
    workers=None,
    scheduler=None,
    progress=False,
    values=None,
    replot=None,
) -> FigureResult:
    """Paper fig. 5: abs(Delta y_sat) against the grain-wall restitution e_w."""
    return _sweep_figure(
        5, preset, outdir, duration, runs, workers, scheduler, progress, values, replot
    )


def make(figure: int, preset: str = "quick", outdir: str = ".", **kw) -> FigureResult:
    """``figureN(preset, outdir, **kw)`` for N = figure. ``replot=`` an earlier
    ``figN_series.h5`` draws the figure again from its runs instead of running."""
    fn = {2: figure2, 3: figure3, 4: figure4, 5: figure5}.get(figure)
    if fn is None:
        raise ValueError(f"figure = {figure!r} is invalid: must be one of 2, 3, 4, 5")
    if figure == 2:
        if kw.pop("values", None) is not None:
            raise ValueError("values= applies to the sweeps (figures 3, 4, 5), not to figure 2")
    return fn(preset, outdir, **kw)
