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
from ..sweeps import (
    Job,
    SweepSpec,
    group_by_value,
    load_results,
    load_spec,
    run_sweep,
    write_sweep,
)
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
    "fig5": (0.05, 0.3, 0.6, 0.9, 1.0),  # 0.9: the fig. 2 scene, where the paper gives 11 d
}
_PAPER_DURATION = 30000.0
_QUICK_DURATION = {2: 500.0, 3: 200.0, 4: 200.0, 5: 200.0}
_FIG2_STARTS = (0.0, 20.86)  # Delta y_0 of fig. 2a and 2b
_PAPER_SAYS = {
    3: "peak near d_t = 11 d, ~0 at d_t = 5.5 and 16.7 (ten runs per point)",
    4: "decreases with increasing density (d_t = 11, ten runs per point)",
    5: "small for low e_w, almost constant above e_w ~ 0.6",
}

# What the paper's text gives as numbers (its figures' images are missing: only the
# captions and the text remain, /work/shared/paper). Delta y_sat ~ 11 d is fig. 2's,
# for the scene d_t = 11, rho = 1.27, e_w = 0.9, which is a point of each sweep;
# "practically no unbalance" at d_t = 5.5 and 16.7 is fig. 3's. Nothing else has a
# number: every other point reads "the paper gives no number".
PAPER_DY_SAT = 11.0
# The paper gives its numbers as "~" and "practically no", without errors: we take
# them to +- a fifth of its 11 d (2.2 d), the tolerance of every value test below.
TOLERANCE = 0.2 * PAPER_DY_SAT
# A late mean that moved by more than this (and 3 s.e.) since the window before it is
# still changing: a quarter of the tolerance.
STEADY = TOLERANCE / 4
_FIG2_SCENE = "fig. 2's scene (text: Delta y_sat ~ 11 d)"
_PAPER_POINTS = {
    3: {
        5.5: (0.0, "~ 0 (practically no unbalance)"),
        11.0: (PAPER_DY_SAT, "~ 11 d, " + _FIG2_SCENE),
        16.67: (0.0, "~ 0 (practically no unbalance; text: d_t = 16.7)"),
    },
    4: {1.27: (PAPER_DY_SAT, "~ 11 d, " + _FIG2_SCENE)},
    5: {0.9: (PAPER_DY_SAT, "~ 11 d, " + _FIG2_SCENE)},
}
_NO_NUMBER = "the paper gives no number"
VALUE_TEST = (
    f"value test: reproduced when |ours - paper| <= {TOLERANCE:g} d (a fifth of the "
    "paper's 11 d: it gives '~' without errors) and 2 s.e. <= that, and ours is steady "
    f"(within 3 s.e. or {STEADY:g} d of the same mean over the window before); not "
    "reproduced when |ours - paper| - 2 s.e. > "
    f"{TOLERANCE:g} d; undetermined otherwise"
)
REPRODUCED, NOT_REPRODUCED, UNDETERMINED = "reproduced", "not reproduced", "undetermined"
NO_TEST = "no test"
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


# The sweep file of each figure: its base preset and, for fig. 3, the outer width rule
# (utube.scenes.paper_point is this sweep's point; tests/test_figures.py checks it).
_SWEEP_BASE = {2: ("fig2a", "keep"), 3: ("fig3", "paper"), 4: ("fig4", "keep"), 5: ("fig5", "keep")}


