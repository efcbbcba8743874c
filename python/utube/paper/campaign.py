"""The campaigns of docs/campaign/: the questions the paper leaves to its neighbours,
each a set of sweep files whose summaries join into one table (docs/reproduction.md).

* ``mechanisms``: what makes grains accumulate without air? a) unequal chambers
  (Ohtsuki's container and its mirror image, the U-tube with arms of 8.5 d and 13.5 d):
  how many runs end with the wider side higher; b) symmetric containers (Ohtsuki's with
  equal chambers, Akiyama's box) beside Akiyama's ~20 d; c) a tilted drive and a tube
  that is not plumb, beside the plumb tube.
* ``figures``: the paper's figs. 3-5 screened, every point of their axes, beside the
  value the paper's own curve reaches by the same time.
* ``air``: the U-tube (open at the top) and Akiyama's box with and without the gas of
  docs/model.md, at 200 um and 1 mm, 1 atm and 50 Torr, three drive frequencies: does
  |Delta y| grow, and how (none, saturating, divergent)?

``run_campaign(name, directory)`` runs (or resumes) each sweep file of a campaign and
writes ``<name>_summary.csv`` (one row per setting, the columns of ``COLUMNS[name]``)
and ``<name>_figure.png``; ``utube campaign NAME`` is its command. A setting whose sweep
has not finished is a row with ``runs = 0`` and its estimated cost.

The sweep files are kept in docs/campaign/ of the source tree and installed with the
package (CMakeLists.txt copies them to ``utube/paper/campaigns/``), so a campaign runs
from any folder: ``sweep_files`` finds them (in ``directory`` when it holds them, else
in ``campaign_sources()``), and ``campaign_specs`` points each file's outputs and run
files into ``directory``, never into the folder the file was read from.
"""

from __future__ import annotations

import csv
import math
import os
import sys
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "Setting",
    "CAMPAIGNS",
    "COLUMNS",
    "CampaignFilesError",
    "campaign_sources",
    "sweep_files",
    "campaign_specs",
    "campaign_rows",
    "figure_verdicts",
    "paper_curve",
    "run_campaign",
    "write_campaign",
]

# The paper's growth from a leveled start (fig. 2a, its section 3): Delta y_sat = 11 d,
# d/tau_1 ~ 1e-4, i.e. tau_1 ~ 1e4 t0.
PAPER_DY_SAT = 11.0
PAPER_TAU_1 = 1.0e4
AKIYAMA_DRY = 20.0  # d: Akiyama's accumulation below 50 Torr, as the paper reports it


def paper_curve(dy_sat: float, t_from: float, t_to: float, tau: float = PAPER_TAU_1) -> float:
    """The mean of the paper's growth Delta y_sat (1 - exp(-t/tau_1)) over the late
    window [t_from, t_to] (t0): what the paper's curve would read where ours is read."""
    span = t_to - t_from
    mean_exp = tau * (math.exp(-t_from / tau) - math.exp(-t_to / tau)) / span
    return dy_sat * (1.0 - mean_exp)


@dataclass(frozen=True)
class Setting:
    """One row of a campaign: the reading ``reading`` of the sweep file ``sweep`` (its
    stem), under the name ``name``; ``extra`` holds the row's campaign-specific columns
    (its part, tilt angles, figure, the paper's or a neighbour's value)."""

    name: str
    sweep: str
    reading: str
    extra: dict = field(default_factory=dict)


def _mechanisms() -> tuple[Setting, ...]:
    out = [
        Setting("ohtsuki_wide_right", "mechanisms_ohtsuki", "wide_right", {"part": "a"}),
        Setting("ohtsuki_wide_left", "mechanisms_ohtsuki", "wide_left", {"part": "a"}),
        Setting("utube_arms_8p5_13p5", "mechanisms", "arms_8p5_13p5", {"part": "a"}),
        Setting("ohtsuki_equal", "mechanisms_ohtsuki", "equal", {"part": "b"}),
        Setting(
            "akiyama2001",
            "mechanisms_akiyama",
            "akiyama2001",
            {"part": "b", "reference": AKIYAMA_DRY, "reference_is": "Akiyama below 50 Torr"},
        ),
        Setting("utube_vertical", "mechanisms", "vertical", {"part": "c", "drive_tilt": 0.0}),
    ]
    for angle in (0.5, 1.0, 2.0, 3.0, 5.0, 10.0):
        tag = f"{angle:g}".replace(".", "p")
        out.append(
            Setting(
                f"drive_tilt_{tag}",
                "mechanisms_tilt",
                f"drive_tilt_{tag}",
                {"part": "c", "drive_tilt": angle, "gravity_tilt": 0.0},
            )
        )
    for angle in (1.0, 3.0):
        tag = f"{angle:g}"
        out.append(
            Setting(
                f"gravity_tilt_{tag}",
                "mechanisms_tilt",
                f"gravity_tilt_{tag}",
                {"part": "c", "drive_tilt": 0.0, "gravity_tilt": angle},
            )
        )
    return tuple(out)


