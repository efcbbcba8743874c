"""The campaigns' joined tables (utube.paper.campaign, `utube campaign`): each setting's
row comes from its sweep's summary; the paper's curve and the figure verdicts are
computed as documented."""

import csv
import math

import pytest

from utube import cli
from utube.paper import campaign
from utube.sweeps.report import SIDE_COLUMNS, SUMMARY_COLUMNS


def test_paper_curve_is_the_window_mean_of_the_growth():
    """Delta y_sat (1 - exp(-t/tau)) averaged over [a, b]: its closed form against a
    fine trapezoid sum; at t >> tau it is Delta y_sat."""
    a, b = 4500.0, 6000.0
    n = 200001
    h = (b - a) / (n - 1)
    ys = [11.0 * (1 - math.exp(-(a + k * h) / 1e4)) for k in range(n)]
    trapezoid = h * (sum(ys) - 0.5 * (ys[0] + ys[-1])) / (b - a)
    assert campaign.paper_curve(11.0, a, b) == pytest.approx(trapezoid, rel=1e-10)
    assert campaign.paper_curve(11.0, 1e6, 1e6 + 10) == pytest.approx(11.0, rel=1e-12)


def _summary(path, readings):
    cols = list(SUMMARY_COLUMNS) + list(SIDE_COLUMNS)
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        for name, values in readings.items():
            row = dict.fromkeys(cols, "nan")
            row.update(reading=name, changes="(none)", runs="3", duration="6000.0")
            row.update(window_from="4500.0", n_grains="1610", particle_steps_per_run="1")
            row.update(side="", fit_note="")
            row.update(values)
            w.writerow(row)


def _runs(path, readings):
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=["reading", "status", "wall_time"])
        w.writeheader()
        for name in readings:
            for _ in range(3):
                w.writerow({"reading": name, "status": "complete", "wall_time": "100.0"})


def _figure_rows(tmp_path, values, runs="3"):
    for v in values.values():
        v.setdefault("runs", runs)
        v["dy_late_mean"], v["dy_late_stderr"] = v["dy_late_abs_mean"], v["dy_late_abs_stderr"]
    _summary(tmp_path / "figures_screen_summary.csv", values)
    _runs(tmp_path / "figures_screen_runs.csv", values)
    return {r["setting"]: r for r in campaign.campaign_rows("figures", str(tmp_path))}


_PEAK = {
    "base": {"dy_late_abs_mean": "5.0", "dy_late_abs_stderr": "0.5"},
    "d_t_5p5": {"dy_late_abs_mean": "0.5", "dy_late_abs_stderr": "0.3"},
    "d_t_16p67": {"dy_late_abs_mean": "1.0", "dy_late_abs_stderr": "0.4"},
    "density_0p32": {"dy_late_abs_mean": "4.0", "dy_late_abs_stderr": "1.0"},
    "density_3p16": {"dy_late_abs_mean": "5.0", "dy_late_abs_stderr": "1.0"},
}