def sweep_text(p: Plan) -> str:
    """The plan as a sweep file (docs/sweeps.md): ``utube sweep`` on it runs the same
    runs into the same files (``figN_summary.csv``, ``figN_runs.csv``,
    ``figN_series.h5`` beside it, run files under ``figN_runs/``). The figure writes it
    as ``figN_sweep.toml`` and stores it in ``figN_series.h5``."""
    base, outer = _SWEEP_BASE[p.figure]
    lines = [
        f"# utube figure {p.figure}: {p.describe()}",
        f'description = "utube figure {p.figure}, {p.preset} preset (the paper, fig. {p.figure})"',
        f'base = "{base}"',
        f'parameter = "{p.parameter}"',
        "values = [" + ", ".join(repr(float(v)) for v in p.values) + "]",
    ]
    if outer != "keep":
        lines.append(f'outer_width = "{outer}"')
    lines += [
        f"seeds = {p.runs}",
        f"duration = {float(p.duration)!r}",
        f"sample_interval = {float(p.sample_interval)!r}",
        f"window = {float(p.window)!r}",
        'output = "."',
        f'prefix = "fig{p.figure}"',
        f'runs = "fig{p.figure}_runs"',
    ]
    return "\n".join(lines) + "\n"


def sweep_spec(p: Plan, outdir: str = ".") -> SweepSpec:
    """The plan as the sweep ``sweep_text(p)`` describes, read as if it were the file
    ``outdir/figN_sweep.toml`` (so its output is ``outdir``)."""
    path = os.path.join(os.fspath(outdir), f"fig{p.figure}_sweep.toml")
    return load_spec(path, text=sweep_text(p))


def jobs_for(p: Plan, run_dir: str | None = None) -> list[Job]:
    """The runs of a figure's plan, the jobs of its sweep (``sweep_spec``); with
    ``run_dir`` each writes its run file there (``<parameter>=<value>/seed<k>.h5``), so
    a stopped figure resumes (docs/sweeps.md)."""
    import dataclasses

    spec = sweep_spec(p)
    if run_dir is not None:
        spec = dataclasses.replace(spec, runs=os.fspath(run_dir))
    return spec.jobs(files=run_dir is not None)


@dataclass
class FigureResult:
    """What a figure function made: ``figure`` (the matplotlib Figure), ``paths`` of
    the files written, ``lines`` (name -> (x, y, yerr) arrays, exactly what was
    plotted and written to ``figN_data.csv``), ``comparison`` rows (statement, paper,
    ours, verdict), the figure's ``verdict`` ("reproduced", "not reproduced" or
    "undetermined", then why) and the ``tests`` it used, the ``results`` of the runs and, for fig. 2, the
    ``fits``."""

    plan: Plan
    figure: object
    paths: dict
    lines: dict
    comparison: list
    results: list
    fits: dict = field(default_factory=dict)
    verdict: str = ""
    tests: str = ""

    def table(self) -> str:
        rows = [tuple(r) + ("",) * (4 - len(r)) for r in self.comparison]
        w = [max(len(r[k]) for r in rows + [("statement", "paper", "ours", "")]) for k in (0, 1, 2)]
        head = f"{'statement':<{w[0]}}  {'paper':<{w[1]}}  {'ours':<{w[2]}}  verdict"
        out = [head, "-" * len(head)]
        out += [f"{a:<{w[0]}}  {b:<{w[1]}}  {c:<{w[2]}}  {d}" for a, b, c, d in rows]
        if self.tests:
            out += ["", "tests: " + self.tests]
        if self.verdict:
            out += ["", f"fig. {self.plan.figure}: {self.verdict}"]
        return "\n".join(out)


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


def _write_comparison(path, rows, verdict):
    """``figN_comparison.csv``: statement, paper, ours, verdict; the last two rows the
    tests used and the figure's verdict."""
    verdict, tests = verdict
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(("statement", "paper", "ours", "verdict"))
        w.writerows(rows)
        w.writerow(("tests", "", "", tests))
        w.writerow(("figure verdict", "", "", verdict))


# ---- the tests against the paper's numbers ------------------------------------------------
def value_verdict(ours: float, err: float, paper: float, tol: float = TOLERANCE) -> str:
    """Ours +- err (one standard error) against the paper's ``paper`` (read to
    +- ``tol``): see VALUE_TEST."""
    if not np.isfinite(ours):
        return f"{UNDETERMINED} (no value)"
    if not (np.isfinite(err) and err >= 0):
        return f"{UNDETERMINED} (no error estimate)"
    diff = abs(ours - paper)
    if diff - 2 * err > tol:
        return NOT_REPRODUCED
    if diff <= tol and 2 * err <= tol:
        return REPRODUCED
    return UNDETERMINED


