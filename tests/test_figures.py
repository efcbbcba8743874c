"""`utube figure`: files written, plotted data equal to the data file, plans; the files
in the sweep's format; the comparison's verdicts against the paper's numbers."""

import csv

import h5py
import numpy as np
import pytest

from utube import cli, sweeps
from utube.paper import figures
from utube.series import TimeSeries
from utube.sweeps.jobs import _result
from utube.sweeps.report import RUN_COLUMNS, SUMMARY_COLUMNS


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
    _check_sweep_format(tmp_path, "fig2", "height_difference", res)


def _header(path):
    with open(path, newline="") as fh:
        return next(csv.reader(fh))


def _check_sweep_format(outdir, name, parameter, res):
    """A figure's files are a sweep's: the sweep's columns and attributes, read by the
    sweep's readers, and `utube sweep` on the figure's sweep file rewrites its summary
    byte for byte from the run files."""
    summary, runs = outdir / f"{name}_summary.csv", outdir / f"{name}_runs.csv"
    cols = list(SUMMARY_COLUMNS)
    assert _header(summary) == cols[:2] + [parameter] + cols[2:]
    assert _header(runs) == list(RUN_COLUMNS[:2]) + [parameter] + list(RUN_COLUMNS[2:])
    with open(runs, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["status"] for r in rows] == ["complete"] * len(res.results)
    assert all(r["path"].startswith(f"{name}_runs/") for r in rows)
    assert [float(r["dy_late"]) for r in rows] == [r.saturation.value for r in res.results]
    with h5py.File(outdir / f"{name}_series.h5") as f:
        attrs = dict(f["runs"][sorted(f["runs"])[0]].attrs)
        assert f.attrs["sweep"] == (outdir / f"{name}_sweep.toml").read_text()
    assert {"reading", "status", "kept", "error", "path", "window_time"} <= set(attrs)
    back = sweeps.load_results(outdir / f"{name}_series.h5")
    assert [r.status for r in back] == ["complete"] * len(res.results)
    for a, b in zip(back, res.results):
        np.testing.assert_array_equal(a.series.dy, b.series.dy)
        assert a.job.scene == b.job.scene and a.job.seed == b.job.seed
    # the figure's sweep file names the same runs; `utube sweep` reports them alike
    spec = sweeps.load_spec(outdir / f"{name}_sweep.toml")
    assert [j.path for j in spec.jobs(files=True)] == [r.job.path for r in res.results]
    before = summary.read_bytes()
    assert cli.main(["sweep", str(outdir / f"{name}_sweep.toml"), "--report-only"]) == 0
    assert summary.read_bytes() == before


def _made_up(tmp_path, figure, levels, runs=10, noise=0.05, values=None, drift=0.0):
    """A figure's series file holding made-up runs: at each value, ``runs`` series of
    the late level ``levels[k]`` (alternating sign, as accumulation goes either way)
    plus white noise (and a ``drift``, d per t0, that ends at the level), written by
    sweeps.write_results; the figure drawn from it."""
    p = figures.plan(figure, "quick", runs=runs, values=values)
    rng = np.random.default_rng(1)
    t = np.arange(0.0, p.duration + 1e-9, p.sample_interval)
    results = []
    for job in figures.jobs_for(p):
        k = p.values.index(job.tag_dict[p.parameter])
        sign = 1.0 if job.seed % 2 == 0 else -1.0
        dy = sign * (levels[k] + drift * (t - t[-1])) + noise * rng.standard_normal(len(t))
        z = np.zeros_like(t)
        series = TimeSeries(t=t, dy=dy, n_left=z, n_right=z, kinetic_energy=z, dy_surface=2 * dy)
        results.append(
            _result(
                job, series, n_grains=1610, settle_time=10.0, settle_converged=True, wall_time=0.0
            )
        )
    src = tmp_path / "made_up"
    sweeps.write_results(results, src, p.parameter, basename=f"fig{figure}")
    return figures.make(
        figure, "quick", tmp_path / "out", replot=str(src / f"fig{figure}_series.h5")
    )


def _rows(res):
    return {r[0]: r for r in res.comparison}


