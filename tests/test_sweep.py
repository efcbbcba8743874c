"""The sweep runner: a pool (and Dask) give the same bits as a serial loop; sweep files."""

import csv
import os
import textwrap

import h5py
import numpy as np
import pytest

from utube import cli
from utube.scene import SceneError
from utube.sweeps import Job, ensemble, load_spec, read_results, run_jobs, saturation


def _jobs(scene):
    return [
        Job(scene, seed=s, duration=3.0, sample_interval=0.5, tags=(("seed", s),)) for s in (0, 1)
    ]


def _same(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert x.job == y.job
        for name in ("t", "dy", "n_left", "n_right", "kinetic_energy"):
            assert np.array_equal(x.series[name], y.series[name]), name
        assert x.saturation == y.saturation
        assert x.settle_time == y.settle_time


def test_pool_matches_serial(tiny_scene):
    jobs = _jobs(tiny_scene)
    serial = run_jobs(jobs, workers=1)
    pooled = run_jobs(jobs, workers=2)
    _same(serial, pooled)
    # the seeds differ, so the runs do: the comparison above is not vacuous
    assert not np.array_equal(serial[0].series.dy, serial[1].series.dy)
    assert len(serial[0].series) == 7 and serial[0].series.t[-1] == pytest.approx(3.0)


def test_dask_matches_serial(tiny_scene):
    from dask.distributed import Client

    jobs = _jobs(tiny_scene)
    with Client(processes=False, n_workers=1, threads_per_worker=2, dashboard_address=None) as c:
        via_dask = run_jobs(jobs, scheduler=c)
    _same(run_jobs(jobs, workers=1), via_dask)


def test_saturation_and_ensemble():
    from utube.series import TimeSeries

    t = np.arange(0.0, 101.0)
    z = np.zeros(t.size, dtype=np.int64)
    dy = np.where(t >= 80, -4.0, 0.0) + 0.01 * np.sin(t)
    s = saturation(TimeSeries(t=t, dy=dy, n_left=z, n_right=z, kinetic_energy=0.0 * t), 0.2)
    assert s.t_from == 80.0 and s.n == 21
    assert s.value == pytest.approx(np.mean(dy[80:]))
    assert s.magnitude == pytest.approx(-s.value)

    class R:
        def __init__(self, v, e):
            self.saturation = type("S", (), {"value": v, "stderr": e})()

    e = ensemble([R(-4.0, 0.1), R(6.0, 0.1), R(5.0, 0.1)])
    assert e.mean == pytest.approx(5.0)
    assert e.stderr == pytest.approx(np.std([4, 6, 5], ddof=1) / np.sqrt(3))
    assert e.values == (-4.0, 6.0, 5.0)
    assert ensemble([R(-4.0, 0.3)]).stderr == 0.3


def test_job_validation(tiny_scene):
    with pytest.raises(ValueError, match="Job.duration"):
        Job(tiny_scene, seed=0, duration=0.0)
    with pytest.raises(ValueError, match="Job.window"):
        Job(tiny_scene, seed=0, duration=1.0, sample_interval=0.5, window=1.5)
    with pytest.raises(ValueError, match="workers"):
        run_jobs(_jobs(tiny_scene), workers=0)


def test_sweep_command(tiny_scene, tmp_path, capsys):
    tiny_scene.to_toml(tmp_path / "tiny.toml")
    (tmp_path / "sw.toml").write_text(
        textwrap.dedent("""
        base = "tiny.toml"
        parameter = "walls.e_w"
        values = [0.5, 0.9]
        seeds = 1
        duration = 2.0
        sample_interval = 0.5
        output = "out"
        workers = 1
    """)
    )
    assert cli.main(["sweep", str(tmp_path / "sw.toml"), "--no-progress"]) == 0
    out = tmp_path / "out"
    with open(out / "summary.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [float(r["walls.e_w"]) for r in rows] == [0.5, 0.9]
    runs = read_results(out / "series.h5")
    assert [r["value"] for r in runs] == [0.5, 0.9]
    assert runs[1]["scene"].walls.e_w == 0.9 and runs[0]["scene"].walls.e_w == 0.5
    for row, run in zip(rows, runs):
        assert float(row["dy_sat_mean_abs"]) == pytest.approx(abs(run["dy_sat"]))
        tail = run["series"].dy[run["series"].t >= run["window_from"]]
        assert run["dy_sat"] == pytest.approx(np.mean(tail))
    with h5py.File(out / "series.h5") as f:
        assert "walls.e_w" == f.attrs["parameter"]
        assert "values = [0.5, 0.9]" in f.attrs["sweep"]
    assert "|Delta y_sat|" in capsys.readouterr().out


@pytest.mark.parametrize(
    "body, match",
    [
        ('base = "fig2a"\nparameter = "d_t"\nvalues = [3.0]\nspeed = 2', "unknown key 'speed'"),
        ('base = "nosuch"\nparameter = "d_t"\nvalues = [3.0]', "base = 'nosuch'"),
        ('base = "fig2a"\nparameter = "d_t"\nvalues = []', "values"),
        ('base = "fig2a"\nparameter = "d_t"\nvalues = [20.0]', "d_t = 20.0.*container.d_t"),
        ('base = "fig2a"\nparameter = "e_w"\nvalues = [0.5]\nseeds = 0', "seeds = 0"),
        ('base = "fig2a"\nparameter = "e_w"\nvalues = [0.5]\nduration = -1', "duration = -1"),
        ('base = "fig2a"\nparameter = "e_w"\nvalues = [0.5]\nouter_width = "paper"', "outer_width"),
        ('parameter = "e_w"\nvalues = [0.5]', "base is missing"),
        ('base = "fig2a"\nparameter = "e_w"\nvalues = [0.5]\nside = "up"', "side = 'up'"),
        ('base = "fig2a"\nparameter = "e_w"\nvalues = [0.5]\nreference = 11', "reference = 11"),
        (
            'base = "fig2a"\n[variants.a]\nside = "wide"',
            "variants.a.side = 'wide' is invalid: must be 'left' or 'right'",
        ),
    ],
)
def test_sweep_file_errors(tmp_path, body, match):
    p = tmp_path / "bad.toml"
    p.write_text(body)
    with pytest.raises(SceneError, match=match):
        load_spec(p)


def test_sweep_file_paper_outer_width(tmp_path):
    p = tmp_path / "w.toml"
    p.write_text(
        'base = "fig3"\nparameter = "d_t"\nvalues = [5.5, 16.67]\nouter_width = "paper"\n'
        "seeds = [3, 4]\nduration = 10.0"
    )
    spec = load_spec(p)
    assert [spec.scene_for(v).container.L_x for v in spec.values] == pytest.approx([23.1, 45.44])
    assert [j.seed for j in spec.jobs()] == [3, 4, 3, 4]
    assert spec.output == str(tmp_path / "w-results")


def test_sweep_cli_error_is_one_line(tmp_path, capsys):
    p = tmp_path / "bad.toml"
    p.write_text('base = "fig2a"\nparameter = "e_w"\nvalues = [2.0]')
    assert cli.main(["sweep", str(p)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "walls.e_w = 2.0" in err


def test_progress_reads_how_far_a_run_file_has_got(tmp_path):
    """The progress of a sweep counts a file's written rows, not its datasets' length
    (laid out for the whole run, fill values past the rows): a run stopped at 1 t0 of
    2 is half done."""
    import io as _io

    from io_scenes import small_scene

    from utube import io
    from utube.sweeps import Progress

    scene = small_scene(settle={"min_time": 0.5, "max_time": 0.5})
    path = tmp_path / "half.h5"
    io.new_run(path, scene, 1, 1.0, 0.1)
    with h5py.File(path, "r") as f:
        assert f["observables/delta_y/time"].shape[0] == 11
    io.resume(path, duration=2.0, progress=False)  # laid out for 2 t0, then cut back:
    with h5py.File(path, "a") as f:
        obs = f["observables"]
        obs.attrs["utube_rows"] = np.int64(11)  # as if killed at 1 t0
        obs["delta_y/time"][11:] = np.nan
    job = Job(scene, 1, 2.0, sample_interval=0.1, path=str(path))
    progress = Progress([job], enabled=False, stream=_io.StringIO())
    progress.poll()
    assert progress.done_steps[0] == progress.total[0] // 2


def test_side_columns_count_runs_and_give_the_exact_binomial_interval():
    """Late Delta y signed towards the named arm (Delta y is left minus right), and the
    Clopper-Pearson 95 % interval of the fraction of runs with that arm higher: for k of
    n it is [B(0.025; k, n-k+1), B(0.975; k+1, n-k)], B the beta quantile."""
    from scipy.stats import beta

    from utube.sweeps.report import side_columns

    late = [-1.0, -2.0, 0.5]  # right arm higher, higher, lower
    row = side_columns(late, "right")
    assert row["side"] == "right" and row["side_higher"] == "2"
    toward = np.array([1.0, 2.0, -0.5])
    assert float(row["dy_side_late_mean"]) == pytest.approx(toward.mean(), rel=1e-15)
    assert float(row["dy_side_late_stderr"]) == pytest.approx(
        toward.std(ddof=1) / np.sqrt(3), rel=1e-15
    )
    assert float(row["side_higher_ci_low"]) == pytest.approx(beta.ppf(0.025, 2, 2), rel=1e-9)
    assert float(row["side_higher_ci_high"]) == pytest.approx(beta.ppf(0.975, 3, 1), rel=1e-9)
    left = side_columns(late, "left")
    assert left["side_higher"] == "1"
    assert float(left["dy_side_late_mean"]) == pytest.approx(-toward.mean(), rel=1e-15)
    # all six of six: the interval reaches 1 and its low end is 0.025 ** (1/6)
    six = side_columns([1.0] * 6, "left")
    assert float(six["side_higher_ci_high"]) == 1.0
    assert float(six["side_higher_ci_low"]) == pytest.approx(0.025 ** (1 / 6), rel=1e-9)
    assert side_columns(late, None) == dict.fromkeys(row, "")


def test_a_sweep_that_names_sides_reports_them(tiny_scene, tmp_path):
    """`side` in a sweep file (for all readings, or per reading) adds the side columns
    to summary.csv; a sweep without one keeps its columns as before."""
    tiny_scene.to_toml(tmp_path / "tiny.toml")
    body = textwrap.dedent("""
        base = "tiny.toml"
        seeds = 2
        duration = 1.0
        sample_interval = 0.5
        output = "out"
        workers = 1
        side = "left"

        [variants.plain]

        [variants.mirrored]
        side = "right"
        walls = { e_w = 0.8 }
    """)
    (tmp_path / "sides.toml").write_text(body)
    spec = load_spec(tmp_path / "sides.toml")
    assert [spec.side_of(v) for v in spec.variants] == ["left", "right"]
    assert cli.main(["sweep", str(tmp_path / "sides.toml"), "--no-progress"]) == 0
    with open(tmp_path / "out" / "summary.csv") as fh:
        rows = list(csv.DictReader(fh))
    with open(tmp_path / "out" / "runs.csv") as fh:
        runs = list(csv.DictReader(fh))
    for row, sign in zip(rows, (1.0, -1.0)):
        late = [float(r["dy_late"]) for r in runs if r["reading"] == row["reading"]]
        assert row["side_higher"] == str(sum(sign * x > 0 for x in late))
        assert float(row["dy_side_late_mean"]) == pytest.approx(sign * np.mean(late))
    (tmp_path / "plain.toml").write_text(
        body.replace('side = "left"', "")
        .replace('side = "right"', "")
        .replace('output = "out"', 'output = "out2"')
    )
    assert cli.main(["sweep", str(tmp_path / "plain.toml"), "--no-progress"]) == 0
    with open(tmp_path / "out2" / "summary.csv") as fh:
        assert "side" not in next(csv.reader(fh))


def _dry_sweep(tmp_path, tiny_scene, extra=""):
    tiny_scene.to_toml(tmp_path / "tiny.toml")
    path = tmp_path / "dry.toml"
    path.write_text(
        'base = "tiny.toml"\nseeds = 1\nduration = 2.0\nsample_interval = 0.5\noutput = "out"\n'
        "[variants.rough]\n[variants.soft]\nwalls = { e_w = 0.5 }\n" + extra
    )
    return path


def test_core_time_is_printed_in_the_unit_that_reads():
    from utube.sweeps.cost import format_core_time

    assert format_core_time(3.04) == "3 core-seconds"
    assert format_core_time(42.4) == "42 core-seconds"
    assert format_core_time(300.0) == "5 core-minutes"
    assert format_core_time(36000.0) == "10 core-hours"


def test_every_dry_run_prices_runs_at_the_speed_measured_here(
    tiny_scene, tmp_path, capsys, monkeypatch
):
    """`utube sweep --dry-run` and `utube figure --dry-run` take their speed from the one
    function (utube.sweeps.cost.measured_rate) and print small costs in seconds."""
    from utube.sweeps import cost

    calls = []

    def fake(scene, seconds=0.5):
        calls.append(scene)
        return 1.0e6

    monkeypatch.setattr(cost, "measured_rate", fake)
    path = _dry_sweep(tmp_path, tiny_scene)
    assert cli.main(["sweep", str(path), "--dry-run"]) == 0
    out = capsys.readouterr().out
    n = len(calls)
    assert n == 2  # one measurement per reading (its scene), none per seed
    assert "at the speed of each reading's scene (1e+06 grain-steps/s), measured here" in out
    assert "core-hours" not in out and "core-seconds" in out
    rows = [line.split() for line in out.splitlines() if line.startswith(("rough", "soft"))]
    steps = sum(float(r[4]) for r in rows)
    assert f"about {cost.format_core_time(steps / 1e6)}" in out
    assert cli.main(["figure", "3", "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert len(calls) == n + 1 and "1e+06 grain-steps/s, measured here just now" in out
    assert not os.path.exists(tmp_path / "out")


def test_a_dry_run_names_the_fixed_fallback_where_it_cannot_measure(
    tiny_scene, tmp_path, capsys, monkeypatch
):
    from utube.sweeps import cost

    def broken(scene, seconds=0.5):
        raise RuntimeError("no engine here")

    monkeypatch.setattr(cost, "measured_rate", broken)
    assert cli.main(["sweep", str(_dry_sweep(tmp_path, tiny_scene)), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "at the speed of each reading's scene: the fixed fallback of 27 ns per" in out
    assert "not measured here: RuntimeError: no engine here" in out


def test_a_dry_run_with_an_invalid_variant_exits_as_the_run_would(tiny_scene, tmp_path, capsys):
    path = _dry_sweep(tmp_path, tiny_scene, "[variants.bad]\nwalls = { e_w = 2.0 }\n")
    assert cli.main(["sweep", str(path), "--dry-run"]) == 1
    out = capsys.readouterr().out
    assert "skipped (invalid scene)" in out and "walls.e_w = 2.0" in out
    assert "1 run(s) of invalid scenes would fail" in out
    assert not os.path.exists(tmp_path / "out")


def test_a_sweep_without_a_terminal_says_what_is_coming_and_when_it_ends(
    tiny_scene, tmp_path, capsys
):
    path = _dry_sweep(tmp_path, tiny_scene)
    assert cli.main(["sweep", str(path), "--workers", "1"]) == 0
    out = capsys.readouterr().out.splitlines()
    start = [line for line in out if "expected to take about" in line]
    assert len(start) == 1 and "on 1 worker(s)" in start[0] and "measured here" in start[0]
    assert out[-1].startswith("2 run(s) (0 kept from earlier, 0 failed) in ")
    assert cli.main(["sweep", str(path), "--workers", "1"]) == 0  # all kept: nothing to say
    assert "expected to take" not in capsys.readouterr().out


def test_docs_sweeps_base_names_every_preset():
    import pathlib

    import utube

    page = (pathlib.Path(__file__).parents[1] / "docs" / "sweeps.md").read_text()
    said = page[page.index('base = "fig2b"') :].split("description =")[0]
    assert all(name in said for name in utube.scenes.names()), said