_FIG_SAYS = {
    3: "peak near d_t = 11; practically no unbalance at 5.5 and 16.7",
    4: "Delta y_sat decreases with increasing density",
    5: "small for low e_w, almost constant above e_w ~ 0.6",
}


def _figures() -> tuple[Setting, ...]:
    def row(name, reading, figure, parameter, value, paper_sat=math.nan):
        return Setting(
            name,
            "figures",
            reading,
            {
                "figure": figure,
                "parameter": parameter,
                "value": value,
                "paper_sat": paper_sat,
                "paper_says": _FIG_SAYS[figure],
            },
        )

    out = []
    for d_t in (5.5, 8.5, 11.0, 14.0, 16.67):
        reading = "base" if d_t == 11.0 else f"d_t_{d_t:g}".replace(".", "p")
        sat = PAPER_DY_SAT if d_t == 11.0 else 0.0 if d_t in (5.5, 16.67) else math.nan
        out.append(row(f"fig3_d_t_{d_t:g}", reading, 3, "d_t", d_t, sat))
    for rho in (0.32, 0.75, 1.27, 2.0, 3.16):
        reading = "base" if rho == 1.27 else f"density_{rho:g}".replace(".", "p")
        sat = PAPER_DY_SAT if rho == 1.27 else math.nan
        out.append(row(f"fig4_density_{rho:g}", reading, 4, "density", rho, sat))
    for e_w in (0.05, 0.25, 0.5, 0.75, 0.9, 1.0):
        reading = "base" if e_w == 0.9 else f"e_w_{e_w:g}".replace(".", "p")
        sat = PAPER_DY_SAT if e_w == 0.9 else math.nan
        out.append(row(f"fig5_e_w_{e_w:g}", reading, 5, "e_w", e_w, sat))
    return tuple(out)


def _air() -> tuple[Setting, ...]:
    """The U-tube (air.toml, open at the top) and Akiyama's box (air_akiyama.toml), dry
    and with the gas (docs/model.md, "Interstitial air")."""
    out = []
    for reading, grain, pressure, omega in (
        ("dry", "", "", 0.49),
        ("air_200um_1atm", 200e-6, 101325.0, 0.49),
        ("air_200um_50torr", 200e-6, 6666.0, 0.49),
        ("air_1mm_1atm", 1e-3, 101325.0, 0.49),
        ("air_1mm_50torr", 1e-3, 6666.0, 0.49),
        ("dry_w025", "", "", 0.25),
        ("air_200um_1atm_w025", 200e-6, 101325.0, 0.25),
        ("air_200um_50torr_w025", 200e-6, 6666.0, 0.25),
        ("dry_w1", "", "", 1.0),
        ("air_200um_1atm_w1", 200e-6, 101325.0, 1.0),
    ):
        extra = {"container": "utube, open top", "grain_diameter": grain, "pressure": pressure}
        out.append(Setting(f"utube_{reading}", "air", reading, dict(extra, omega=omega)))
    for reading, grain, pressure in (
        ("dry", "", ""),
        ("air_200um_1atm", 200e-6, 101325.0),
        ("air_200um_50torr", 200e-6, 6666.0),
    ):
        extra = {"container": "akiyama2001", "grain_diameter": grain, "pressure": pressure}
        out.append(Setting(f"akiyama_{reading}", "air_akiyama", reading, dict(extra, omega=0.49)))
    return tuple(out)


CAMPAIGNS = {"mechanisms": _mechanisms(), "figures": _figures(), "air": _air()}

