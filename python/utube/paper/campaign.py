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
  |Delta y| grow, and how (none, saturating, divergent)? With the low-frequency controls
  in a 400 d tall open tube (air_tall.toml) and the pressures down to 0.5 Torr; a failed
  run's partial series is reported beside the survivors.
* ``arms``: why the wider arm rises: the U-tube with unequal arms (a) the law in the
  asymmetry d_right - d_left (``arms_law``, arms_law.csv), (b) the ingredients at
  (8.5, 13.5), (c) the saturation over 12000 t0. Its table signs Delta y towards the
  right arm, the wider one (positive: the wider arm higher; the other tables keep left
  minus right).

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
import re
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
    "welch",
    "arms_law",
    "tilt_law",
    "tilt_tests",
    "smallest_resolved_tilt",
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
        # the tilts' plumb control in their own sweep (its seeds 0-2 are mechanisms.toml's
        # runs): what each angle is judged against (tilt_tests)
        Setting(
            "tilt_vertical",
            "mechanisms_tilt",
            "vertical",
            {"part": "c", "drive_tilt": 0.0, "gravity_tilt": 0.0},
        ),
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
        ("dry_w025", "", "", 0.25),  # fails here (grains leave the tube): air_tall.toml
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
    # air_tall.toml: the same tube 400 d tall (no grain reaches its top), the low-frequency
    # controls dry and with the gas, the pressures down to 0.5 Torr, the paper's drive dry
    for reading, grain, pressure, omega in (
        ("dry_w025", "", "", 0.25),
        ("air_200um_1atm_w025", 200e-6, 101325.0, 0.25),
        ("air_200um_50torr_w025", 200e-6, 6666.0, 0.25),
        ("dry", "", "", 0.49),
        ("air_200um_5torr_w025", 200e-6, 666.6, 0.25),
        ("air_200um_0p5torr_w025", 200e-6, 66.66, 0.25),
    ):
        extra = {"container": "utube 400 d, open top", "grain_diameter": grain}
        extra.update(pressure=pressure, omega=omega)
        out.append(Setting(f"tall_{reading}", "air_tall", reading, extra))
    return tuple(out)


_PAPER_WALLS = "the paper's: rough walls (e_w = 0.9), grains mu = 0.5"


def _arms() -> tuple[Setting, ...]:
    """The U-tube with unequal arms (arms.toml, arms_long.toml): a) the law in the
    asymmetry d_right - d_left, b) the ingredients at (8.5, 13.5), c) 12000 t0."""
    out = []
    for reading, left, right in (
        ("symmetric", 11.0, 11.0),
        ("arms_10p5_11p5", 10.5, 11.5),
        ("arms_10_12", 10.0, 12.0),
        ("arms_9p5_12p5", 9.5, 12.5),
        ("arms_8p5_13p5", 8.5, 13.5),
        ("arms_7_15", 7.0, 15.0),
    ):
        extra = {"part": "a", "d_left": left, "d_right": right, "ingredient": _PAPER_WALLS}
        out.append(Setting(reading, "arms", reading, dict(extra, asymmetry=right - left)))
    for reading, ingredient in (
        ("specular", "specular walls (e_w = 0.9)"),
        ("soft_walls", "soft frictional walls (mu_w = 0.5, e_w = 0.9)"),
        ("rough_e_w_0p5", "rough walls at e_w = 0.5"),
        ("rough_e_w_1", "rough walls at e_w = 1.0"),
        ("frictionless", "frictionless grains (mu = 0), rough walls (e_w = 0.9)"),
    ):
        extra = {"part": "b", "d_left": 8.5, "d_right": 13.5, "asymmetry": 5.0}
        out.append(Setting(reading, "arms", reading, dict(extra, ingredient=ingredient)))
    extra = {"part": "c", "d_left": 8.5, "d_right": 13.5, "asymmetry": 5.0}
    out.append(
        Setting(
            "long_arms_8p5_13p5", "arms_long", "arms_8p5_13p5", dict(extra, ingredient=_PAPER_WALLS)
        )
    )
    return tuple(out)