def _window_before(results) -> tuple[float, float]:
    """|mean Delta y| over the window just before each run's late window (as long as
    it), mean over the runs with its standard error (one run: its own): a late mean
    that differs from it by more than 2 s.e. is still changing."""
    from ..analysis.late import saturation
    from ..series import TimeSeries

    vals, errs = [], []
    for r in results:
        s0, t = r.saturation, np.asarray(r.series.t)
        sel = (t >= s0.t_from - (s0.t_to - s0.t_from) - 1e-9) & (t < s0.t_from - 1e-9)
        if sel.sum() < 2:
            return math.nan, math.nan
        part = TimeSeries(
            **{k: np.asarray(v)[sel] for k, v in r.series.to_dict().items() if k != "t"},
            t=t[sel],
        )
        before = saturation(part, window=1.0)
        vals.append(abs(before.value))
        errs.append(before.stderr)
    if len(vals) > 1:
        return float(np.mean(vals)), float(np.std(vals, ddof=1) / math.sqrt(len(vals)))
    return vals[0], errs[0]


def _steady(verdict: str, mean: float, err: float, results) -> str:
    """A "reproduced" late mean counts only where the run has levelled out: one that
    still differs from the window before it by more than 3 s.e. and more than STEADY
    is undetermined (a decay passing through the paper's value is not a plateau at
    it)."""
    if verdict != REPRODUCED:
        return verdict
    m0, e0 = _window_before(results)
    sigma = math.hypot(err, e0 if np.isfinite(e0) else 0.0)
    if np.isfinite(m0) and abs(mean - m0) > max(3 * sigma, STEADY):
        return f"{UNDETERMINED} (still changing: {m0:.2f} d in the window before)"
    return verdict


def _shortfall(ours: float, paper: float) -> str:
    if paper > 0 and np.isfinite(ours) and abs(ours) < paper:
        ratio = paper / max(abs(ours), 1e-300)
        return f" ({ratio:.0f}x below)" if ratio >= 2 else ""
    return ""


def combine(verdicts) -> str:
    """The figure's verdict from its tests' (rows without a test left out): not
    reproduced when one test fails; reproduced when every test passes; else
    undetermined."""
    tested = [v.split(" (")[0] for v in verdicts if v and not v.startswith(NO_TEST)]
    if not tested:
        return UNDETERMINED
    if NOT_REPRODUCED in tested:
        return NOT_REPRODUCED
    if all(v == REPRODUCED for v in tested):
        return REPRODUCED
    return UNDETERMINED


def _figure_verdict(rows, p: Plan) -> str:
    """One line: the verdict, the tests that failed (or were not decided) and, when the
    runs are not the paper's protocol, a word on what that means."""
    tested = [r for r in rows if r[3] and not r[3].startswith(NO_TEST)]
    v = combine(r[3] for r in rows)
    if not tested:
        text = f"{v}: no statement of the paper with a number was tested here"
    else:
        bad = [r for r in tested if r[3].startswith(NOT_REPRODUCED)]
        open_ = [r for r in tested if r[3].startswith(UNDETERMINED)]
        show = bad if v == NOT_REPRODUCED else open_ if v == UNDETERMINED else tested
        text = (
            f"{v}: {len(tested) - len(bad) - len(open_)} of {len(tested)} test(s) pass"
            + "; "
            + "; ".join(f"{r[0]}: ours {r[2]}, paper {r[1].split(' (')[0]}" for r in show[:3])
        )
    if not p.is_paper:
        text += (
            f" — with {p.describe().split(' — ')[0]}, not the paper's protocol "
            f"({_PAPER_DURATION:g} t0, ten runs per point): this tests what these runs "
            "reach, the paper's runs decide"
        )
    return text


