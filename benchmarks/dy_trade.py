"""The speed/accuracy trade on the accumulation observable: late Delta y and |Delta y|
of a setting at dt = t_col/25, t_col/50 and t_col/100 (the sweeps
docs/campaign/dt_trade_*.toml, 3 seeds each), each against the finest, as a markdown
table for docs/performance.md; and the trade on the effects themselves: the settings
of docs/campaign/dt_trade_effects.toml at t_col/50 against the same readings' campaign
runs at t_col/25 (arms_utube, mechanisms_tilt and air_tall summaries), a second table.

    python benchmarks/dy_trade.py [docs/campaign]

A coarser dt "holds" when both its late Delta y and its late |Delta y| lie within 2
combined standard errors (over seeds) of the finest's: t_col/100's, or where a sweep's
t_col/100 runs have not finished, the finest that has (the table says which), and a
reading not yet run is a row saying so.
"""

from __future__ import annotations

import csv
import math
import os
import sys

SWEEPS = (
    ("dt_trade_ohtsuki", "ohtsuki1998 (mechanisms a), 4000 t0"),
    ("dt_trade_dt5", "fig. 3 at d_t = 5.5 (figures d), 6000 t0"),
)
READINGS = (("dt25", "t_col/25"), ("dt50", "t_col/50"), ("dt100", "t_col/100"))
# The effects (issue 26 item 4, issue 27 item 4): reading, its campaign's sweep (t_col/25),
# label. Their t_col/50 runs are the readings of the same name in dt_trade_effects.
EFFECTS = (
    ("arms_8p5_13p5", "arms_utube", "arms of 8.5 and 13.5 d (arms a)"),
    ("drive_tilt_3", "mechanisms_tilt", "drive tilted 3 degrees (tilt)"),
    ("air_200um_1atm_w025", "air_tall", "200 um, 1 atm, w = 0.25 / t0, 400 d tube (air a)"),
)


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def table(directory: str) -> tuple[str, dict]:
    lines = [
        "| setting | dt | runs | late Delta y / d | late abs(Delta y) / d | "
        "Delta y - finest | abs(Delta y) - finest | particle-steps per run | holds |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    verdicts = {}
    for stem, label in SWEEPS:
        path = os.path.join(directory, f"{stem}_summary.csv")
        if not os.path.exists(path):
            lines.append(f"| {label} | (not run yet) | | | | | | | |")
            continue
        summary = {r["reading"]: r for r in _rows(path)}
        ran = [k for k, _ in READINGS if k in summary and summary[k]["runs"] != "0"]
        finest = ran[-1] if ran else None
        fine = summary.get(finest)
        for reading, dt in READINGS:
            r = summary.get(reading)
            if r is None or r["runs"] == "0":
                lines.append(f"| {label} | {dt} | (not finished) | | | | | | |")
                continue
            m, e = float(r["dy_late_mean"]), float(r["dy_late_stderr"])
            am, ae = float(r["dy_late_abs_mean"]), float(r["dy_late_abs_stderr"])
            cost = float(r["particle_steps_per_run"])
            if fine is not None and reading != finest:
                d, de, ad, ade, holds = _compare(r, fine)
                verdicts[(stem, reading)] = holds
                diff = f"{d:+.2f} ± {de:.2f}" + ("" if finest == "dt100" else f" (vs {finest})")
                adiff = f"{ad:+.2f} ± {ade:.2f}"
                ok = "yes" if holds else f"no ({abs(d) / de:.1f}, {abs(ad) / ade:.1f} s.e.)"
            else:
                diff = adiff = "reference"
                ok = ""
            lines.append(
                f"| {label} | {dt} | {r['runs']} | {m:+.2f} ± {e:.2f} | {am:.2f} ± {ae:.2f} | "
                f"{diff} | {adiff} | {cost:.3g} | {ok} |"
            )
    return "\n".join(lines), verdicts


def onset_times(directory: str, stem: str, reading: str, level: float = 10.0) -> dict:
    """Per seed, the first sampled time at which a run's |Delta y| reaches ``level`` (d),
    from ``<stem>_series.h5``; None for a run that never does."""
    import h5py
    import numpy as np

    out = {}
    path = os.path.join(directory, f"{stem}_series.h5")
    if not os.path.exists(path):
        return out
    with h5py.File(path, "r") as h:
        for g in h["runs"].values():
            if str(g.attrs.get("reading")) != reading:
                continue
            t, dy = g["t"][:], np.abs(g["dy"][:])
            hit = np.flatnonzero(dy >= level)
            out[int(g.attrs["seed"])] = float(t[hit[0]]) if hit.size else None
    return dict(sorted(out.items()))


def _compare(coarse: dict, fine: dict) -> tuple[float, float, float, float, bool]:
    """Delta y and |Delta y| of coarse less fine, each with its combined error, and
    whether both lie within 2 combined standard errors."""
    d = float(coarse["dy_late_mean"]) - float(fine["dy_late_mean"])
    de = math.hypot(float(coarse["dy_late_stderr"]), float(fine["dy_late_stderr"]))
    ad = float(coarse["dy_late_abs_mean"]) - float(fine["dy_late_abs_mean"])
    ade = math.hypot(float(coarse["dy_late_abs_stderr"]), float(fine["dy_late_abs_stderr"]))
    return d, de, ad, ade, abs(d) <= 2 * de and abs(ad) <= 2 * ade


def _runs(r: dict) -> str:
    failed = r.get("failed", "0") or "0"
    return r["runs"] + (f" ({failed} failed)" if failed != "0" else "")


def effects_table(directory: str) -> tuple[str, dict]:
    """t_col/25 (the campaigns) against t_col/50 (dt_trade_effects), per effect."""
    lines = [
        "| setting | dt | runs | late Delta y (left - right) / d | late abs(Delta y) / d | "
        "Delta y - t_col/50 | abs(Delta y) - t_col/50 | holds |",
        "|---|---|---|---|---|---|---|---|",
    ]
    path = os.path.join(directory, "dt_trade_effects_summary.csv")
    fine_rows = {r["reading"]: r for r in _rows(path)} if os.path.exists(path) else {}
    verdicts = {}
    for reading, stem, label in EFFECTS:
        cpath = os.path.join(directory, f"{stem}_summary.csv")
        coarse = (
            {r["reading"]: r for r in _rows(cpath)}.get(reading) if os.path.exists(cpath) else None
        )
        fine = fine_rows.get(reading)
        if fine is not None and fine["runs"] == "0":
            fine = None
        for r, dt in ((coarse, "t_col/25"), (fine, "t_col/50")):
            if r is None:
                lines.append(f"| {label} | {dt} | (not run yet) | | | | | |")
                continue
            m, e = float(r["dy_late_mean"]), float(r["dy_late_stderr"])
            am, ae = float(r["dy_late_abs_mean"]), float(r["dy_late_abs_stderr"])
            diff = adiff = ok = ""
            if r is coarse and fine is not None:
                d, de, ad, ade, holds = _compare(coarse, fine)
                diff, adiff = f"{d:+.2f} ± {de:.2f}", f"{ad:+.2f} ± {ade:.2f}"
                verdicts[reading] = holds
                ok = "yes" if holds else "no"
            elif r is fine:
                diff = adiff = "reference"
            lines.append(
                f"| {label} | {dt} | {_runs(r)} | {m:+.2f} ± {e:.2f} | {am:.2f} ± {ae:.2f} | "
                f"{diff} | {adiff} | {ok} |"
            )
    return "\n".join(lines), verdicts


if __name__ == "__main__":
    where = sys.argv[1] if len(sys.argv) > 1 else os.path.join("docs", "campaign")
    text, verdicts = table(where)
    print(text)
    coarse = {s: v for (s, r), v in verdicts.items() if r == "dt25"}
    print()
    for stem, label in SWEEPS:
        said = ("holds" if coarse[stem] else "does not hold") if stem in coarse else "not run yet"
        print(f"{label}: t_col/25 {said}")
    text, verdicts = effects_table(where)
    print()
    print(text)
    print()
    for reading, _, label in EFFECTS:
        said = (
            ("holds" if verdicts[reading] else "does not hold")
            if reading in verdicts
            else "not compared yet"
        )
        print(f"{label}: t_col/25 {said}")
    # The air effect's onset: when each run's |Delta y| first reaches 10 d, at both dt.
    print()
    for stem, dt in (("air_tall", "t_col/25"), ("dt_trade_effects", "t_col/50")):
        times = onset_times(where, stem, "air_200um_1atm_w025")
        reached = [v for v in times.values() if v is not None]
        spread = ""
        if len(reached) > 1:
            m = sum(reached) / len(reached)
            se = math.sqrt(sum((v - m) ** 2 for v in reached) / (len(reached) - 1) / len(reached))
            spread = f": mean {m:.0f} ± {se:.0f} t0 over the {len(reached)} of {len(times)} that reach it"
        print(f"air_200um_1atm_w025 at {dt}, |Delta y| first >= 10 d at (seed: t0) {times}{spread}")