CAMPAIGNS = {
    "mechanisms": _mechanisms(),
    "figures": _figures(),
    "air": _air(),
    "arms": _arms(),
}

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
        "plumb_diff",
        "plumb_diff_stderr",
        "plumb_dof",
        "plumb_p",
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
        "failed_runs",
        "failed_at",
        "failed_dy_last",
        "failed_error",
        "settle_unconverged",
    )
    + _TAIL,
    # Delta y (dy_late_mean, fit_dy_sat) signed towards the right arm, the wider one:
    # positive, the wider arm higher (arms.toml's side = "right")
    "arms": _COMMON
    + (
        "part",
        "d_left",
        "d_right",
        "asymmetry",
        "ingredient",
        "side",
        "wider_higher",
        "wider_higher_ci_low",
        "wider_higher_ci_high",
        "dy_change",
        "dy_change_stderr",
        "grains_moved",
        "grains_moved_stderr",
        "fit_dy_sat",
        "fit_dy_sat_err",
        "fit_tau",
        "fit_tau_err",
        "fit_note",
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
PREFIXES = {
    "mechanisms": "mechanisms_utube",
    "air": "air_utube",
    "figures": "figures_screen",
    "arms": "arms_utube",
}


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
    ``<stem>_summary.csv``, ``<stem>_runs.csv`` and, for the air and arms tables,
    ``<stem>_series.h5``); a setting not yet run is a row with runs = 0."""
    if name not in CAMPAIGNS:
        raise ValueError(f"unknown campaign {name!r}; the campaigns are " + ", ".join(CAMPAIGNS))
    rows, cache = [], {}
    for s in CAMPAIGNS[name]:
        summary = {r["reading"]: r for r in _read(_outputs(directory, s.sweep, "summary.csv"))}
        runs = [
            r for r in _read(_outputs(directory, s.sweep, "runs.csv")) if r["reading"] == s.reading
        ]
        got = summary.get(s.reading)
        row = dict.fromkeys(COLUMNS[name], "")
        row.update(setting=s.name, start="leveled", sweep=f"{s.sweep}.toml", reading=s.reading)
        row.update({k: _text(v) for k, v in s.extra.items() if k in row})
        if name == "air":  # failed runs and unconverged settles, beside the survivors
            row.update(_failed_columns(_records(directory, s.sweep, cache), s.reading, runs))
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
            row.update(_mechanism_columns(s, got))
        elif name == "air":
            row.update(_growth_columns(_records(directory, s.sweep, cache), s.reading))
        elif name == "arms":
            row.update(_arms_columns(s, got, _records(directory, s.sweep, cache)))
        else:
            t_to = float(got["duration"])
            sat = s.extra["paper_sat"]
            row["paper_value"] = _text(
                paper_curve(sat, float(got["window_from"]), t_to)
                if math.isfinite(sat)
                else math.nan
            )
        rows.append(row)
    if name == "mechanisms":
        _plumb_columns(rows)
    return rows


def _records(directory: str, stem: str, cache: dict) -> list[dict]:
    """The runs of a sweep's series file (``sweeps.read_results``: each run's series,
    status and error, failed runs with what they sampled before failing), read once per
    file; none when the file is not there."""
    from ..sweeps import read_results

    path = _outputs(directory, stem, "series.h5")
    if path not in cache:
        try:
            cache[path] = read_results(path)
        except (FileNotFoundError, OSError):
            cache[path] = []
    return cache[path]


def _mechanism_columns(s: Setting, got: dict) -> dict:
    out = {k: got.get(k, "") for k in ("side", "dy_side_late_mean", "dy_side_late_stderr")}
    if s.extra["part"] == "a":
        out["wider_higher"] = got.get("side_higher", "")
        out["wider_higher_ci_low"] = got.get("side_higher_ci_low", "")
        out["wider_higher_ci_high"] = got.get("side_higher_ci_high", "")
    for key in ("fit_dy_sat", "fit_dy_sat_err", "fit_tau", "fit_tau_err", "fit_note"):
        out[key] = got[key]
    return out


_FAILED_AT = re.compile(r"\(t = ([-+0-9.eE]+)\)")


def _failed_columns(records: list[dict], reading: str, runs: list[dict]) -> dict:
    """A setting's failed runs beside its survivors: how many, when each failed (the
    time its error names, else its last sample's), its last sampled Delta y (d, left
    minus right) and the errors; and how many of its runs (runs.csv) did not converge
    in their settle (settle_converged = 0)."""
    failed = [r for r in records if r["reading"] == reading and r["status"] != "complete"]
    at, last = [], []
    for r in failed:
        series, said = r["series"], _FAILED_AT.search(r.get("error") or "")
        at.append(
            float(said.group(1)) if said else float(series.t[-1]) if len(series) else math.nan
        )
        last.append(float(series.dy[-1]) if len(series) else math.nan)
    unconverged = sum(r.get("settle_converged", "1") == "0" for r in runs)
    return {
        "failed_runs": str(len(failed)),
        "failed_at": " ".join(_text(v) for v in at),
        "failed_dy_last": " ".join(_text(v) for v in last),
        "failed_error": " | ".join(sorted({r.get("error") or "" for r in failed} - {""})),
        "settle_unconverged": str(unconverged),
    }


def _growth_columns(records: list[dict], reading: str) -> dict:
    """How the setting's seed-mean |Delta y|(t) grows (``analysis.classify_growth``):
    none, saturating or divergent, with its rate, read from the sweep's series file
    (its complete runs; the failed ones are in ``_failed_columns``)."""
    from ..analysis import FitError, classify_growth

    runs = [r for r in records if r["reading"] == reading and r["status"] == "complete"]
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


def grains_moved(series, window_from: float) -> float:
    """The grains a run moved into the right arm: the late mean (t >= window_from) of
    (n_right - n_left) / 2 less its value at the first sample (the leveled start, where
    a wider right arm already holds more grains at the same height)."""
    half = (np.asarray(series.n_right, float) - np.asarray(series.n_left, float)) / 2.0
    late = np.asarray(series.t) >= window_from
    return float(np.mean(half[late]) - half[0]) if late.any() else math.nan


def dy_change(series, window_from: float) -> float:
    """A run's change of Delta y towards the right arm: the late mean (t >= window_from)
    of right minus left less its value at the first sample. The leveled start of arms of
    unequal widths is not level in Delta y (the surfaces' heights are measured over
    discrete grains in arms of different widths), so the late value alone mixes that
    offset with what the shaking did; the change is what the shaking did."""
    right = -np.asarray(series.dy, float)  # series.dy is left minus right
    late = np.asarray(series.t) >= window_from
    return float(np.mean(right[late]) - right[0]) if late.any() else math.nan


def _arms_columns(s: Setting, got: dict, records: list[dict]) -> dict:
    """The arms table's columns of a setting: Delta y signed towards the right (wider)
    arm, the runs with the wider arm higher, the grains moved (mean over the complete
    runs +- the standard error over them) and the growth fit, signed the same way."""
    right = got.get("side") == "right"
    flip = (lambda v: v) if right else (lambda v: _text(-float(v)))
    out = {
        "side": "right",
        "dy_late_mean": got["dy_side_late_mean"] if right else flip(got["dy_late_mean"]),
        # the sign does not change the error; one run: the run's own (correlation-
        # corrected) error, which the side column lacks
        "dy_late_stderr": got["dy_late_stderr"],
        "fit_dy_sat": _text(-float(got["fit_dy_sat"])),  # the fit is of left minus right
    }
    if s.extra["asymmetry"] > 0 and right:
        out["wider_higher"] = got.get("side_higher", "")
        out["wider_higher_ci_low"] = got.get("side_higher_ci_low", "")
        out["wider_higher_ci_high"] = got.get("side_higher_ci_high", "")
    for key in ("fit_dy_sat_err", "fit_tau", "fit_tau_err", "fit_note"):
        out[key] = got[key]
    done = [
        r
        for r in records
        if r["reading"] == s.reading and r["status"] == "complete" and len(r["series"])
    ]
    for col, per_run in (("grains_moved", grains_moved), ("dy_change", dy_change)):
        v = [per_run(r["series"], float(r["window_from"])) for r in done]
        if v:
            out[col] = _text(float(np.mean(v)))
            out[col + "_stderr"] = _text(
                float(np.std(v, ddof=1) / math.sqrt(len(v))) if len(v) > 1 else math.nan
            )
    return out


def _text(v) -> str:
    if isinstance(v, (float, np.floating)):
        return repr(float(v))  # numpy 2's repr of np.float64 is "np.float64(...)"
    return str(v)


def welch(coeffs, means, errs, ns) -> tuple[float, float, float, float]:
    """A linear combination L = sum c_i m_i of independent seed means m_i (standard
    errors e_i over n_i seeds): (L, its standard error sqrt(sum c_i^2 e_i^2), its
    Welch-Satterthwaite degrees of freedom (sum c_i^2 e_i^2)^2 / sum (c_i e_i)^4 /
    (n_i - 1), and the two-sided p of L / se under Student's t with them). A difference
    of two means is Welch's t-test. Where a term has fewer than two seeds (one run: no
    spread over seeds to count) the degrees of freedom and p are NaN."""
    from scipy.stats import t as student

    c, m, e, n = (np.asarray(v, dtype=float) for v in (coeffs, means, errs, ns))
    keep = c != 0
    c, m, e, n = c[keep], m[keep], e[keep], n[keep]
    value = float(np.dot(c, m))
    var = float(np.sum((c * e) ** 2))
    se = math.sqrt(var)
    if len(c) == 0 or np.any(n < 2) or not (math.isfinite(var) and var > 0):
        return value, se, math.nan, math.nan
    dof = var**2 / float(np.sum((c * e) ** 4 / (n - 1)))
    return value, se, dof, float(2.0 * student.sf(abs(value) / se, dof))


ALPHA = 0.05  # the tests' threshold: two-sided p below it resolves a difference


def _num(r: dict, key: str) -> float:
    v = r.get(key, "")
    return float(v) if v not in ("", None) else math.nan


def _ang(r: dict, key: str) -> float:
    """A row's tilt angle ``key`` (degrees; blank: 0, untilted)."""
    return float(r.get(key) or 0.0)