def _pm(v, e, unit=""):
    """value ± error [unit]; without a finite error, the value and a note saying so."""
    from ..analysis.fits import _pm as pm

    suffix = f" {unit}" if unit else ""
    if not np.isfinite(e):
        return f"{v:.3g}{suffix} (no error estimate)"
    return pm(v, e) + suffix


def _annotate(fig, p: Plan, verdict: str = ""):
    color = "0.2" if p.is_paper else "firebrick"
    head = verdict.split(":")[0]
    what = f"\nagainst the paper's numbers: {head} (figN_comparison.csv)" if head else ""
    fig.suptitle(
        p.describe() + what.replace("figN", f"fig{p.figure}"), fontsize="small", color=color
    )


def _finish(fig, p: Plan, outdir, name, lines, comparison, verdict, results):
    os.makedirs(outdir, exist_ok=True)
    # The runs' files through the sweep's one writer, in the sweep's format.
    spec = sweep_spec(p, outdir)
    paths = write_sweep(spec, [r.job for r in results], results, outdir, figure=False)
    paths["sweep"] = os.path.join(outdir, f"{name}_sweep.toml")
    with open(paths["sweep"], "w") as fh:
        fh.write(spec.text)
    paths["png"] = os.path.join(outdir, f"{name}.png")
    paths["data"] = os.path.join(outdir, f"{name}_data.csv")
    paths["comparison"] = os.path.join(outdir, f"{name}_comparison.csv")
    _annotate(fig, p, verdict[0])
    fig.savefig(paths["png"], dpi=120)
    _write_lines(paths["data"], lines)
    _write_comparison(paths["comparison"], comparison, verdict)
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
        ax.axhline(
            PAPER_DY_SAT,
            color="firebrick",
            lw=0.8,
            ls=":",
            label=r"paper's text: $\Delta y_{sat}$ ~ 11 d",
        )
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
    comparison, verdict, tests = _fig2_comparison(groups, fits, p)
    paths = _finish(fig, p, outdir, "fig2", lines, comparison, (verdict, tests), results)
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
        verdict=verdict,
        tests=tests,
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


def order_verdict(value: float, err: float, paper: float, factor: float = 3.0) -> str:
    """An order of magnitude ("~ 1e4 t0"): reproduced when ours is within ``factor`` of
    the paper's and resolved (2 s.e. < ours); not reproduced when ours +- 2 s.e. lies
    wholly outside [paper / factor, paper x factor]; undetermined otherwise."""
    if not (np.isfinite(value) and np.isfinite(err)):
        return f"{UNDETERMINED} (no value)"
    lo, hi = value - 2 * err, value + 2 * err
    if hi < paper / factor or lo > paper * factor:
        return NOT_REPRODUCED
    if paper / factor <= value <= paper * factor and 2 * err < value:
        return REPRODUCED
    return UNDETERMINED


ORDER_TEST = (
    "order test (tau): reproduced when ours is within a factor 3 of the paper's order of "
    "magnitude and 2 s.e. < ours; not reproduced when ours +- 2 s.e. lies outside that"
)