_COMMON = (
    "setting",
    "changes",
    "start",
    "runs",
    "duration",
    "dy_late_mean",
    "dy_late_stderr",
    "abs_dy_late_mean",
    "abs_dy_late_stderr",
)
_TAIL = ("window_from", "n_grains", "particle_steps_per_run", "wall_seconds", "sweep", "reading")
COLUMNS = {
    "mechanisms": _COMMON
    + (
        "part",
        "side",
        "dy_side_late_mean",
        "dy_side_late_stderr",
        "wider_higher",
        "wider_higher_ci_low",
        "wider_higher_ci_high",
        "drive_tilt",
        "gravity_tilt",
        "fit_dy_sat",
        "fit_dy_sat_err",
        "fit_tau",
        "fit_tau_err",
        "fit_note",
        "reference",
        "reference_is",
    )
    + _TAIL,
    "air": _COMMON
    + (
        "container",
        "grain_diameter",
        "pressure",
        "omega",
        "growth_form",
        "growth_rate",
        "growth_rate_err",
        "growth_change",
        "growth_change_err",
        "growth_note",
    )
    + _TAIL,
    "figures": _COMMON
    + (
        "figure",
        "parameter",
        "value",
        "paper_value",
        "paper_says",
    )
    + _TAIL,
}


# The file-name prefix of each sweep file's outputs, where it is not the file's stem: a
# sweep named like its campaign would write the campaign's own <name>_summary.csv.
PREFIXES = {"mechanisms": "mechanisms_utube", "air": "air_utube", "figures": "figures_screen"}


def _outputs(directory: str, stem: str, kind: str) -> str:
    """The path of a sweep file's ``<prefix>_<kind>`` in ``directory``."""
    return os.path.join(directory, f"{PREFIXES.get(stem, stem)}_{kind}")


def _read(path: str) -> list[dict]:
    if not os.path.exists(path):
        return []
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def campaign_rows(name: str, directory: str) -> list[dict]:
    """The rows of campaign ``name`` from the sweeps' files in ``directory`` (their
    ``<stem>_summary.csv`` and ``<stem>_runs.csv``); a setting not yet run is a row
    with runs = 0."""
    if name not in CAMPAIGNS:
        raise ValueError(f"unknown campaign {name!r}; the campaigns are " + ", ".join(CAMPAIGNS))
    rows = []
    for s in CAMPAIGNS[name]:
        summary = {r["reading"]: r for r in _read(_outputs(directory, s.sweep, "summary.csv"))}
        runs = [
            r for r in _read(_outputs(directory, s.sweep, "runs.csv")) if r["reading"] == s.reading
        ]
        got = summary.get(s.reading)
        row = dict.fromkeys(COLUMNS[name], "")
        row.update(setting=s.name, start="leveled", sweep=f"{s.sweep}.toml", reading=s.reading)
        row.update({k: _text(v) for k, v in s.extra.items() if k in row})
        if got is None or got["runs"] == "0":
            row.update(runs="0", changes=got["changes"] if got else "(not run)")
            failed = got.get("failed", "0") if got else "0"
            note = next((k for k in ("growth_note", "fit_note") if k in row), None)
            if failed not in ("", "0") and note:  # every run of it failed: say how
                row[note] = f"{failed} run(s) failed: {got.get('error', '')}"
            rows.append(row)
            continue
        row.update(
            changes=got["changes"],
            runs=got["runs"],
            duration=got["duration"],
            dy_late_mean=got["dy_late_mean"],
            dy_late_stderr=got["dy_late_stderr"],
            abs_dy_late_mean=got["dy_late_abs_mean"],
            abs_dy_late_stderr=got["dy_late_abs_stderr"],
            window_from=got["window_from"],
            n_grains=got["n_grains"],
            particle_steps_per_run=got["particle_steps_per_run"],
            wall_seconds=_text(
                sum(float(r["wall_time"]) for r in runs if r["status"] == "complete")
            ),
        )
        if name == "mechanisms":
            for key in ("side", "dy_side_late_mean", "dy_side_late_stderr"):
                row[key] = got.get(key, "")
            if s.extra["part"] == "a":
                row["wider_higher"] = got.get("side_higher", "")
                row["wider_higher_ci_low"] = got.get("side_higher_ci_low", "")
                row["wider_higher_ci_high"] = got.get("side_higher_ci_high", "")
            for key in ("fit_dy_sat", "fit_dy_sat_err", "fit_tau", "fit_tau_err", "fit_note"):
                row[key] = got[key]
        elif name == "air":
            row.update(_growth_columns(directory, s))
        else:
            t_to = float(got["duration"])
            sat = s.extra["paper_sat"]
            row["paper_value"] = _text(
                paper_curve(sat, float(got["window_from"]), t_to)
                if math.isfinite(sat)
                else math.nan
            )
        rows.append(row)
    return rows