def tilt_tests(rows: list[dict], key: str = "drive_tilt") -> list[dict]:
    """Each angle ``key`` (drive_tilt or gravity_tilt, the other at 0) of the mechanisms
    campaign against the plumb control of the same sweep (the row of that sweep with
    both angles 0): the difference of their late Delta y (left minus right), its
    standard error and Welch's t-test over the seeds (``welch``). In order of angle."""
    other = "gravity_tilt" if key == "drive_tilt" else "drive_tilt"
    done = [r for r in rows if r.get("part") == "c" and r["runs"] not in ("", "0")]
    controls = {
        r["sweep"]: r
        for r in done
        if _ang(r, "drive_tilt") == 0.0 and _ang(r, "gravity_tilt") == 0.0
    }
    out = []
    for r in done:
        angle = _ang(r, key)
        c = controls.get(r["sweep"])
        if c is None or not angle or _ang(r, other) != 0.0:
            continue
        diff, se, dof, p = welch(
            [1.0, -1.0],
            [_num(r, "dy_late_mean"), _num(c, "dy_late_mean")],
            [_num(r, "dy_late_stderr"), _num(c, "dy_late_stderr")],
            [int(r["runs"]), int(c["runs"])],
        )
        out.append(
            {"setting": r["setting"], "angle": angle, "control": c["setting"], "diff": diff}
            | {"stderr": se, "dof": dof, "p": p, "runs": int(r["runs"])}
        )
    return sorted(out, key=lambda t: t["angle"])


def smallest_resolved_tilt(rows: list[dict], key: str = "drive_tilt") -> float | None:
    """The smallest angle ``key`` whose late Delta y differs from the plumb control of
    its own sweep by Welch's t-test at two-sided p < ALPHA (``tilt_tests``: the seeds'
    degrees of freedom counted): the verticality an experiment on this tube needs. None
    when no angle run resolves one."""
    got = [t["angle"] for t in tilt_tests(rows, key) if t["p"] < ALPHA]
    return min(got) if got else None