def test_figure_rows_and_verdicts(tmp_path):
    """A screen with a clear peak at d_t = 11 and no fall with density, 6 seeds a point:
    fig. 3 'present' (both differences, Welch), fig. 4 'absent', fig. 5 'not enough
    points'; the base point's paper value is the paper's curve over the same window;
    unrun settings are rows with runs = 0; the verdicts file has its columns."""
    import copy

    rows = _figure_rows(tmp_path, copy.deepcopy(_PEAK), runs="6")
    paths = campaign.write_campaign("figures", str(tmp_path))
    with open(paths["summary"]) as fh:
        assert {r["setting"] for r in csv.DictReader(fh)} == {
            s.name for s in campaign.CAMPAIGNS["figures"]
        }
    base = rows["fig3_d_t_11"]
    assert base["abs_dy_late_mean"] == "5.0" and base["runs"] == "6"
    assert float(base["paper_value"]) == pytest.approx(campaign.paper_curve(11.0, 4500.0, 6000.0))
    assert float(rows["fig3_d_t_5.5"]["paper_value"]) == 0.0
    assert rows["fig3_d_t_8.5"]["runs"] == "0"  # not run
    assert rows["fig4_density_1.27"]["abs_dy_late_mean"] == "5.0"  # the shared point
    assert base["wall_seconds"] == "300.0"
    verdicts = {v["figure"]: v for v in campaign.figure_verdicts(list(rows.values()))}
    v3 = verdicts[3]
    assert v3["trend"].startswith("present") and v3["verdict"].startswith("trend present")
    assert v3["value"] == pytest.approx(5.0 - 0.5) and v3["value_2"] == pytest.approx(4.0)
    assert v3["stderr"] == pytest.approx(math.hypot(0.5, 0.3))
    assert v3["stderr_2"] == pytest.approx(math.hypot(0.5, 0.4))
    # Welch-Satterthwaite: (e1^2 + e2^2)^2 / (e1^4 / 5 + e2^4 / 5)
    assert v3["dof_2"] == pytest.approx((0.25 + 0.16) ** 2 / ((0.25**2 + 0.16**2) / 5))
    assert v3["p"] < 0.05 and v3["p_2"] < 0.05 and v3["pending"] == ""
    assert v3["height_verdict"].startswith("of the paper's size")  # 5 d against 4.49 d
    assert verdicts[4]["trend"].startswith("absent within the errors")  # rising, not falling
    assert verdicts[5]["verdict"].startswith("not enough points run")
    with open(paths["verdicts"]) as fh:
        assert tuple(next(csv.reader(fh))) == campaign.VERDICT_COLUMNS


def test_a_point_four_errors_from_the_control_with_three_seeds_is_pending(tmp_path):
    """The rule: a point more than 3 s.e. from the control (the base point) gets 3 more
    seeds (6 in all) before its figure's verdict counts; a point under 3 seeds too."""
    import copy

    values = copy.deepcopy(_PEAK)
    values["base"] = {"dy_late_abs_mean": "1.0", "dy_late_abs_stderr": "0.3"}
    values["d_t_5p5"] = {"dy_late_abs_mean": "3.0", "dy_late_abs_stderr": "0.4"}  # 4 s.e.
    values["d_t_16p67"] = {"dy_late_abs_mean": "0.9", "dy_late_abs_stderr": "0.3", "runs": "2"}
    rows = _figure_rows(tmp_path, values, runs="3")
    v3 = campaign.figure_verdicts(list(rows.values()))[0]
    assert v3["trend"].startswith("pending") and v3["verdict"].startswith("pending")
    assert "needs 3 more seeds at 5.5 (more than 3 s.e. from the control)" in v3["pending"]
    assert "needs 1 more seed(s) at 16.67 (fewer than 3)" in v3["pending"]
    assert v3["value"] == pytest.approx(-2.0)  # still reported, with its error
    assert v3["seeds"] == "5.5:3 11:3 16.67:2"


def test_a_25_fold_shortfall_reads_not_reproduced_even_with_the_trend(tmp_path):
    """A trend present with the base point 25 times below the paper's 11 d: the
    verdict says both, the height 'not reproduced', never agreement."""
    values = {
        "base": {"dy_late_abs_mean": "0.44", "dy_late_abs_stderr": "0.02"},
        "e_w_0p05": {"dy_late_abs_mean": "0.05", "dy_late_abs_stderr": "0.01"},
        "e_w_0p25": {"dy_late_abs_mean": "0.07", "dy_late_abs_stderr": "0.01"},
        "e_w_0p5": {"dy_late_abs_mean": "0.4", "dy_late_abs_stderr": "0.02"},
    }
    for v in values.values():
        v["duration"], v["window_from"] = "1.0e6", "999000.0"  # the paper's curve at 11 d
    rows = _figure_rows(tmp_path, values, runs="6")
    v5 = campaign.figure_verdicts(list(rows.values()))[2]
    assert v5["trend"].startswith("present")
    assert v5["value"] == pytest.approx((0.44 + 0.4) / 2 - (0.05 + 0.07) / 2)
    assert v5["paper_value"] == pytest.approx(11.0, rel=1e-9) and v5["paper_dy_sat"] == 11.0
    assert v5["ours_at_base"] == 0.44 and v5["ours_at_base_stderr"] == 0.02
    assert v5["height_verdict"].startswith("not reproduced")
    assert "25 times smaller" in v5["height_verdict"]
    assert "height not reproduced" in v5["verdict"] and "agree" not in v5["verdict"]