def test_fig3_a_25_fold_shortfall_is_not_reproduced(tmp_path):
    # ours 0.45 d at d_t = 11 where the paper has ~ 11 d: near zero everywhere
    res = _made_up(tmp_path, 3, [0.05, 0.3, 0.45, 0.3, 0.05], noise=0.3)
    assert res.verdict.startswith("not reproduced")
    rows = _rows(res)
    at11 = rows["Delta y_sat at d_t = 11 d"]
    assert "~ 11 d" in at11[1] and at11[3] == "not reproduced" and "x below" in at11[2]
    assert rows["Delta y_sat at d_t = 8.5 d"][1] == "the paper gives no number"
    assert rows["Delta y_sat at d_t = 5.5 d"][3] == "reproduced"  # ~0 there, and ours
    # the maximum falls at 11, but that is reported, never counted as agreement
    assert rows["where our largest value lies"][3].startswith("no test")
    assert "at d_t = 11" in rows["where our largest value lies"][2]
    text = (tmp_path / "out" / "fig3_comparison.csv").read_text()
    assert "figure verdict" in text and "not reproduced" in text and "2.2 d" in text
    assert "not reproduced" in res.table() and "tests: value test" in res.table()


def test_fig3_a_match_is_reproduced(tmp_path):
    res = _made_up(tmp_path, 3, [0.2, 5.0, 11.3, 6.0, 0.4])
    assert res.verdict.startswith("reproduced"), res.verdict
    assert _rows(res)["Delta y_sat at d_t = 11 d"][3] == "reproduced"
    # a decay passing through the paper's value is not a plateau at it
    res = _made_up(tmp_path / "falling", 3, [0.2, 5.0, 11.3, 6.0, 0.4], drift=-0.05)
    assert _rows(res)["Delta y_sat at d_t = 11 d"][3].startswith("undetermined (still changing")
    assert res.verdict.startswith("undetermined")
    # and an imprecise one is not called either way
    res = _made_up(tmp_path / "noisy", 3, [0.2, 5.0, 8.0, 6.0, 0.4], runs=2, noise=25.0)
    assert res.verdict.startswith(("undetermined", "not reproduced"))
    assert not res.verdict.startswith("reproduced")


def test_fig4_and_fig5_trends(tmp_path):
    falls = _made_up(tmp_path / "a", 4, [16.0, 13.0, 11.0, 8.0, 4.0])
    assert falls.verdict.startswith("reproduced"), falls.verdict
    flat = _made_up(tmp_path / "b", 4, [0.3, 0.3, 0.3, 0.3, 0.3])
    assert flat.verdict.startswith("not reproduced")
    trend = [r for r in flat.comparison if r[0].startswith("trend")][0]
    assert trend[3] == "not reproduced"  # flat: no fall of the paper's size
    fig5 = _made_up(tmp_path / "c", 5, [1.0, 7.0, 10.8, 11.0, 11.2])
    assert fig5.verdict.startswith("reproduced"), fig5.verdict
    low = _made_up(tmp_path / "d", 5, [0.2, 0.3, 0.4, 0.4, 0.3])
    rows = _rows(low)
    assert rows["Delta y_sat at e_w = 0.9"][3] == "not reproduced"
    assert [r for r in low.comparison if r[0].startswith("small at low")][0][3] == (
        "not reproduced"
    )


def test_value_verdict():
    assert figures.value_verdict(0.45, 0.1, 11.0) == "not reproduced"
    assert figures.value_verdict(10.0, 0.5, 11.0) == "reproduced"
    assert figures.value_verdict(8.0, 2.0, 11.0) == "undetermined"
    assert figures.combine(["reproduced", "no test", "not reproduced"]) == "not reproduced"
    assert figures.combine(["reproduced", "no test (a location)"]) == "reproduced"


def test_figure_sweep_file_gives_the_figures_scenes():
    # utube.scenes.paper_point (the figure's point) is the sweep's point
    for n in (2, 3, 4, 5):
        p = figures.plan(n, "paper")
        for j in figures.jobs_for(p):
            assert j.scene == figures._scene(n, j.tag_dict[p.parameter])
            assert (j.duration, j.sample_interval, j.window) == (
                p.duration,
                p.sample_interval,
                p.window,
            )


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