def _plumb_columns(rows: list[dict]) -> None:
    """The mechanisms rows' plumb_* columns: each tilt against its sweep's plumb control."""
    by_name = {r["setting"]: r for r in rows}
    for key in ("drive_tilt", "gravity_tilt"):
        for t in tilt_tests(rows, key):
            by_name[t["setting"]].update(
                plumb_diff=_text(t["diff"]),
                plumb_diff_stderr=_text(t["stderr"]),
                plumb_dof=_text(t["dof"]),
                plumb_p=_text(t["p"]),
            )


MIN_SEEDS = 3  # the campaigns' seeds per setting (issue 26: at least 3)
FAR_SEEDS = 6  # a point beyond 3 s.e. of its control gets 3 more seeds: 6 in all
_BASE = {3: 11.0, 4: 1.27, 5: 0.9}  # the control: the paper's fig. 2a point


def _figure_tests(fig: int, got: dict) -> tuple[list[tuple[str, dict]], int]:
    """The tests of a figure as linear combinations {point: coefficient} of its points'
    late |Delta y|, each with its label, and the sign the paper's trend gives them."""
    if fig == 3 and {5.5, 11.0, 16.67} <= set(got):
        return [
            ("|dy|(d_t=11) - |dy|(d_t=5.5)", {11.0: 1.0, 5.5: -1.0}),
            ("|dy|(d_t=11) - |dy|(d_t=16.67)", {11.0: 1.0, 16.67: -1.0}),
        ], 1
    if fig == 4 and len(got) >= 3:
        x = np.array(sorted(got))
        w = 1.0 / np.maximum([float(got[k]["abs_dy_late_stderr"]) for k in x], 1e-12) ** 2
        dx = x - np.sum(w * x) / np.sum(w)
        c = w * dx / np.sum(w * dx**2)  # the weighted least-squares slope, linear in y
        return [("weighted slope of |dy| against density (d per rho_0)", dict(zip(x, c)))], -1
    lo, hi = [k for k in got if k <= 0.25], [k for k in got if k >= 0.5]
    if fig == 5 and lo and hi:
        c = {k: 1.0 / len(hi) for k in hi} | {k: -1.0 / len(lo) for k in lo}
        return [("mean |dy|(e_w >= 0.5) - mean |dy|(e_w <= 0.25)", c)], 1
    return [], 1


def _pending(got: dict, used: list[float], base: float) -> str:
    """Why a figure's verdict does not count yet: points with fewer than MIN_SEEDS seeds,
    and points more than 3 standard errors (of the difference) from the control with
    fewer than FAR_SEEDS (they get 3 more seeds first); "" when it counts."""

    def pt(k):
        r = got[k]
        return float(r["abs_dy_late_mean"]), float(r["abs_dy_late_stderr"]), int(r["runs"])

    few = {k: MIN_SEEDS - pt(k)[2] for k in used if pt(k)[2] < MIN_SEEDS}
    far = []
    if base in got:
        m0, e0, _ = pt(base)
        for k in used:
            m, e, n = pt(k)
            if k != base and abs(m - m0) > 3.0 * math.hypot(e, e0) and n < FAR_SEEDS:
                far.append(k)
    said = []
    for need in sorted(set(few.values())):
        at = ", ".join(f"{k:g}" for k in sorted(few) if few[k] == need)
        said.append(f"needs {need} more seed(s) at {at} (fewer than {MIN_SEEDS})")
    if far:
        at = ", ".join(f"{k:g}" for k in sorted(far))
        said.append(f"needs 3 more seeds at {at} (more than 3 s.e. from the control)")
    return ("pending: " + "; ".join(said)) if said else ""


def _height(base_row: dict | None) -> dict:
    """The paper's own height beside ours at the base point (fig. 2a's): the paper's
    Delta y_sat, its curve over our late window, our late |Delta y|, and whether ours is
    of the paper's size: "not reproduced" where even 3 standard errors above it is below
    half the paper's value (or 3 below is above twice it), else "of the paper's size"."""
    out = {"paper_dy_sat": PAPER_DY_SAT, "paper_value": math.nan, "ours_at_base": math.nan}
    out.update(ours_at_base_stderr=math.nan, ours_at_base_runs=0, height_verdict="base not run")
    if base_row is None:
        return out
    paper = float(base_row["paper_value"])
    m, e = float(base_row["abs_dy_late_mean"]), float(base_row["abs_dy_late_stderr"])
    e3 = 3.0 * (e if math.isfinite(e) else 0.0)
    out.update(paper_value=paper, ours_at_base=m, ours_at_base_stderr=e)
    out["ours_at_base_runs"] = int(base_row["runs"])
    said = (
        f"{m:.3g} ± {e:.2g} d against the paper's {paper:.3g} d at the same time "
        f"(its Delta y_sat {PAPER_DY_SAT:g} d)"
    )
    if m + e3 < 0.5 * paper:
        times = f" ({paper / m:.3g} times smaller)" if m > 0 else ""
        out["height_verdict"] = f"not reproduced: {said}{times}"
    elif m - e3 > 2.0 * paper:
        out["height_verdict"] = f"not reproduced: {said} (larger)"
    else:
        out["height_verdict"] = f"of the paper's size: {said}"
    return out