def test_welch_is_scipys_unequal_variance_t_test():
    """A difference of two seed means: Welch's t-test as scipy.stats.ttest_ind
    (equal_var=False) computes it from the samples; one seed: no degrees of freedom."""
    import numpy as np
    from scipy.stats import ttest_ind

    a, b = np.array([1.0, 2.5, 1.7]), np.array([3.1, 4.0, 2.2, 5.3, 3.3])
    se = [x.std(ddof=1) / math.sqrt(len(x)) for x in (a, b)]
    d, e, dof, p = campaign.welch([1, -1], [a.mean(), b.mean()], se, [len(a), len(b)])
    ref = ttest_ind(a, b, equal_var=False)
    assert d / e == pytest.approx(ref.statistic) and p == pytest.approx(ref.pvalue)
    assert dof == pytest.approx(ref.df)
    assert math.isnan(campaign.welch([1, -1], [1.0, 2.0], [0.1, 0.1], [1, 3])[3])


def test_mechanism_rows_take_the_wider_side(tmp_path):
    values = {
        "wide_right": {
            "side": "right",
            "side_higher": "5",
            "side_higher_ci_low": "0.36",
            "side_higher_ci_high": "0.996",
            "dy_side_late_mean": "1.5",
            "dy_side_late_stderr": "0.5",
        },
        "equal": {},
    }
    _summary(tmp_path / "mechanisms_ohtsuki_summary.csv", values)
    _runs(tmp_path / "mechanisms_ohtsuki_runs.csv", values)
    rows = {r["setting"]: r for r in campaign.campaign_rows("mechanisms", str(tmp_path))}
    a = rows["ohtsuki_wide_right"]
    assert (a["part"], a["wider_higher"], a["wider_higher_ci_low"]) == ("a", "5", "0.36")
    assert a["dy_side_late_mean"] == "1.5"
    assert rows["ohtsuki_equal"]["part"] == "b" and rows["ohtsuki_equal"]["wider_higher"] == ""
    assert rows["akiyama2001"]["runs"] == "0" and rows["akiyama2001"]["reference"] == "20.0"
    assert rows["drive_tilt_0p5"]["drive_tilt"] == "0.5"


