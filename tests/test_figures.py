"""`utube figure`: files written, plotted data equal to the data file, plans."""

import csv

import numpy as np
import pytest

from utube import cli
from utube.paper import figures


def test_figure2_quick_cli(tmp_path, monkeypatch, capsys):
    made = {}
    original = figures.make

    def spy(*a, **kw):
        made["result"] = original(*a, **kw)
        return made["result"]

    monkeypatch.setattr(figures, "make", spy)
    rc = cli.main(
        [
            "figure",
            "2",
            "--preset",
            "quick",
            "--duration",
            "5",
            "-o",
            str(tmp_path),
            "--no-progress",
        ]
    )
    assert rc == 0
    out = capsys.readouterr().out
    assert "~ 11 d" in out and "NOT the paper's protocol" in out
    names = {p.name for p in tmp_path.iterdir()}
    assert {
        "fig2.png",
        "fig2_data.csv",
        "fig2_fits.csv",
        "fig2_summary.csv",
        "fig2_runs.csv",
        "fig2_series.h5",
        "fig2_comparison.csv",
    } <= names
    assert (tmp_path / "fig2.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    res = made["result"]
    data = figures.read_lines(tmp_path / "fig2_data.csv")
    # every line drawn with a gid is in the data file with the same numbers, and back
    plotted = {}
    for ax in res.figure.axes:
        for line in ax.get_lines():
            if line.get_gid():
                plotted[line.get_gid()] = np.asarray(line.get_xydata())
    assert {"a/run0_seed0", "b/run0_seed0"} <= set(plotted)
    assert set(plotted) == set(data)
    for name, xy in plotted.items():
        np.testing.assert_array_equal(xy[:, 0], data[name][0])
        np.testing.assert_array_equal(xy[:, 1], data[name][1])
    # and the runs behind them are the runs the figure returned
    a = [r for r in res.results if r.job.tag_dict["height_difference"] == 0.0][0]
    np.testing.assert_array_equal(data["a/run0_seed0"][1], a.series.dy)
    assert a.series.t[-1] == pytest.approx(5.0)
    # fig. 2b starts unbalanced near the paper's 20.86 d, fig. 2a leveled
    b = [r for r in res.results if r.job.tag_dict["height_difference"] == 20.86][0]
    assert abs(b.series.dy[0] - 20.86) < 1.0 and abs(a.series.dy[0]) < 1.0
    with open(tmp_path / "fig2_fits.csv") as fh:
        fits = {(r["panel"], r["model"]): r for r in csv.DictReader(fh)}
    assert set(fits) == {("a", "growth"), ("b", "decay"), ("b", "relaxation")}
    for key, r in fits.items():
        assert r["status"] in ("ok", "refused")
        if r["status"] == "ok":
            assert f"{key[0]}/fit_{key[1]}" in data
            for col in (
                "dy_sat",
                "dy_sat_err",
                "tau",
                "tau_err",
                "reduced_chi2",
                "r2",
                "inefficiency",
            ):
                float(r[col])
    with open(tmp_path / "fig2_summary.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [float(r["height_difference"]) for r in rows] == [0.0, 20.86]
    assert float(rows[1]["dy_sat_mean_abs"]) == pytest.approx(abs(b.saturation.value))

    # drawn again from its stored runs, the figure has the same data
    again = tmp_path / "again"
    assert (
        cli.main(
            [
                "figure",
                "2",
                "--replot",
                str(tmp_path / "fig2_series.h5"),
                "-o",
                str(again),
                "--no-progress",
            ]
        )
        == 0
    )
    redrawn = figures.read_lines(again / "fig2_data.csv")
    assert set(redrawn) == set(data)
    for name in data:
        for u, v in zip(redrawn[name], data[name]):
            np.testing.assert_array_equal(u, v)
    assert (again / "fig2_comparison.csv").read_text() == (
        tmp_path / "fig2_comparison.csv"
    ).read_text()


def test_plans():
    p = figures.plan(3, "paper")
    assert p.runs == 10 and p.duration == 30000.0 and len(p.values) == 9 and p.is_paper
    assert "the paper's protocol" in p.describe()
    q = figures.plan(5, "quick")
    assert not q.is_paper and "NOT the paper's protocol" in q.describe()
    assert q.values[0] == 0.05 and q.values[-1] == 1.0
    # four samples per drive period, on whole time steps
    period = 2 * np.pi / 0.49
    assert q.sample_interval == pytest.approx(period / 4, abs=1e-4)
    assert round(q.sample_interval / 1e-4) * 1e-4 == q.sample_interval
    assert [
        j.scene.container.L_x for j in figures.jobs_for(figures.plan(3, "quick", values=[5.5]))
    ] == [pytest.approx(23.1)]
    with pytest.raises(ValueError, match="figure = 6"):
        figures.plan(6)
    with pytest.raises(ValueError, match="runs = 0"):
        figures.plan(2, runs=0)


def test_figure_cli_errors(capsys):
    assert cli.main(["figure", "3", "--values", "a,b"]) == 2
    assert "--values" in capsys.readouterr().err
    assert cli.main(["figure", "2", "--duration", "-3"]) == 2
    assert "duration" in capsys.readouterr().err


def test_figure_dry_run_counts_the_paper_protocol(capsys):
    assert cli.main(["figure", "3", "--preset", "paper", "--dry-run"]) == 0
    out = capsys.readouterr().out
    rows = [line.split() for line in out.splitlines() if line.strip()[:1].isdigit()]
    assert [float(r[0]) for r in rows] == [5.5, 7.0, 8.5, 10.0, 11.0, 12.5, 14.0, 15.5, 16.67]
    assert all(r[2] == "10" and r[3] == "30000" for r in rows)
    n = [int(r[1]) for r in rows]
    assert n == sorted(n) and 500 < n[0] < n[-1] < 4000  # wider arms hold more grains
    assert "core-hours" in out


def test_figure_help_says_values_default_to_the_preset_s(capsys):
    """`--values`' default is the preset's: the paper's whole axis, or the quick
    preset's 5 of it, as utube.paper.figures plans them."""
    import re

    from utube.paper import figures

    with pytest.raises(SystemExit):
        cli.main(["figure", "--help"])
    help_text = re.sub(r"\s+", " ", capsys.readouterr().out)
    assert "default: the preset's: --preset paper runs every value of the paper's axis" in help_text
    assert "(9 for figs. 3 and 4, 11 for fig. 5), --preset quick 5 of them)" in help_text
    assert [len(figures.plan(f, "paper").values) for f in (3, 4, 5)] == [9, 9, 11]
    assert {len(figures.plan(f, "quick").values) for f in (3, 4, 5)} == {5}