def figure_verdicts(rows: list[dict]) -> list[dict]:
    """Per figure of the ``figures`` campaign: is the paper's trend there? Each test is
    a linear combination of its points' late |Delta y| (mean over the seeds +- the
    standard error over them), judged by Welch's t-test with each point's seeds'
    degrees of freedom (``welch``) at two-sided p < ALPHA, in the paper's direction:

    * fig. 3: a peak: |Delta y| at d_t = 11 against d_t = 5.5 and against 16.67 (both
      differences; present when both are);
    * fig. 4: a fall: the weighted least-squares slope of |Delta y| against density;
    * fig. 5: frustration at small e_w: the mean over e_w >= 0.5 against the mean over
      e_w <= 0.25.

    The verdict is "pending" while a tested point has fewer than MIN_SEEDS seeds, or is
    more than 3 standard errors from the control (the base point, fig. 2a's) with fewer
    than FAR_SEEDS: such a point gets 3 more seeds before its verdict counts. Every row
    also gives the height: the paper's Delta y_sat and its curve over our late window
    against our late |Delta y| at the base point (``_height``); a trend present with a
    height not reproduced says both, never agreement."""
    by_fig: dict[int, list[dict]] = {}
    for r in rows:
        if r["runs"] not in ("", "0"):
            by_fig.setdefault(int(r["figure"]), []).append(r)
    out = []
    for fig in (3, 4, 5):
        got = {float(r["value"]): r for r in by_fig.get(fig, [])}
        height = _height(got.get(_BASE[fig]))
        tests, sign = _figure_tests(fig, got)
        row = {"figure": fig, "paper_says": _FIG_SAYS[fig], "test": "; ".join(t for t, _ in tests)}
        used = sorted({k for _, c in tests for k in c})
        results = []
        for _, coeffs in tests:
            pts = [got[x] for x in coeffs]
            results.append(
                welch(
                    list(coeffs.values()),
                    [float(r["abs_dy_late_mean"]) for r in pts],
                    [float(r["abs_dy_late_stderr"]) for r in pts],
                    [int(r["runs"]) for r in pts],
                )
            )
        for k, suffix in enumerate(("", "_2")):
            v = results[k] if k < len(results) else (math.nan,) * 4
            row.update({f"value{suffix}": v[0], f"stderr{suffix}": v[1]})
            row.update({f"dof{suffix}": v[2], f"p{suffix}": v[3]})
        row["points"] = " ".join(f"{x:g}" for x in used)
        row["seeds"] = " ".join(f"{x:g}:{got[x]['runs']}" for x in used)
        row["pending"] = _pending(got, used, _BASE[fig]) if tests else ""
        row["trend"] = _trend(results, sign, row["pending"]) if tests else "not enough points run"
        row.update(height)
        row["verdict"] = f"trend {row['trend']}; height {row['height_verdict']}"
        if row["trend"].startswith(("pending", "not enough")):
            row["verdict"] = f"{row['trend']}; height {row['height_verdict']}"
        out.append(row)
    return out


VERDICT_COLUMNS = (
    "figure",
    "paper_says",
    "test",
    "value",
    "stderr",
    "dof",
    "p",
    "value_2",
    "stderr_2",
    "dof_2",
    "p_2",
    "points",
    "seeds",
    "pending",
    "trend",
    "paper_dy_sat",
    "paper_value",
    "ours_at_base",
    "ours_at_base_stderr",
    "ours_at_base_runs",
    "height_verdict",
    "verdict",
)


def _trend(results: list[tuple], sign: int, pending: str) -> str:
    """present (every test beyond p < ALPHA in the paper's direction), reversed (one
    beyond it against), absent within the errors, or the pending statement."""
    if pending:
        return pending
    ps = ", ".join(f"p = {p:.2g}" for _, _, _, p in results)
    if all(p < ALPHA and sign * v > 0 for v, _, _, p in results):
        return f"present (Welch {ps})"
    if any(p < ALPHA and sign * v < 0 for v, _, _, p in results):
        return f"reversed (Welch {ps})"
    return f"absent within the errors (Welch {ps})"


def _weighted_fit(f, x, y, e, p0, bounds=(-np.inf, np.inf)):
    """scipy's curve_fit of f weighted by the standard errors e (absolute_sigma: the
    errors are the points' own): (params, their errors, covariance, chi^2, dof). Where
    chi^2 / dof > 1 the points scatter more than their errors say, and the covariance is
    scaled by chi^2 / dof (the Birge ratio squared: ``error_scale`` of the tables)."""
    from scipy.optimize import curve_fit

    x, y, e = (np.asarray(v, dtype=float) for v in (x, y, e))
    popt, pcov = curve_fit(f, x, y, p0=p0, sigma=e, absolute_sigma=True, bounds=bounds)
    chi2 = float(np.sum(((y - f(x, *popt)) / e) ** 2))
    dof = len(x) - len(popt)
    if dof > 0 and chi2 > dof:
        pcov = pcov * (chi2 / dof)
    return popt, np.sqrt(np.diag(pcov)), pcov, chi2, dof


def _error_scale(chi2: float, dof: int) -> float:
    return math.sqrt(chi2 / dof) if dof > 0 and chi2 > dof else 1.0


def _propagate(g, popt, pcov) -> tuple[float, float]:
    """g(params) and its standard error from the fit's covariance (a numerical
    gradient, central differences)."""
    v = g(popt)
    grad = []
    for k in range(len(popt)):
        h = 1e-6 * max(abs(popt[k]), 1e-6)
        up, dn = popt.copy(), popt.copy()
        up[k] += h
        dn[k] -= h
        grad.append((g(up) - g(dn)) / (2 * h))
    grad = np.asarray(grad)
    return float(v), float(math.sqrt(max(grad @ pcov @ grad, 0.0))) if math.isfinite(
        v
    ) else math.nan


