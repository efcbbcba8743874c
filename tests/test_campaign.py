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


def test_figure_rows_and_verdicts(tmp_path):
    """A screen with a clear peak at d_t = 11 and no fall with density: fig. 3 'present',
    fig. 4 'absent', fig. 5 'not enough points'; the base point's paper value is the
    paper's curve over the same window; unrun settings are rows with runs = 0."""
    values = {
        "base": {"dy_late_abs_mean": "5.0", "dy_late_abs_stderr": "0.5"},
        "d_t_5p5": {"dy_late_abs_mean": "0.5", "dy_late_abs_stderr": "0.3"},
        "d_t_16p67": {"dy_late_abs_mean": "1.0", "dy_late_abs_stderr": "0.4"},
        "density_0p32": {"dy_late_abs_mean": "4.0", "dy_late_abs_stderr": "1.0"},
        "density_3p16": {"dy_late_abs_mean": "5.0", "dy_late_abs_stderr": "1.0"},
    }
    for v in values.values():
        v["dy_late_mean"], v["dy_late_stderr"] = v["dy_late_abs_mean"], v["dy_late_abs_stderr"]
    _summary(tmp_path / "figures_screen_summary.csv", values)
    _runs(tmp_path / "figures_screen_runs.csv", values)
    paths = campaign.write_campaign("figures", str(tmp_path))
    with open(paths["summary"]) as fh:
        rows = {r["setting"]: r for r in csv.DictReader(fh)}
    assert set(rows) == {s.name for s in campaign.CAMPAIGNS["figures"]}
    base = rows["fig3_d_t_11"]
    assert base["abs_dy_late_mean"] == "5.0" and base["runs"] == "3"
    assert float(base["paper_value"]) == pytest.approx(campaign.paper_curve(11.0, 4500.0, 6000.0))
    assert float(rows["fig3_d_t_5.5"]["paper_value"]) == 0.0
    assert rows["fig3_d_t_8.5"]["runs"] == "0"  # not run
    assert rows["fig4_density_1.27"]["abs_dy_late_mean"] == "5.0"  # the shared point
    assert base["wall_seconds"] == "300.0"
    verdicts = {v["figure"]: v for v in campaign.figure_verdicts(list(rows.values()))}
    assert verdicts[3]["verdict"].startswith("trend present")
    assert verdicts[3]["value"] == pytest.approx(5.0 - 1.0)
    assert verdicts[3]["stderr"] == pytest.approx(math.hypot(0.5, 0.4))
    assert verdicts[4]["verdict"] == "absent within the errors"  # rising, not falling
    assert verdicts[5]["verdict"] == "not enough points run"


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


def test_smallest_resolved_tilt_is_the_least_angle_beyond_three_errors():
    def row(drive, gravity, m, e, runs="3"):
        return {
            "part": "c",
            "runs": runs,
            "drive_tilt": drive,
            "gravity_tilt": gravity,
            "dy_late_mean": str(m),
            "dy_late_stderr": str(e),
        }

    rows = [
        row("0.0", "0.0", 5.0, 0.1),  # the plumb tube is not an angle
        row("0.5", "0.0", 0.29, 0.1),  # 2.9 s.e.
        row("2.0", "0.0", -0.31, 0.1),  # 3.1 s.e., of either sign
        row("1.0", "0.0", 9.0, 0.1, runs="0"),  # not run
        row("5.0", "0.0", 3.0, 0.1),
        row("0.0", "1.0", 0.2, 0.1),
        {"part": "a", "runs": "6", "drive_tilt": "", "gravity_tilt": ""},
    ]
    assert campaign.smallest_resolved_tilt(rows) == 2.0
    assert campaign.smallest_resolved_tilt(rows, "gravity_tilt") is None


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