def _growth_columns(directory: str, s: Setting) -> dict:
    """How the setting's seed-mean |Delta y|(t) grows (``analysis.classify_growth``):
    none, saturating or divergent, with its rate, read from the sweep's series file."""
    from ..analysis import FitError, classify_growth
    from ..sweeps import read_results

    path = _outputs(directory, s.sweep, "series.h5")
    runs = [
        r for r in read_results(path) if r["reading"] == s.reading and r["status"] == "complete"
    ]
    if not runs or any(len(r["series"].t) != len(runs[0]["series"].t) for r in runs):
        return {"growth_note": "no complete runs with the same sampling"}
    t = runs[0]["series"].t
    y = np.mean([np.abs(r["series"].dy) for r in runs], axis=0)
    try:
        g = classify_growth(t, y)
    except FitError as exc:
        return {"growth_note": str(exc)}
    return {
        "growth_form": g.form,
        "growth_rate": _text(g.rate),
        "growth_rate_err": _text(g.rate_err),
        "growth_change": _text(g.change),
        "growth_change_err": _text(g.change_err),
        "growth_note": g.note,
    }


def _text(v) -> str:
    if isinstance(v, (float, np.floating)):
        return repr(float(v))  # numpy 2's repr of np.float64 is "np.float64(...)"
    return str(v)


def smallest_resolved_tilt(rows: list[dict], key: str = "drive_tilt") -> float | None:
    """The smallest angle ``key`` (drive_tilt or gravity_tilt, the other at 0) whose late
    Delta y is more than 3 standard errors from zero: the verticality an experiment on
    this tube needs. None when no angle run resolves one."""
    other = "gravity_tilt" if key == "drive_tilt" else "drive_tilt"
    angles = []
    for r in rows:
        if r.get("part") != "c" or r["runs"] in ("", "0") or float(r[other] or 0.0) != 0.0:
            continue
        angle = float(r[key] or 0.0)
        m, e = float(r["dy_late_mean"]), float(r["dy_late_stderr"])
        if angle != 0.0 and abs(m) > 3 * e:
            angles.append(angle)
    return min(angles) if angles else None


def figure_verdicts(rows: list[dict]) -> list[dict]:
    """Per figure of the ``figures`` campaign: is the paper's trend there, beyond 2
    standard errors of late |Delta y|?

    * fig. 3: a peak: |Delta y| at d_t = 11 above both ends (5.5 and 16.67);
    * fig. 4: a fall: the weighted least-squares slope of |Delta y| against density
      below zero;
    * fig. 5: frustration at small e_w: |Delta y| at e_w = 0.05 below the mean over
      e_w >= 0.6.
    Each verdict gives the tested difference (or slope) with its standard error, and
    the base point beside the paper's curve at the same time."""
    by_fig: dict[int, list[dict]] = {}
    for r in rows:
        if r["runs"] not in ("", "0"):
            by_fig.setdefault(int(r["figure"]), []).append(r)
    out = []
    for fig in (3, 4, 5):
        got = {float(r["value"]): r for r in by_fig.get(fig, [])}

        def v(x, got=got):
            return float(got[x]["abs_dy_late_mean"]), float(got[x]["abs_dy_late_stderr"])

        test, diff, err = "", math.nan, math.nan
        if fig == 3 and {5.5, 11.0, 16.67} <= set(got):
            (m, e), (a, ea), (b, eb) = v(11.0), v(5.5), v(16.67)
            worst = max((a, ea), (b, eb))
            diff, err = m - worst[0], math.hypot(e, worst[1])
            test = "|dy|(d_t=11) - max(|dy|(5.5), |dy|(16.67))"
        elif fig == 4 and len(got) >= 3:
            x = np.array(sorted(got))
            y, e = np.array([v(k) for k in x]).T
            w = 1.0 / np.maximum(e, 1e-12) ** 2
            xm = np.sum(w * x) / np.sum(w)
            diff = float(np.sum(w * (x - xm) * y) / np.sum(w * (x - xm) ** 2))
            err = float(1.0 / math.sqrt(np.sum(w * (x - xm) ** 2)))
            test = "weighted slope of |dy| against density (d per rho_0)"
        elif fig == 5 and 0.05 in got and any(k >= 0.6 for k in got):
            hi = [v(k) for k in got if k >= 0.6]
            mh = float(np.mean([m for m, _ in hi]))
            eh = math.sqrt(sum(e**2 for _, e in hi)) / len(hi)
            m0, e0 = v(0.05)
            diff, err = mh - m0, math.hypot(eh, e0)
            test = "mean |dy|(e_w >= 0.6) - |dy|(e_w = 0.05)"
        sign = -1.0 if fig == 4 else 1.0  # fig. 4's trend is a negative slope
        if not test:
            verdict = "not enough points run"
        elif sign * diff > 2 * err:
            verdict = "trend present (beyond 2 standard errors)"
        else:
            verdict = "absent within the errors"
        out.append(
            {
                "figure": fig,
                "paper_says": _FIG_SAYS[fig],
                "test": test,
                "value": diff,
                "stderr": err,
                "verdict": verdict,
            }
        )
    return out