def _fig2_comparison(groups, fits, p: Plan):
    rows = []
    for panel, start in (("a", _FIG2_STARTS[0]), ("b", _FIG2_STARTS[1])):
        rs = groups[float(start)]
        e = ensemble(rs)
        s0 = rs[0].saturation
        rows.append(
            (
                f"({panel}) Delta y at t = 0 (after settling)",
                "0 d" if panel == "a" else "20.86 d",
                ", ".join(f"{r.series.dy[0]:.2f}" for r in rs) + " d",
                NO_TEST,
            )
        )
        rows.append(
            (
                f"({panel}) |mean Delta y| over t >= {s0.t_from:.0f} t0"
                + (f", mean of {len(rs)} runs" if len(rs) > 1 else ""),
                "~ 11 d (Delta y_sat)",
                _pm(e.mean, e.stderr, "d") + _shortfall(e.mean, PAPER_DY_SAT),
                _steady(value_verdict(e.mean, e.stderr, PAPER_DY_SAT), e.mean, e.stderr, rs),
            )
        )
    ga = fits.get("a/growth")
    db = fits.get("b/decay")
    rb = fits.get("b/relaxation")

    def refused(res):
        return res is None or isinstance(res, str)

    def fit_row(name, res, paper, key="dy_sat", unit="d", absval=False, test="value"):
        if refused(res):
            return (name, paper, "fit refused: " + str(res), f"{UNDETERMINED} (no fit)")
        v, er = res.params[key], res.errors[key]
        v = abs(v) if absval else v
        if test == "value":
            verdict = value_verdict(v, er, PAPER_DY_SAT)
            extra = _shortfall(v, PAPER_DY_SAT)
        elif test is None:
            verdict, extra = NO_TEST, ""
        else:
            verdict, extra = order_verdict(v, er, test), ""
        return (name, paper, _pm(v, er, unit) + extra, verdict)

    rows.append(fit_row("(a) growth fit |Delta y_sat|", ga, "~ 11 d", absval=True))
    decay = fit_row("(b) paper-form decay fit Delta y_sat", db, "~ 11 d", test=None)
    if not refused(db):
        # That form ties Delta y_sat to half the start, whatever the run does after.
        decay = decay[:3] + (
            NO_TEST + " (its form sets Delta y_sat near Delta y(0) / 2 = 10.4 d; the "
            "general fit below is the test)",
        )
    rows.append(decay)
    rows.append(fit_row("(b) general relaxation fit Delta y_sat", rb, "~ 11 d (same as (a))"))
    rows.append(fit_row("(a) tau_1", ga, "~ 1e4 t0 (d/tau_1 ~ 1e-4)", "tau", "t0", test=1e4))
    rows.append(
        fit_row("(b) tau_2 (paper form)", db, "~ 1e3 t0 (d/tau_2 ~ 1e-3)", "tau", "t0", test=1e3)
    )
    rows.append(fit_row("(b) tau (general relaxation fit)", rb, "~ 1e3 t0", "tau", "t0", test=1e3))
    for name, res, paper in (("d/tau_1", ga, "~ 1e-4 / t0"), ("d/tau_2", db, "~ 1e-3 / t0")):
        if refused(res):
            rows.append((name, paper, "no fit", NO_TEST))
        else:
            rows.append(
                (
                    name,
                    paper,
                    _pm(1 / res.tau, res.tau_err / res.tau**2, "/ t0"),
                    NO_TEST + " (tau above)",
                )
            )
    if refused(ga) or refused(db):
        rows.append(
            ("tau_1 > tau_2", "yes", "undetermined (a fit was refused)", f"{UNDETERMINED} (no fit)")
        )
    else:
        diff = ga.tau - db.tau
        err = math.hypot(ga.tau_err, db.tau_err)
        verdict = (
            REPRODUCED
            if diff - 2 * err > 0
            else NOT_REPRODUCED
            if diff + 2 * err < 0
            else UNDETERMINED
        )
        rows.append(
            (
                "tau_1 > tau_2",
                "yes",
                f"{'yes' if diff > 0 else 'no'}: tau_1 - tau_2 = " + _pm(diff, err, "t0"),
                verdict,
            )
        )
    if refused(ga):
        rows.append(("saturated by (3 tau_1, 95 %)", "t ~ 23400 t0", "no fit", NO_TEST))
    else:
        rows.append(
            (
                "saturated by (3 tau_1, 95 %)",
                "t ~ 23400 t0",
                _pm(3 * ga.tau, 3 * ga.tau_err, "t0"),
                NO_TEST + " (tau_1 above)",
            )
        )
    rows.append(
        (
            "run length",
            f"{_PAPER_DURATION:g} t0 (our paper preset)",
            f"{p.duration:g} t0",
            NO_TEST,
        )
    )
    tests = VALUE_TEST + "; " + ORDER_TEST + "; tau_1 > tau_2: reproduced when by 2 s.e."
    return rows, _figure_verdict(rows, p), tests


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
        label=(
            rf"ours: $|$mean $\Delta y|$ over the last {p.window:.0%} of each run"
            + (r", mean over runs $\pm$ s.e." if p.runs > 1 else r" $\pm$ its s.e. (one run)")
        ),
    )
    px = sorted(_PAPER_POINTS[figure])
    _plot(
        ax,
        lines,
        "paper",
        px,
        [_PAPER_POINTS[figure][v][0] for v in px],
        "x",
        color="firebrick",
        ms=8,
        mew=2,
        label=r"paper's text ($\Delta y_{sat}$ ~ 11 d in fig. 2's scene; ~0: practically none)",
    )
    ax.axhline(0.0, color="0.6", lw=0.5)
    ax.set_xlabel(_XLABEL[p.parameter])
    ax.set_ylabel(r"$|\Delta y_{sat}|$ / $d$ (ours: late $|$mean $\Delta y|$)")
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
    comparison, verdict, tests = _sweep_comparison(figure, x, mean, err, p, [g for _, g in groups])
    dy0 = np.array([abs(float(r.series.dy[0])) for r in results])
    k = int(np.argmax(dy0))
    comparison.insert(
        -1,
        (
            "|Delta y| at t = 0 (leveled start, after settling)",
            "0",
            f"up to {dy0[k]:.2f} d (at {p.parameter} = {rx[k]:g})",
            NO_TEST,
        ),
    )
    paths = _finish(fig, p, outdir, f"fig{figure}", lines, comparison, (verdict, tests), results)
    return FigureResult(
        plan=p,
        figure=fig,
        paths=paths,
        lines=lines,
        comparison=comparison,
        results=results,
        verdict=verdict,
        tests=tests,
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


def _change_over(x, y, e, lo=-math.inf):
    """(change of the least-squares line of y over the range of x >= lo, its standard
    error, the range), or None with fewer than 3 points."""
    sel = np.asarray(x) >= lo - 1e-9
    xs = np.asarray(x)[sel]
    if len(xs) < 3:
        return None
    sl, se = _slope(xs, np.asarray(y)[sel], np.asarray(e)[sel])
    span = float(xs.max() - xs.min())
    return sl * span, se * span, span


_NAME = {"d_t": "d_t", "density": "rho", "e_w": "e_w"}
_UNIT = {"d_t": " d", "density": " rho0", "e_w": ""}


def _sweep_comparison(figure, x, mean, err, p: Plan, groups=None):
    """Rows (statement, paper, ours, verdict) and the figure's verdict: the paper's
    number at each point of the plan (or "the paper gives no number"), ours beside it
    with its standard error, each number tested (VALUE_TEST); the paper's trend, tested
    on the change of a straight line over the range; where our maximum lies (reported,
    not a test)."""
    name, unit = _NAME[p.parameter], _UNIT[p.parameter]
    known = _PAPER_POINTS[figure]
    rows = []
    tests = [VALUE_TEST]
    for k, (xv, m, e) in enumerate(zip(x, mean, err)):
        match = [v for v in known if abs(v - xv) < 1e-6]
        ours = _pm(m, e, "d")
        if match:
            paper, text = known[match[0]]
            rows.append(
                (
                    f"Delta y_sat at {name} = {xv:g}{unit}",
                    text,
                    ours + _shortfall(m, paper),
                    value_verdict(m, e, paper)
                    if groups is None
                    else _steady(value_verdict(m, e, paper), m, e, groups[k]),
                )
            )
        else:
            rows.append((f"Delta y_sat at {name} = {xv:g}{unit}", _NO_NUMBER, ours, NO_TEST))
    for v, (_paper, text) in known.items():
        if not np.any(np.abs(x - v) < 1e-6):
            rows.append(
                (
                    f"Delta y_sat at {name} = {v:g}{unit}",
                    text,
                    "not run (no point there)",
                    f"{UNDETERMINED} (not run)",
                )
            )
    k = int(np.argmax(mean))
    if figure == 3:
        rows.append(
            (
                "where our largest value lies",
                "near d_t = 11 d (a peak)",
                f"at d_t = {x[k]:g} ({_pm(mean[k], err[k], 'd')})",
                NO_TEST + " (a location only; the heights are tested above)",
            )
        )
    elif figure == 4:
        rows += _density_trend_rows(x, mean, err, tests)
    else:
        rows += _e_w_trend_rows(x, mean, err, tests)
    rows.append(
        (
            "points x runs x duration",
            "ten runs per point (fig. 2 saturates by t ~ 23400 t0)",
            f"{len(x)} x {p.runs} x {p.duration:g} t0",
            NO_TEST,
        )
    )
    return rows, _figure_verdict(rows, p), "; ".join(tests)


def _density_trend_rows(x, mean, err, tests: list) -> list:
    """Fig. 4's trend: the change of a straight line over the densities run (appends
    its test's statement to ``tests``)."""
    rows = []
    ch = _change_over(x, mean, err)
    tests.append(
        f"trend test: the change of a straight line over the range, reproduced when "
        f"it falls by more than 2 s.e., not reproduced when it rises by more than 2 s.e. "
        f"or when its size + 2 s.e. < {TOLERANCE:g} d (flat)"
    )
    if ch is None:
        rows.append(("trend with density", "decreases", "needs >= 3 points", NO_TEST))
    else:
        c, ce, span = ch
        verdict = (
            REPRODUCED
            if c + 2 * ce < 0
            else NOT_REPRODUCED
            if c - 2 * ce > 0 or abs(c) + 2 * ce < TOLERANCE
            else UNDETERMINED
        )
        rows.append(
            (
                "trend with density (change of a line over the range)",
                "decreases (no number)",
                f"{_pm(c, ce, 'd')} over {span:g} rho0",
                verdict,
            )
        )
    return rows


def _e_w_trend_rows(x, mean, err, tests: list) -> list:
    """Fig. 5's trends: flat above e_w = 0.6, and small at low e_w (appends the tests'
    statements to ``tests``)."""
    rows = []
    ch = _change_over(x, mean, err, lo=0.6)
    plateau = np.asarray(x) >= 0.6 - 1e-9
    tests.append(
        f"plateau test: the change of a straight line over e_w >= 0.6, reproduced when "
        f"its size + 2 s.e. <= {TOLERANCE:g} d, not reproduced when its size - 2 s.e. > "
        f"{TOLERANCE:g} d; drop test: the plateau's mean minus the lowest e_w's value, "
        f"reproduced when it exceeds {TOLERANCE:g} d by 2 s.e., not reproduced when it "
        f"stays below {TOLERANCE:g} d by 2 s.e."
    )
    if ch is None:
        rows.append(
            ("flat for e_w >= 0.6", "almost constant (no number)", "needs >= 3 points", NO_TEST)
        )
    else:
        c, ce, span = ch
        verdict = (
            NOT_REPRODUCED
            if abs(c) - 2 * ce > TOLERANCE
            else REPRODUCED
            if abs(c) + 2 * ce <= TOLERANCE
            else UNDETERMINED
        )
        rows.append(
            (
                "flat for e_w >= 0.6 (change of a line over them)",
                "almost constant (no number)",
                f"{_pm(c, ce, 'd')} over {span:g}",
                verdict,
            )
        )
    low = int(np.argmin(x))
    if plateau.sum() >= 1 and not plateau[low]:
        pm_ = float(np.mean(mean[plateau]))
        pe = float(np.sqrt(np.sum(err[plateau] ** 2)) / plateau.sum())
        drop = pm_ - mean[low]
        de = math.hypot(pe, err[low])
        verdict = (
            REPRODUCED
            if drop - 2 * de > TOLERANCE
            else NOT_REPRODUCED
            if drop + 2 * de < TOLERANCE
            else UNDETERMINED
        )
        rows.append(
            (
                f"small at low e_w: plateau mean minus e_w = {x[low]:g}",
                "large (falls rapidly as e_w -> 0; no number)",
                _pm(drop, de, "d"),
                verdict,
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