def test_unknown_campaign_is_a_one_line_error(tmp_path, capsys):
    assert cli.main(["campaign", "weather", "--dir", str(tmp_path), "--report-only"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "unknown campaign 'weather'" in err and "mechanisms" in err


def test_air_rows_carry_the_growth_form_of_the_seed_mean(tmp_path, monkeypatch):
    """The air table: each setting's growth form is that of its seeds' mean |Delta y|(t)
    (``classify_growth``), read from the sweep's series; a setting not run is a row with
    runs = 0; the figure is drawn."""
    import numpy as np

    from utube import sweeps
    from utube.series import TimeSeries

    t = np.linspace(0.0, 4000.0, 401)
    rng = np.random.default_rng(3)

    def series(dy):
        z = np.zeros_like(t)
        return TimeSeries(t=t, dy=dy, n_left=z, n_right=z, kinetic_energy=z)

    records = [
        {"reading": "dry", "status": "complete", "series": series(0.1 * rng.normal(size=t.size))}
        for _ in range(3)
    ] + [
        {
            "reading": "air_200um_1atm",
            "status": "complete",
            "series": series(sign * 5.0 * -np.expm1(-t / 600.0) + 0.1 * rng.normal(size=t.size)),
        }
        for sign in (1.0, -1.0, 1.0)
    ]
    monkeypatch.setattr(sweeps, "read_results", lambda path: records)
    values = {
        "dry": {},
        "air_200um_1atm": {"dy_late_abs_mean": "5.0"},
        "dry_w025": {"runs": "0", "failed": "3", "error": "grain 7 left the container"},
    }
    _summary(tmp_path / "air_utube_summary.csv", values)
    _runs(tmp_path / "air_utube_runs.csv", values)
    paths = campaign.write_campaign("air", str(tmp_path))
    rows = {r["setting"]: r for r in campaign.campaign_rows("air", str(tmp_path))}
    assert rows["utube_dry"]["growth_form"] == "none"
    wet = rows["utube_air_200um_1atm"]
    assert wet["growth_form"] == "saturating"
    assert float(wet["growth_rate"]) == pytest.approx(1 / 600.0, rel=0.15)
    assert (wet["pressure"], wet["grain_diameter"]) == ("101325.0", "0.0002")
    assert rows["akiyama_dry"]["runs"] == "0" and rows["akiyama_dry"]["growth_note"] == ""
    assert rows["utube_dry_w025"]["runs"] == "0"
    assert rows["utube_dry_w025"]["growth_note"] == "3 run(s) failed: grain 7 left the container"
    assert set(paths) >= {"summary", "figure"}
    assert (tmp_path / "air_figure.png").stat().st_size > 0


def test_air_tall_rows_report_failed_runs_beside_the_survivors(tmp_path, monkeypatch, capsys):
    """air_tall.toml's rows are in the air table (the 400 d open tube, its pressures in
    Pa); a failed run's partial series is reported beside the survivors: when it failed
    (the time its error names, else its last sample) and its last Delta y; a run whose
    settle did not converge (runs.csv) is counted in its row."""
    import numpy as np

    from utube import sweeps
    from utube.series import TimeSeries

    t = np.linspace(0.0, 4000.0, 401)

    def series(dy, n=401):
        z = np.zeros(n)
        return TimeSeries(t=t[:n], dy=dy, n_left=z, n_right=z, kinetic_energy=z)

    ramp = -np.expm1(-t / 500.0)
    records = [
        {"reading": "air_200um_1atm_w025", "status": "complete", "series": series(6.0 * ramp)},
        {"reading": "air_200um_1atm_w025", "status": "complete", "series": series(-6.0 * ramp)},
        {
            "reading": "air_200um_1atm_w025",
            "status": "failed",
            "series": series(3.2 * ramp[:136], 136),  # sampled up to t = 1350
            "error": "grain 1441 left the container at step 2248660 (t = 1357.41): position",
        },
        {"reading": "dry_w025", "status": "failed", "series": series(np.ones(20), 20)},
        {"reading": "dry_w025", "status": "failed", "series": TimeSeries.empty(), "error": "x"},
    ]
    monkeypatch.setattr(sweeps, "read_results", lambda path: records if "tall" in path else [])
    values = {
        "air_200um_1atm_w025": {"runs": "2", "failed": "1", "dy_late_abs_mean": "6.0"},
        "dry_w025": {"runs": "0", "failed": "2", "error": "x"},
        "air_200um_0p5torr_w025": {},
    }
    _summary(tmp_path / "air_tall_summary.csv", values)
    with open(tmp_path / "air_tall_runs.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=["reading", "status", "wall_time", "settle_converged"])
        w.writeheader()
        for reading, converged in (
            ("air_200um_1atm_w025", "1"),
            ("air_200um_1atm_w025", "1"),
            ("air_200um_0p5torr_w025", "1"),
            ("air_200um_0p5torr_w025", "0"),
        ):
            w.writerow(
                {"reading": reading, "status": "complete", "wall_time": "1.0"}
                | {"settle_converged": converged}
            )
    assert cli.main(["campaign", "air", "--dir", str(tmp_path), "--report-only"]) == 0
    out = capsys.readouterr().out
    rows = {r["setting"]: r for r in campaign.campaign_rows("air", str(tmp_path))}
    wet = rows["tall_air_200um_1atm_w025"]
    assert (wet["container"], wet["pressure"], wet["omega"]) == (
        "utube 400 d, open top",
        "101325.0",
        "0.25",
    )
    assert wet["runs"] == "2" and wet["failed_runs"] == "1"
    assert wet["failed_at"] == "1357.41"
    assert float(wet["failed_dy_last"]) == pytest.approx(3.2 * ramp[135])
    assert wet["failed_error"].startswith("grain 1441 left the container")
    dry = rows["tall_dry_w025"]
    assert dry["runs"] == "0" and dry["failed_runs"] == "2"
    assert dry["failed_at"] == "190.0 nan"  # its last sample; nothing sampled
    assert rows["tall_air_200um_0p5torr_w025"]["settle_unconverged"] == "1"
    assert rows["tall_air_200um_0p5torr_w025"]["pressure"] == "66.66"
    assert rows["tall_dry"]["omega"] == "0.49" and rows["tall_dry"]["runs"] == "0"
    assert "tall_air_200um_1atm_w025 1 failed run(s) at t = 1357.41" in out
    assert "1 run(s) whose settle did not converge" in out


def test_the_committed_sweep_files_write_where_their_campaign_reads():
    """Each campaign sweep file in docs/campaign has the prefix its campaign reads, and
    none is named like a campaign: its summary would be overwritten by the joined table
    (``<campaign>_summary.csv``)."""
    import pathlib

    from utube.sweeps import load_spec

    here = pathlib.Path(__file__).parents[1] / "docs" / "campaign"
    for settings in campaign.CAMPAIGNS.values():
        for stem in {s.sweep for s in settings}:
            spec = load_spec(here / f"{stem}.toml")
            assert spec.prefix == campaign.PREFIXES.get(stem, stem), stem
            assert spec.prefix not in campaign.CAMPAIGNS, stem


def _tilt_row(name, drive, gravity, m, e, runs="3", sweep="mechanisms_tilt.toml", **fit):
    row = {
        "setting": name,
        "sweep": sweep,
        "part": "c",
        "runs": runs,
        "drive_tilt": drive,
        "gravity_tilt": gravity,
        "dy_late_mean": str(m),
        "dy_late_stderr": str(e),
        "fit_dy_sat": "nan",
        "fit_dy_sat_err": "nan",
        "fit_tau": "nan",
        "fit_tau_err": "nan",
    }
    row.update(fit)
    return row


def test_smallest_resolved_tilt_is_judged_against_the_plumb_control_by_welch():
    """Each angle against the plumb control of its own sweep, Welch's t-test with the
    seeds' degrees of freedom, p < 0.05: an angle 3.25 s.e. from zero but 1.8 s.e. from
    a control with 2 seeds' spread is not resolved; a control of another sweep is not
    used; one seed has no degrees of freedom to count."""
    from scipy.stats import t as student

    rows = [
        _tilt_row("other_plumb", "0.0", "", 5.0, 0.1, sweep="mechanisms.toml"),
        _tilt_row("plumb", "0.0", "0.0", -0.35, 1.0),
        _tilt_row("d0p5", "0.5", "0.0", -1.6, 0.49),  # 3.3 s.e. from 0, 1.1 from plumb
        _tilt_row("d2", "2.0", "0.0", -6.0, 0.5),
        _tilt_row("d1", "1.0", "0.0", -9.0, 0.1, runs="1"),  # one seed
        _tilt_row("d5", "5.0", "0.0", -9.0, 0.3),
        _tilt_row("g1", "0.0", "1.0", -2.0, 0.3),
        {"setting": "a", "part": "a", "runs": "6", "drive_tilt": "", "gravity_tilt": ""},
    ]
    tests = {t["setting"]: t for t in campaign.tilt_tests(rows)}
    assert set(tests) == {"d0p5", "d1", "d2", "d5"}
    t = tests["d2"]
    se = math.hypot(0.5, 1.0)
    dof = (0.25 + 1.0) ** 2 / (0.25**2 / 2 + 1.0 / 2)
    assert (t["diff"], t["stderr"], t["dof"]) == pytest.approx((-5.65, se, dof))
    assert t["p"] == pytest.approx(2 * student.sf(5.65 / se, dof))
    assert t["control"] == "plumb" and tests["d0p5"]["p"] > 0.05 and math.isnan(tests["d1"]["p"])
    assert campaign.smallest_resolved_tilt(rows) == 2.0
    assert campaign.smallest_resolved_tilt(rows, "gravity_tilt") is None  # 1.6 s.e.


def test_tilt_law_fits_the_saturating_form_and_finds_the_paper_height():
    """Made-up Delta y_sat = a x / (1 + b x), x = sin(theta), a = 200, b = 10 (saturating
    at 20 d) at the angles of the campaign: the fit returns them; 11 d is reached at
    asin(11 / (a - 11 b)) degrees, within the angles run, with tau_1 interpolated there
    beside the paper's; a gravity tilt reaching 9.8 d at its largest angle says 'beyond
    the angles run' and gives no angle."""
    a, b = 200.0, 10.0
    rows = [_tilt_row("plumb", "0.0", "0.0", -0.1, 0.5)]
    for k, th in enumerate((0.5, 1.0, 2.0, 3.0, 5.0, 10.0)):
        x = math.sin(math.radians(th))
        y = a * x / (1 + b * x)
        fit = {"fit_dy_sat": str(-y), "fit_dy_sat_err": "0.2"}
        fit.update(fit_tau=str(500.0 + 50 * th), fit_tau_err="40.0")
        rows.append(_tilt_row(f"d{k}", str(th), "0.0", -y, 0.3, **fit))
    rows.append(_tilt_row("g1", "0.0", "1.0", -3.0, 0.2))  # late only: no fit
    rows.append(_tilt_row("g3", "0.0", "3.0", -9.8, 0.3, fit_dy_sat="9.8", fit_dy_sat_err="nan"))
    law = {(r["tilt"], r["primary"]): r for r in campaign.tilt_law(rows)}
    d = law[("drive", True)]
    assert (d["a"], d["b"]) == pytest.approx((a, b), rel=1e-4)
    assert d["dy_max"] == pytest.approx(20.0, rel=1e-4)
    assert d["chi2"] == pytest.approx((0.1 / 0.5) ** 2, abs=1e-6)  # the control's point alone
    want = math.degrees(math.asin(11.0 / (a - 11.0 * b)))
    assert d["angle_11d"] == pytest.approx(want, rel=1e-4) and 0 < d["angle_11d_err"] < 1
    assert 5.0 < want < 10.0 and d["tau_at_11d"] == pytest.approx(500 + 50 * want, rel=1e-3)
    assert "interpolated between 5 and 10 degrees" in d["tau_note"]
    assert "1e+04" in d["tau_note"] and d["paper_tau_1"] == 1.0e4
    g = law[("gravity", True)]
    assert "(late)" in g["points"] and "0:" in g["points"]  # the control is a point
    assert math.isnan(g["angle_11d"]) and g["angle_11d_note"].startswith(
        ("beyond the angles run", "never")
    )
    assert law[("drive", False)]["form"].startswith("power")


def test_arms_table_and_law_from_made_up_runs(tmp_path, monkeypatch, capsys):
    """The arms table signs Delta y towards the wider (right) arm, counts the grains
    moved from the series (late (n_right - n_left)/2 less its start) and the change of
    Delta y (late right minus left less its start: the start's offset taken out), and
    fits the law y = c a through the origin and c a^p to each; `utube campaign arms --report-only` writes
    arms_summary.csv and arms_law.csv and prints the law and part c's growth fit."""
    import numpy as np

    from utube import sweeps
    from utube.series import TimeSeries

    t = np.linspace(0.0, 4000.0, 401)
    asym = {"symmetric": 0.0, "arms_10p5_11p5": 1.0, "arms_10_12": 2.0, "arms_9p5_12p5": 3.0}
    asym |= {"arms_8p5_13p5": 5.0, "arms_7_15": 8.0}
    records, values = [], {}
    for reading, a in asym.items():
        for seed in range(3):
            moved = 10.0 * a + seed  # grains into the right arm by the late window
            n_r = 800 + 20 * a + np.where(t >= 3000.0, moved, 0.0)
            z = np.zeros_like(t)
            # left minus right: an offset of 0.4 a at the start (the wider arm higher),
            # then the right arm rises by 0.8 a (1 + (seed - 1) / 10) more
            dy = -0.4 * a - np.where(t >= 3000.0, 0.8 * a * (1 + (seed - 1) / 10), 0.0)
            ts = TimeSeries(t=t, dy=dy, n_left=1610 - n_r, n_right=n_r, kinetic_energy=z)
            records.append(
                {"reading": reading, "status": "complete", "series": ts, "window_from": 3000.0}
            )
        values[reading] = {
            "side": "right",
            "dy_late_mean": str(-1.2 * a),  # left minus right: the right arm higher
            "dy_late_stderr": "0.1",
            "dy_side_late_mean": str(1.2 * a),
            "dy_side_late_stderr": "0.1",
            "side_higher": "3",
            "fit_dy_sat": str(-1.5 * a),
            "fit_dy_sat_err": "0.2",
        }
    monkeypatch.setattr(sweeps, "read_results", lambda path: records if "utube" in path else [])
    _summary(tmp_path / "arms_utube_summary.csv", values)
    _runs(tmp_path / "arms_utube_runs.csv", values)
    long = {"arms_8p5_13p5": {"dy_late_mean": "-7.0", "dy_late_stderr": "0.5", "side": "right"}}
    long["arms_8p5_13p5"] |= {"dy_side_late_mean": "7.0", "dy_side_late_stderr": "0.5"}
    long["arms_8p5_13p5"]["fit_note"] = "relaxation fit: tau is not resolved"
    _summary(tmp_path / "arms_long_summary.csv", long)
    _runs(tmp_path / "arms_long_runs.csv", long)
    assert cli.main(["campaign", "arms", "--dir", str(tmp_path), "--report-only"]) == 0
    out = capsys.readouterr().out
    with open(tmp_path / "arms_summary.csv") as fh:
        rows = {r["setting"]: r for r in csv.DictReader(fh)}
    r = rows["arms_8p5_13p5"]
    assert (r["part"], r["d_left"], r["d_right"], r["asymmetry"]) == ("a", "8.5", "13.5", "5.0")
    assert float(r["dy_late_mean"]) == 6.0 and float(r["fit_dy_sat"]) == 7.5
    assert float(r["grains_moved"]) == pytest.approx(51.0)  # 50 + the mean of 0, 1, 2
    assert float(r["grains_moved_stderr"]) == pytest.approx(1 / math.sqrt(3))
    assert float(r["dy_change"]) == pytest.approx(4.0)  # 0.8 a, the offset 0.4 a out
    assert float(r["dy_change_stderr"]) == pytest.approx(0.4 / math.sqrt(3))
    assert r["wider_higher"] == "3" and rows["symmetric"]["wider_higher"] == ""
    assert rows["specular"]["part"] == "b" and rows["specular"]["runs"] == "0"
    assert rows["long_arms_8p5_13p5"]["part"] == "c"
    with open(tmp_path / "arms_law.csv") as fh:
        law = {(w["observable"].split(",")[0], w["form"]): w for w in csv.DictReader(fh)}
    change = law[("dy_change", "y = c a")]
    assert float(change["c"]) == pytest.approx(0.8) and "left out" in change["note"]
    assert float(law[("dy_change", "y = c a^p")]["p"]) == pytest.approx(1.0, rel=1e-5)
    lin = law[("dy_late", "y = c a")]
    assert float(lin["c"]) == pytest.approx(1.2) and float(lin["c_err"]) == pytest.approx(
        0.1 / math.sqrt(1 + 4 + 9 + 25 + 64)
    )
    pw = law[("dy_late", "y = c a^p")]
    assert (float(pw["c"]), float(pw["p"])) == pytest.approx((1.2, 1.0), rel=1e-5)
    assert float(law[("grains_moved", "y = c a")]["c"]) == pytest.approx(10.0, rel=0.05)
    assert "towards the wider (right) arm" in out and "y = c a" in out
    assert "has not saturated" in out or "not resolved" in out


def test_a_campaign_runs_from_any_folder_into_a_folder_of_the_user(tmp_path, monkeypatch, capsys):
    """`utube campaign NAME` from a folder outside the repository: the sweep files come
    from where utube keeps them (installed, or the source tree), and every output and
    run file of every sweep goes into ./campaign, never beside the files read."""
    import os

    from utube import sweeps

    monkeypatch.chdir(tmp_path)
    before = {f: sorted(os.listdir(f)) for f in campaign.campaign_sources() if os.path.isdir(f)}
    ran = []

    def fake_run(jobs, **kw):
        ran.extend(j.path for j in jobs)
        return []

    written = []
    monkeypatch.setattr(sweeps, "run_sweep", fake_run)
    monkeypatch.setattr(sweeps, "write_sweep", lambda spec, jobs, res: written.append(spec))
    assert cli.main(["campaign", "air", "--no-progress"]) == 0
    out = capsys.readouterr().out
    home = tmp_path / "campaign"
    assert f"results in {home}" in out
    assert ran and all(p.startswith(str(home / "runs")) for p in ran)
    assert {s.output for s in written} == {str(home)}
    assert (home / "air_summary.csv").exists()
    sources = [f for _, f, _ in campaign.campaign_specs("air", str(home))]
    assert all(os.path.dirname(f) in campaign.campaign_sources() for f in sources)
    assert all(sorted(os.listdir(f)) == before[f] for f in before)  # nothing written there


def test_campaign_dry_run_from_any_folder_runs_and_writes_nothing(tmp_path, monkeypatch, capsys):
    from utube.sweeps import cost

    monkeypatch.setattr(cost, "measured_rate", lambda scene, seconds=0.5: 1.0e8)
    monkeypatch.chdir(tmp_path)
    assert cli.main(["campaign", "mechanisms", "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert list(tmp_path.iterdir()) == []  # no folder made, no file written
    assert f"results in {tmp_path / 'campaign'}" in out
    for stem in ("mechanisms", "mechanisms_ohtsuki", "mechanisms_akiyama", "mechanisms_tilt"):
        assert f"{stem}.toml (" in out
    assert f"run files in {tmp_path / 'campaign' / 'runs' / 'mechanisms'}" in out
    # the tilts' vertical control is the first seeds of mechanisms.toml: counted once
    assert "3 run(s) shared with an earlier file's runs: counted there" in out
    assert "grain-steps left in all, about 89 core-minutes at the speeds measured here" in out
    custom = tmp_path / "elsewhere"
    assert cli.main(["campaign", "air", "--dry-run", "--dir", str(custom)]) == 0
    assert f"results in {custom} (--dir)" in capsys.readouterr().out
    assert not custom.exists()


def test_campaign_errors_name_only_what_the_user_gave(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["campaign", "air", "--report-only"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "--dir" not in err.split(":")[1]
    assert "campaign (the default outside the source tree" in err
    (tmp_path / "f").write_text("")
    assert cli.main(["campaign", "air", "--dir", "f"]) == 2
    assert "--dir f: not a folder" in capsys.readouterr().err
    monkeypatch.setattr(campaign, "campaign_sources", lambda: [str(tmp_path / "nowhere")])
    assert cli.main(["campaign", "air", "--dry-run"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "air.toml, air_akiyama.toml" in err
    assert str(tmp_path / "campaign") in err and str(tmp_path / "nowhere") in err


def test_the_campaign_files_are_installed_with_the_package():
    """CMakeLists.txt installs docs/campaign/*.toml where campaign_sources() looks first
    (utube/paper/campaigns/), and every campaign's sweep files are among them."""
    import pathlib
    import re

    root = pathlib.Path(__file__).parents[1]
    cmake = (root / "CMakeLists.txt").read_text()
    assert re.search(
        r'GLOB UTUBE_CAMPAIGN_FILES .*"\$\{CMAKE_CURRENT_SOURCE_DIR\}/docs/campaign/\*\.toml"',
        cmake,
    )
    assert "install(FILES ${UTUBE_CAMPAIGN_FILES} DESTINATION utube/paper/campaigns)" in cmake
    assert campaign.campaign_sources()[0].endswith("utube/paper/campaigns")
    for name in campaign.CAMPAIGNS:
        for stem, path in campaign.sweep_files(name).items():
            assert (root / "docs" / "campaign" / f"{stem}.toml").exists() and path