def write_campaign(name: str, directory: str) -> dict[str, str]:
    """Write ``<name>_summary.csv`` (and for figures ``figures_verdicts.csv``) and
    ``<name>_figure.png`` into ``directory`` from its sweeps' results."""
    from ..io import files

    rows = campaign_rows(name, directory)
    paths = {"summary": os.path.join(directory, f"{name}_summary.csv")}
    with files.replacing(paths["summary"]) as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS[name])
        w.writeheader()
        w.writerows(rows)
    if name == "figures":
        paths["verdicts"] = os.path.join(directory, "figures_verdicts.csv")
        verdicts = figure_verdicts(rows)
        with files.replacing(paths["verdicts"]) as fh:
            w = csv.DictWriter(fh, fieldnames=list(verdicts[0]))
            w.writeheader()
            w.writerows({k: _text(v) for k, v in r.items()} for r in verdicts)
    try:
        paths["figure"] = _plot(name, rows, os.path.join(directory, f"{name}_figure.png"))
    except Exception as exc:  # a figure must not cost the numbers
        print(f"utube campaign: warning: no figure: {exc}")
    return paths


class CampaignFilesError(FileNotFoundError):
    """A campaign's sweep files are nowhere this package looks: the message names
    every folder it looked in."""


def campaign_sources() -> list[str]:
    """The folders the campaigns' sweep files are looked for in, in order: the copy
    installed with the package (``utube/paper/campaigns/``) and the source tree's
    ``docs/campaign/`` (utube imported from a checkout's ``python/`` folder)."""
    here = os.path.dirname(os.path.abspath(__file__))
    return [
        os.path.join(here, "campaigns"),
        os.path.normpath(os.path.join(here, "..", "..", "..", "docs", "campaign")),
    ]


def _stems(name: str) -> list[str]:
    if name not in CAMPAIGNS:
        raise ValueError(f"unknown campaign {name!r}; the campaigns are " + ", ".join(CAMPAIGNS))
    return list(dict.fromkeys(s.sweep for s in CAMPAIGNS[name]))


def sweep_files(name: str, directory: str | None = None) -> dict[str, str | None]:
    """``{stem: path}`` of each sweep file of campaign ``name``: from ``directory`` when
    it holds any of them (your own edited copies, or docs/campaign/ of the source tree;
    a file it lacks is None, skipped with a warning), else from the first folder of
    ``campaign_sources()`` that holds them all. CampaignFilesError, naming every folder
    looked in, when none does."""
    stems = _stems(name)
    looked = []
    if directory is not None:
        found = {st: os.path.join(directory, f"{st}.toml") for st in stems}
        if any(os.path.isfile(p) for p in found.values()):
            return {st: p if os.path.isfile(p) else None for st, p in found.items()}
        looked.append(os.path.abspath(directory))
    for folder in campaign_sources():
        found = {st: os.path.join(folder, f"{st}.toml") for st in stems}
        if all(os.path.isfile(p) for p in found.values()):
            return found
        looked.append(folder)
    raise CampaignFilesError(
        f"campaign {name!r}: its sweep files ("
        + ", ".join(f"{st}.toml" for st in stems)
        + ") are in none of the folders looked in: "
        + ", ".join(dict.fromkeys(looked))
        + " (they are installed with utube in utube/paper/campaigns/, and kept in the "
        "source tree's docs/campaign/: reinstall utube, or copy them into the results "
        "folder)"
    )