ARMS_LAW_COLUMNS = (
    "observable",
    "unit",
    "form",
    "c",
    "c_err",
    "p",
    "p_err",
    "chi2",
    "dof",
    "error_scale",
    "points",
    "note",
)


def arms_law(rows: list[dict]) -> list[dict]:
    """Part a of the arms campaign: the change of Delta y from the leveled start towards
    the wider arm (``dy_change``: what the shaking did), the late Delta y itself (the
    start's offset included) and the grains moved into the wider arm, against the asymmetry a = d_right - d_left (d), fitted by curve_fit
    weighted by the seed means' standard errors, in two forms: y = c a (through the
    origin: a = 0 is the symmetric tube, whose mirror symmetry makes y vanish on
    average; all points) and y = c a^p (the points at a > 0; needs 3). A point without
    a finite error (one seed of grains moved) is left out, and the note says so."""
    part = [r for r in rows if r.get("part") == "a" and r["runs"] not in ("", "0")]
    out = []
    for obs, col, unit in (
        ("dy_change, towards the wider arm", "dy_change", "d"),
        ("dy_late, towards the wider arm", "dy_late_mean", "d"),
        ("grains_moved, into the wider arm", "grains_moved", "grains"),
    ):
        pts = [
            (_num(r, "asymmetry"), _num(r, col), _num(r, col.replace("_mean", "") + "_stderr"))
            for r in part
        ]
        pts = [(a, y, e) for a, y, e in sorted(pts) if math.isfinite(y)]
        good = [(a, y, e) for a, y, e in pts if math.isfinite(e) and e > 0]
        left = len(pts) - len(good)
        said = f"{left} point(s) without a finite error left out" if left else ""
        listed = " ".join(f"{a:g}:{y:.3g}±{e:.2g}" for a, y, e in good)
        for form in ("y = c a", "y = c a^p"):
            use = good if form == "y = c a" else [t for t in good if t[0] > 0]
            row = dict.fromkeys(ARMS_LAW_COLUMNS, math.nan)
            row.update(observable=obs, unit=unit, form=form, points=listed, note=said)
            need = 1 if form == "y = c a" else 3
            if sum(a > 0 for a, _, _ in use) < need:
                row["note"] = "; ".join(
                    filter(None, [said, f"needs {need} asymmetry(ies) > 0 with an error"])
                )
                out.append(row)
                continue
            a, y, e = (np.array(v) for v in zip(*use))
            if form == "y = c a":
                popt, perr, _, chi2, dof = _weighted_fit(lambda x, c: c * x, a, y, e, [1.0])
                row.update(c=popt[0], c_err=perr[0])
            else:
                c0 = float(np.sum(y * a / e**2) / np.sum(a**2 / e**2))
                popt, perr, _, chi2, dof = _weighted_fit(
                    lambda x, c, p: c * x**p, a, y, e, [c0, 1.0], ([-np.inf, 0.01], [np.inf, 10.0])
                )
                row.update(c=popt[0], c_err=perr[0], p=popt[1], p_err=perr[1])
            row.update(chi2=chi2, dof=dof, error_scale=_error_scale(chi2, dof))
            out.append(row)
    return out


TILT_LAW_COLUMNS = (
    "tilt",
    "form",
    "primary",
    "a",
    "a_err",
    "b",
    "b_err",
    "p",
    "p_err",
    "dy_max",
    "chi2",
    "dof",
    "error_scale",
    "points",
    "note",
    "angle_11d",
    "angle_11d_err",
    "angle_11d_note",
    "tau_at_11d",
    "tau_at_11d_err",
    "tau_note",
    "paper_dy_sat",
    "paper_tau_1",
)


def _tilt_points(rows: list[dict], key: str) -> list[tuple]:
    """(angle, Delta y_sat towards the tilt's side, its error, source, fit_tau,
    fit_tau_err) of the angles ``key`` of the sweep that holds the plumb control, the
    control at angle 0 among them: the fitted Delta y_sat where the growth fit converged,
    else the late Delta y (both signed right minus left, the side the tilt points to)."""
    tests = tilt_tests(rows, key)
    if not tests:
        return []
    names = {t["setting"] for t in tests} | {tests[0]["control"]}
    out = []
    for r in rows:
        if r["setting"] not in names:
            continue
        angle = _ang(r, key)
        sat, err = _num(r, "fit_dy_sat"), _num(r, "fit_dy_sat_err")
        if math.isfinite(sat) and math.isfinite(err):
            # the fit's error is that of the seed-mean curve's plateau, blind to the
            # seeds' spread: the larger of it and the late mean's standard error
            y, e, src = -sat, max(err, _num(r, "dy_late_stderr")), "fit"
        else:
            y, e, src = -_num(r, "dy_late_mean"), _num(r, "dy_late_stderr"), "late"
        out.append((angle, y, e, src, _num(r, "fit_tau"), _num(r, "fit_tau_err")))
    return sorted(out)


def _saturating(x, a, b):
    return a * x / (1.0 + b * x)