def campaign_specs(name: str, directory: str) -> list[tuple[str, str | None, object]]:
    """``(stem, path, spec)`` per sweep file of campaign ``name``, in order, each spec
    writing into ``directory``: its ``output`` and ``runs`` folders, which a sweep file
    gives relative to its own folder, are taken relative to ``directory`` instead (the
    same folders when the file is in ``directory``; an installed file never writes
    beside itself). ``path`` and ``spec`` are None for a file ``directory`` lacks."""
    import dataclasses

    from ..sweeps import load_spec

    out = []
    for stem, path in sweep_files(name, directory).items():
        if path is None:
            out.append((stem, None, None))
            continue
        spec = load_spec(path)
        if spec.prefix != PREFIXES.get(stem, stem):
            raise ValueError(
                f"{path}: prefix = {spec.prefix!r}; campaign {name!r} reads "
                f"{PREFIXES.get(stem, stem)!r}_summary.csv from it"
            )
        here = os.path.dirname(os.path.abspath(path))
        root = os.path.abspath(directory)

        def moved(folder, here=here, root=root):
            return os.path.normpath(os.path.join(root, os.path.relpath(folder, here)))

        spec = dataclasses.replace(spec, output=moved(spec.output), runs=moved(spec.runs))
        out.append((stem, path, spec))
    return out


def run_campaign(name: str, directory: str, *, workers=None, progress: bool = True) -> dict:
    """Run (or resume: finished runs are kept) every sweep file of campaign ``name``, in
    order, writing into ``directory`` (``campaign_specs``: the files from ``directory``
    when it holds them, else the installed ones), then write its summary
    (``write_campaign``). A sweep file that ``directory`` lacks is skipped with a
    warning (its settings stay rows with runs = 0)."""
    from ..sweeps import run_sweep, write_sweep

    os.makedirs(directory, exist_ok=True)
    for stem, path, spec in campaign_specs(name, directory):
        if spec is None:
            print(
                f"utube campaign: warning: {os.path.join(directory, stem + '.toml')} is not "
                "there: its settings are not run"
            )
            continue
        jobs = spec.job_table(files=True)
        print(
            f"utube campaign {name}: {path}, {len(jobs)} run(s); run files in {spec.runs}",
            flush=True,
        )
        if progress and not sys.stdout.isatty():  # no bar: say what is coming
            from ..sweeps.cost import expected

            said = expected(jobs, workers)
            if said:
                print(f"utube campaign {name}: {path}: {said}", flush=True)
        write_sweep(spec, jobs, run_sweep(jobs, workers=workers, progress=progress))
    return write_campaign(name, directory)


def _plot(name: str, rows: list[dict], path: str) -> str:
    from ..analysis.plotting import _pyplot

    plt = _pyplot()
    done = [r for r in rows if r["runs"] not in ("", "0")]
    draw = {"air": _plot_air, "figures": _plot_figures}.get(name, _plot_mechanisms)
    fig = draw(plt, done)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _plot_air(plt, done):
    fig, ax = plt.subplots(figsize=(9, max(3.5, 0.4 * len(done) + 1.5)))
    y = np.arange(len(done))[::-1]
    ax.errorbar(
        [float(r["abs_dy_late_mean"]) for r in done],
        y,
        xerr=[float(r["abs_dy_late_stderr"]) for r in done],
        fmt="o",
        capsize=3,
    )
    for yk, r in zip(y, done):
        ax.text(float(r["abs_dy_late_mean"]), yk + 0.15, f"  {r['growth_form']}", fontsize=7)
    ax.set_yticks(y)
    ax.set_yticklabels([r["setting"] for r in done], fontsize=8)
    ax.set_xlabel("late |Delta y| / d (mean over seeds ± s.e.), growth form of |Delta y|(t)")
    ax.axvline(0, color="k", lw=0.5)
    ax.set_title("With air and without (docs/model.md, 'Interstitial air')", fontsize=9)
    return fig