def _tilt_fit(form: str, pts: list[tuple]):
    """The fit of one form to the tilt's points: (params dict, popt, pcov, chi2, dof, the
    angle at which the fitted curve reaches PAPER_DY_SAT as a function of the params)."""
    th = np.array([p[0] for p in pts])
    y, e = np.array([p[1] for p in pts]), np.array([p[2] for p in pts])
    if form.startswith("saturating"):
        x = np.sin(np.radians(th))
        top = max(th)
        p0 = [
            float(y[th == top][0] / math.sin(math.radians(top))) * 2.0,
            1.0 / math.sin(math.radians(top)),
        ]
        popt, perr, pcov, chi2, dof = _weighted_fit(
            _saturating, x, y, e, p0, ([-np.inf, 0.0], np.inf)
        )

        def reach(q):
            x = (
                PAPER_DY_SAT / (q[0] - PAPER_DY_SAT * q[1])
                if q[0] > PAPER_DY_SAT * q[1]
                else math.nan
            )
            return math.degrees(math.asin(x)) if 0 < x <= 1 else math.nan

        dy_max = popt[0] / popt[1] if popt[1] > 0 else math.inf
        params = {"a": popt[0], "a_err": perr[0], "b": popt[1], "b_err": perr[1], "dy_max": dy_max}
    else:
        keep = th > 0
        th, y, e = th[keep], y[keep], e[keep]
        popt, perr, pcov, chi2, dof = _weighted_fit(
            lambda t, a, p: a * t**p,
            th,
            y,
            e,
            [float(np.median(y / th)), 1.0],
            ([-np.inf, 0.01], [np.inf, 10.0]),
        )

        def reach(q):
            return (PAPER_DY_SAT / q[0]) ** (1.0 / q[1]) if q[0] > 0 else math.nan

        params = {
            "a": popt[0],
            "a_err": perr[0],
            "p": popt[1],
            "p_err": perr[1],
            "dy_max": math.inf,
        }
    return params, popt, pcov, chi2, dof, reach


def _tau_at(pts: list[tuple], angle: float) -> tuple[float, float, str]:
    """The growth fit's tau_1 at ``angle``: interpolated linearly between the nearest
    angles run on either side whose fit converged (their errors likewise)."""
    fits = [(a, t, te) for a, _, _, src, t, te in pts if src == "fit" and math.isfinite(t)]
    lo = [f for f in fits if f[0] <= angle]
    hi = [f for f in fits if f[0] >= angle]
    if not lo or not hi:
        return math.nan, math.nan, "no converged growth fit on both sides of that angle"
    (a0, t0, e0), (a1, t1, e1) = max(lo), min(hi)
    w = 0.0 if a1 == a0 else (angle - a0) / (a1 - a0)
    tau, err = (1 - w) * t0 + w * t1, (1 - w) * e0 + w * e1
    said = (
        f"interpolated between {a0:g} and {a1:g} degrees ({t0:.0f} ± {e0:.0f} and "
        f"{t1:.0f} ± {e1:.0f} t0): {PAPER_TAU_1 / tau:.2g} times shorter than the paper's "
        f"tau_1 ~ {PAPER_TAU_1:.0e} t0"
    )
    return tau, err, said


def tilt_law(rows: list[dict]) -> list[dict]:
    """The tilt's law (issue 27, part 3): Delta y_sat against the angle theta, for the
    drive tilted and for gravity tilted (the tube off plumb), from the mechanisms
    campaign's rows (``_tilt_points``: the fitted Delta y_sat, or the late Delta y where
    the fit did not converge; the plumb control at theta = 0), fitted by curve_fit
    weighted by their errors in two forms:

    * primary, saturating: Delta y_sat = a x / (1 + b x), x = sin(theta), b >= 0. A tilt
      adds a horizontal component (Gamma sin(alpha) of the drive, sin(beta) of gravity),
      and a mirror-symmetric tube's response to a small symmetry-breaking field is odd
      and linear in it (slope a); the height difference a finite bed can hold is bounded
      (a / b, at b > 0; b = 0: no saturation resolved);
    * the alternative, a power law a theta^p (theta in degrees, theta > 0): no linear
      response at small angles, for comparison (its chi^2 beside the primary's).

    Each point's error is its own (the fitted Delta y_sat's, at least the late mean's
    standard error over the seeds); where chi^2 / dof > 1 the parameters' errors are
    scaled by sqrt(chi^2 / dof) (``error_scale``). Each row gives the angle at which the fitted curve reaches the paper's Delta y_sat
    = 11 d with its error, where that lies within the angles run; beyond them it is NaN
    and the note gives the fit's extrapolation as such; and tau_1 there (``_tau_at``)
    beside the paper's tau_1 ~ 1e4 t0."""
    out = []
    for key in ("drive_tilt", "gravity_tilt"):
        pts = _tilt_points(rows, key)
        for form in ("saturating: a x / (1 + b x), x = sin(theta)", "power: a theta^p"):
            row = dict.fromkeys(TILT_LAW_COLUMNS, math.nan)
            row.update(tilt=key.replace("_tilt", ""), form=form, primary=form.startswith("sat"))
            row.update(paper_dy_sat=PAPER_DY_SAT, paper_tau_1=PAPER_TAU_1, angle_11d_note="")
            row["note"] = ""
            row["tau_note"] = ""
            row["points"] = " ".join(f"{a:g}:{y:.3g}±{e:.2g}({s})" for a, y, e, s, _, _ in pts)
            if sum(p[0] > 0 for p in pts) < 2:
                row["angle_11d_note"] = "fewer than 2 angles run: no fit"
                out.append(row)
                continue
            params, popt, pcov, chi2, dof, reach = _tilt_fit(form, pts)
            row.update(params, chi2=chi2, dof=dof, error_scale=_error_scale(chi2, dof))
            row["note"] = ""
            if form.startswith("sat") and params["b"] <= 1e-9 * max(abs(params["a"]), 1.0):
                row["note"] = "b at its bound 0: no saturation resolved within the angles run"
                row["dy_max"] = math.inf
            angle, err = _propagate(reach, popt, pcov)
            top = max(p[0] for p in pts)
            if not math.isfinite(angle):
                row["angle_11d_note"] = f"never: the fit saturates at {params['dy_max']:.3g} d"
            elif angle > top:
                row["angle_11d_note"] = (
                    f"beyond the angles run (up to {top:g} degrees; the fit's extrapolation "
                    f"gives {angle:.3g} ± {err:.2g} degrees, not a measurement)"
                )
            else:
                row.update(angle_11d=angle, angle_11d_err=err)
                row["angle_11d_note"] = f"within the angles run (up to {top:g} degrees)"
                tau, tau_err, said = _tau_at(pts, angle)
                row.update(tau_at_11d=tau, tau_at_11d_err=tau_err, tau_note=said)
            out.append(row)
    return out


def _write_table(path: str, columns, rows: list[dict]) -> None:
    from ..io import files

    with files.replacing(path) as fh:
        w = csv.DictWriter(fh, fieldnames=list(columns))
        w.writeheader()
        w.writerows({k: _text(v) for k, v in r.items()} for r in rows)


def write_campaign(name: str, directory: str) -> dict[str, str]:
    """Write ``<name>_summary.csv`` (and for figures ``figures_verdicts.csv``, for arms
    ``arms_law.csv``, for mechanisms ``tilt_law.csv``) and ``<name>_figure.png`` into
    ``directory`` from its sweeps' results."""
    from ..io import files

    rows = campaign_rows(name, directory)
    paths = {"summary": os.path.join(directory, f"{name}_summary.csv")}
    with files.replacing(paths["summary"]) as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS[name])
        w.writeheader()
        w.writerows(rows)
    if name == "figures":
        paths["verdicts"] = os.path.join(directory, "figures_verdicts.csv")
        _write_table(paths["verdicts"], VERDICT_COLUMNS, figure_verdicts(rows))
    elif name == "arms":
        paths["law"] = os.path.join(directory, "arms_law.csv")
        _write_table(paths["law"], ARMS_LAW_COLUMNS, arms_law(rows))
    elif name == "mechanisms":
        paths["tilt_law"] = os.path.join(directory, "tilt_law.csv")
        _write_table(paths["tilt_law"], TILT_LAW_COLUMNS, tilt_law(rows))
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
    draw = {"air": _plot_air, "figures": _plot_figures, "arms": _plot_arms}.get(
        name, _plot_mechanisms
    )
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
    c = [r for r in done if r["part"] == "c" and r["setting"] != "utube_vertical"]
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


def _plot_arms(plt, done):
    """a) the change of Delta y from the start towards the wider arm (and the late value,
    the start's offset included) against d_right - d_left, with the change's fit through
    the origin; b), c) each ingredient's and the long run's change and late Delta y."""
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 4.5))
    pa = sorted((r for r in done if r["part"] == "a"), key=lambda r: float(r["asymmetry"]))
    if pa:
        x = np.array([float(r["asymmetry"]) for r in pa])
        for col, err, shift, label in (
            ("dy_change", "dy_change_stderr", 0.0, "change of Delta y from the start"),
            ("dy_late_mean", "dy_late_stderr", 0.08, "late Delta y (start's offset included)"),
        ):
            a1.errorbar(
                x + shift,
                [_num(r, col) for r in pa],
                yerr=[_num(r, err) for r in pa],
                fmt="o" if shift == 0.0 else "s",
                mfc=None if shift == 0.0 else "none",
                capsize=3,
                label=label + " (towards the wider arm)",
            )
        law = [w for w in arms_law(done) if w["form"] == "y = c a" and w["unit"] == "d"]
        if law and math.isfinite(law[0]["c"]):
            xs = np.linspace(0, max(x) or 1.0, 50)
            a1.plot(
                xs,
                law[0]["c"] * xs,
                "-",
                color="0.4",
                label=f"change: fit c a, c = {law[0]['c']:.3g}",
            )
    a1.axhline(0, color="k", lw=0.5)
    a1.set_xlabel("d_right - d_left / d")
    a1.set_ylabel("d")
    a1.legend(fontsize=7)
    a1.set_title("a) the law in the asymmetry", fontsize=9)
    bc = [r for r in done if r["part"] in ("b", "c")]
    y = np.arange(len(bc))[::-1]
    a2.errorbar(
        [_num(r, "dy_change") for r in bc],
        y,
        xerr=[_num(r, "dy_change_stderr") for r in bc],
        fmt="o",
        capsize=3,
        label="change from the start",
    )
    a2.errorbar(
        [_num(r, "dy_late_mean") for r in bc],
        y - 0.15,
        xerr=[_num(r, "dy_late_stderr") for r in bc],
        fmt="s",
        mfc="none",
        capsize=3,
        label="late Delta y",
    )
    a2.legend(fontsize=7)
    a2.set_yticks(y)
    a2.set_yticklabels([f"{r['part']}) {r['setting']}" for r in bc], fontsize=8)
    a2.axvline(0, color="k", lw=0.5)
    a2.set_xlabel("Delta y towards the wider arm / d (arms 8.5 d and 13.5 d)")
    a2.set_title("b) the ingredients, c) 12000 t0", fontsize=9)
    return fig