def _plot_figures(plt, done):
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    for ax, (f, xlabel) in zip(axes, ((3, "d_t / d"), (4, "density / rho_0"), (5, "e_w"))):
        rs = sorted((r for r in done if r["figure"] == str(f)), key=lambda r: float(r["value"]))
        x = [float(r["value"]) for r in rs]
        ax.errorbar(
            x,
            [float(r["abs_dy_late_mean"]) for r in rs],
            yerr=[float(r["abs_dy_late_stderr"]) for r in rs],
            fmt="o-",
            capsize=3,
            label="ours: late |Delta y|",
        )
        pv = [
            (float(r["value"]), float(r["paper_value"]))
            for r in rs
            if r["paper_value"] not in ("", "nan")
        ]
        if pv:
            ax.plot(*zip(*pv), "s", color="firebrick", label="the paper's curve, same time")
        ax.set_xlabel(xlabel)
        ax.set_title(f"fig. {f}: {_FIG_SAYS[f]}", fontsize=8)
        ax.axhline(0, color="k", lw=0.5)
    axes[0].set_ylabel("late |Delta y| / d")
    axes[0].legend(fontsize=7)
    return fig


def _plot_mechanisms(plt, done):
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(13, 4.5))
    ab = [r for r in done if r["part"] in ("a", "b")]
    y = np.arange(len(ab))[::-1]
    col = [float(r["dy_side_late_mean"] or r["dy_late_mean"]) for r in ab]
    err = [float(r["dy_side_late_stderr"] or r["dy_late_stderr"]) for r in ab]
    a1.errorbar(
        col,
        y,
        xerr=err,
        fmt="o",
        capsize=3,
        label="late Delta y towards the wider side (b: left minus right)",
    )
    a1.errorbar(
        [float(r["abs_dy_late_mean"]) for r in ab],
        y - 0.2,
        xerr=[float(r["abs_dy_late_stderr"]) for r in ab],
        fmt="s",
        ms=3,
        capsize=3,
        label="late |Delta y|",
    )
    a1.set_yticks(y)
    a1.set_yticklabels([f"{r['part']}) {r['setting']}" for r in ab], fontsize=8)
    a1.axvline(0, color="k", lw=0.5)
    a1.axvline(AKIYAMA_DRY, color="0.5", ls=":", lw=0.8)
    a1.set_xlabel("d (dotted: Akiyama's ~20 d)")
    a1.legend(fontsize=7)
    a1.set_title("a), b): unequal and symmetric containers", fontsize=9)
    c = [r for r in done if r["part"] == "c"]
    for key, marker in (("drive_tilt", "o"), ("gravity_tilt", "s")):
        other = "gravity_tilt" if key == "drive_tilt" else "drive_tilt"
        pts = [r for r in c if float(r[other] or 0.0) == 0.0]
        if key == "gravity_tilt":  # the plumb control belongs to the drive's line
            pts = [r for r in pts if float(r[key] or 0.0) != 0.0]
        pts = sorted(pts, key=lambda r: float(r[key] or 0.0))
        if not pts:
            continue
        x = [float(r[key] or 0.0) for r in pts]
        # right arm minus left: positive when the arm the tilt points to is higher
        a2.errorbar(
            x,
            [-float(r["dy_late_mean"]) for r in pts],
            yerr=[float(r["dy_late_stderr"]) for r in pts],
            fmt=marker + "-",
            capsize=3,
            label=f"{key.replace('_', ' ')}: late Delta y (right minus left)",
        )
        fits = [
            (xi, -float(r["fit_dy_sat"]))
            for xi, r in zip(x, pts)
            if r["fit_dy_sat"] not in ("", "nan")
        ]
        if fits:
            a2.plot(
                *zip(*fits),
                marker,
                mfc="none",
                color="0.4",
                label=f"{key.replace('_', ' ')}: fitted Delta y_sat",
            )
    a2.axhline(0, color="k", lw=0.5)
    a2.set_xlabel("tilt angle / degrees (positive: towards the right arm)")
    a2.set_ylabel("d")
    a2.legend(fontsize=7)
    a2.set_title("c) a tilted drive, a tube not plumb", fontsize=9)
    return fig
