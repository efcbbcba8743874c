"""Sweep files with named readings: resumable after a kill, failures reported without
stopping the others, the same summary as a sweep never stopped."""

import csv
import os
import signal
import subprocess
import sys
import textwrap
import time

import h5py
import numpy as np
import pytest

from utube import cli, io
from utube.sweeps import load_spec

SWEEP = """
    base = "tiny.toml"
    description = "resume test"
    seeds = 2
    duration = {duration}
    sample_interval = 0.5
    window_time = 2.0
    output = "{output}"
    prefix = "r"
    workers = 1
    checkpoint_wall = 0.3

    [variants.rough]
    description = "the default walls"

    [variants.soft]
    walls = {{ model = "soft" }}
    {extra}
"""


def _write(tmp_path, tiny_scene, output, duration=60.0, extra=""):
    tiny_scene.replace(grains={"height_difference": 2.0}).to_toml(tmp_path / "tiny.toml")
    path = tmp_path / f"{output}.toml"
    path.write_text(textwrap.dedent(SWEEP.format(duration=duration, output=output, extra=extra)))
    return path


def _rows(path):
    with open(path) as fh:
        return list(csv.DictReader(fh))


def test_killed_sweep_resumes_to_the_same_summary(tmp_path, tiny_scene):
    """SIGKILL the whole sweep (its worker too) once its first run has finished; run it
    again: the finished run is kept (its file untouched), the interrupted one continues
    from its checkpoint, and summary.csv is byte for byte that of a sweep never stopped."""
    whole = _write(tmp_path, tiny_scene, "whole")
    assert cli.main(["sweep", str(whole), "--no-progress"]) == 0

    killed = _write(tmp_path, tiny_scene, "killed")
    spec = load_spec(killed)
    jobs = spec.jobs(files=True)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    proc = subprocess.Popen(
        [sys.executable, "-m", "utube.cli", "sweep", str(killed), "--no-progress"],
        env=env,
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    first, second = jobs[0].path, jobs[1].path
    deadline = time.monotonic() + 240
    try:
        while time.monotonic() < deadline:
            try:
                if (
                    os.path.exists(first)
                    and io.read_status(first) == "complete"
                    and os.path.exists(io.checkpoint_path(second))
                ):
                    with h5py.File(io.checkpoint_path(second), "r") as c:
                        if float(c["state"].attrs["time"]) > 0:
                            break
            except Exception:
                pass
            time.sleep(0.05)
        else:
            raise AssertionError("the sweep did not finish its first run in time")
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        for _ in range(200):  # until the worker process is gone too (it held the files)
            try:
                os.killpg(proc.pid, 0)
            except ProcessLookupError:
                break
            time.sleep(0.05)
    assert io.read_status(second) != "complete"  # killed mid-run
    stamp = os.stat(first).st_mtime_ns
    ckpt_t = io.load_checkpoint(second).t
    assert ckpt_t > 0  # the rerun continues from a checkpoint taken while shaking

    out = subprocess.run(
        [sys.executable, "-m", "utube.cli", "sweep", str(killed), "--no-progress"],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, out.stderr
    assert "1 finished run(s) found" in out.stdout or "2 finished run(s) found" in out.stdout
    assert os.stat(first).st_mtime_ns == stamp  # kept, not recomputed or rewritten
    a = (tmp_path / "whole" / "r_summary.csv").read_bytes()
    b = (tmp_path / "killed" / "r_summary.csv").read_bytes()
    assert a == b
    with (
        h5py.File(tmp_path / "whole" / "r_series.h5") as fa,
        h5py.File(tmp_path / "killed" / "r_series.h5") as fb,
    ):
        for key in fa["runs"]:
            for name in ("t", "dy", "dy_surface", "n_left", "kinetic_energy"):
                np.testing.assert_array_equal(fa["runs"][key][name][()], fb["runs"][key][name][()])
    runs = _rows(tmp_path / "killed" / "r_runs.csv")
    assert runs[0]["kept"] == "1" and all(r["status"] == "complete" for r in runs)


def _children(pid: int) -> set[int]:
    """The live processes whose parent is ``pid`` (Linux /proc)."""
    out = set()
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as fh:
                    fields = fh.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid and fields[0] != "Z":
                out.add(int(entry))
    return out


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"  # a zombie has stopped
    except OSError:
        return False


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="reads processes from /proc (Linux)")
def test_workers_stop_with_a_killed_sweep_and_a_rerun_at_once_resumes(tmp_path, tiny_scene):
    """kill -9 of the sweep process alone (not its process group): its two pool workers
    stop by themselves within seconds (the parent watch of utube.sweeps.executor), a
    rerun started at once resumes every unfinished run (none reported failed, 'open in
    another process'), and its summary is byte for byte that of a sweep never stopped.
    (Before: the workers computed on, parent 1, for 70-100 s, and the rerun's jobs
    failed on their locked files.)"""
    extra_two = lambda p: p.write_text(p.read_text().replace("workers = 1", "workers = 2"))  # noqa: E731
    whole = _write(tmp_path, tiny_scene, "whole2")
    extra_two(whole)
    assert cli.main(["sweep", str(whole), "--no-progress"]) == 0

    killed = _write(tmp_path, tiny_scene, "killed2")
    extra_two(killed)
    jobs = load_spec(killed).jobs(files=True)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    proc = subprocess.Popen(
        [sys.executable, "-m", "utube.cli", "sweep", str(killed), "--no-progress"],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 240
    workers: set[int] = set()
    while time.monotonic() < deadline:  # until two runs are shaking, each in its worker
        workers |= _children(proc.pid)
        shaking = 0
        for j in jobs:
            try:
                with h5py.File(io.checkpoint_path(j.path), "r", locking=False) as c:
                    shaking += float(c["state"].attrs["time"]) > 0
            except Exception:
                pass
        if shaking >= 2:
            break
        time.sleep(0.05)
    else:
        proc.kill()
        raise AssertionError("the sweep did not start two runs in time")
    workers |= _children(proc.pid)
    os.kill(proc.pid, signal.SIGKILL)  # the sweep alone: its workers are not signalled
    proc.wait()
    killed_at = time.monotonic()
    rerun = subprocess.Popen(
        [sys.executable, "-m", "utube.cli", "sweep", str(killed), "--no-progress"],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    while any(_alive(w) for w in workers) and time.monotonic() - killed_at < 10:
        time.sleep(0.1)
    left = [w for w in workers if _alive(w)]
    try:
        assert len(workers) >= 2  # the pool's workers (and multiprocessing's tracker)
        assert not left, f"processes of the killed sweep alive after 10 s: {left}"
        out, err = rerun.communicate(timeout=600)
    finally:
        rerun.kill()
        for w in left:
            os.kill(w, signal.SIGKILL)
    assert rerun.returncode == 0, out + err
    assert "failed" not in out.split("in ")[-1] or ", 0 failed)" in out
    a = (tmp_path / "whole2" / "r_summary.csv").read_bytes()
    b = (tmp_path / "killed2" / "r_summary.csv").read_bytes()
    assert a == b


def test_invalid_and_failing_variants_do_not_stop_the_others(tmp_path, tiny_scene, capsys):
    extra = """
    [variants.typo]
    walls = { model = "gummy" }

    [variants.blows_up]
    integrator = { dt = 0.02, check_stability = false }
    """
    path = _write(tmp_path, tiny_scene, "mixed", duration=2.0, extra=extra)
    assert cli.main(["sweep", str(path), "--no-progress"]) == 1
    out = capsys.readouterr().out
    assert "skipped (invalid scene): variant 'typo': walls.model = 'gummy'" in out
    rows = {r["reading"]: r for r in _rows(tmp_path / "mixed" / "r_summary.csv")}
    assert list(rows) == ["rough", "soft", "typo", "blows_up"]
    for name in ("rough", "soft"):
        assert rows[name]["runs"] == "2" and rows[name]["failed"] == "0"
        assert np.isfinite(float(rows[name]["dy_late_mean"]))
        assert np.isfinite(float(rows[name]["dy_surface_late_mean"]))
    assert rows["typo"]["runs"] == "0" and "walls.model = 'gummy'" in rows["typo"]["error"]
    assert rows["blows_up"]["failed"] == "2"
    assert (
        "left the container" in rows["blows_up"]["error"] or "runaway" in rows["blows_up"]["error"]
    )
    # started again, the failed runs are reported again from their files, not rerun
    assert cli.main(["sweep", str(path), "--no-progress"]) == 1
    assert "6 finished run(s) found" in capsys.readouterr().out


def test_a_changed_reading_is_not_mistaken_for_a_finished_run(tmp_path, tiny_scene):
    path = _write(tmp_path, tiny_scene, "edit", duration=2.0)
    assert cli.main(["sweep", str(path), "--no-progress"]) == 0
    text = path.read_text().replace(
        'walls = { model = "soft" }', 'walls = { model = "soft", mu = 0.1 }'
    )
    path.write_text(text)
    assert cli.main(["sweep", str(path), "--no-progress"]) == 1
    rows = {r["reading"]: r for r in _rows(tmp_path / "edit" / "r_summary.csv")}
    assert rows["rough"]["runs"] == "2"
    assert "holds another run (walls.mu" in rows["soft"]["error"]


def test_longer_duration_extends_finished_runs(tmp_path, tiny_scene):
    short = _write(tmp_path, tiny_scene, "grow", duration=2.0)
    assert cli.main(["sweep", str(short), "--no-progress"]) == 0
    short.write_text(short.read_text().replace("duration = 2.0", "duration = 3.0"))
    assert cli.main(["sweep", str(short), "--no-progress"]) == 0
    whole = _write(tmp_path, tiny_scene, "direct", duration=3.0)
    assert cli.main(["sweep", str(whole), "--no-progress"]) == 0
    a = _rows(tmp_path / "grow" / "r_summary.csv")
    b = _rows(tmp_path / "direct" / "r_summary.csv")
    assert a == b


def test_local_dask_cluster_and_executor_match_the_pool(tmp_path, tiny_scene):
    from concurrent.futures import ThreadPoolExecutor

    from utube.sweeps import run_sweep, summarise

    path = _write(tmp_path, tiny_scene, "pool", duration=2.0)
    assert cli.main(["sweep", str(path), "--no-progress"]) == 0
    spec = load_spec(path)
    pool = (tmp_path / "pool" / "r_summary.csv").read_bytes()

    dask = spec.with_output(str(tmp_path / "dask"))
    assert (
        cli.main(
            [
                "sweep",
                str(path),
                "-o",
                str(tmp_path / "dask"),
                "--local-cluster",
                "1",
                "--no-progress",
            ]
        )
        == 0
    )
    assert (tmp_path / "dask" / "r_summary.csv").read_bytes() == pool
    assert os.path.exists(dask.jobs(files=True)[0].path)

    other = spec.with_output(str(tmp_path / "threads"))
    jobs = other.job_table(files=True)
    with ThreadPoolExecutor(1) as ex:
        results = run_sweep(jobs, executor=ex, progress=False)
    assert summarise(other, jobs, results) == summarise(
        spec,
        spec.job_table(files=True),
        run_sweep(spec.job_table(files=True), progress=False, workers=1),
    )


def test_progress_lines_when_not_a_terminal(tmp_path, tiny_scene, capsys):
    path = _write(tmp_path, tiny_scene, "lines", duration=2.0)
    assert cli.main(["sweep", str(path)]) == 0
    out = capsys.readouterr().out
    assert "[1/4] rough, seed 0: complete, late Delta y = " in out
    assert "[4/4] soft, seed 1:" in out


@pytest.mark.parametrize(
    "body, match",
    [
        ('base = "fig2a"\n[variants."a.b"]\n', "variants"),
        ('base = "fig2a"\n[variants.x]\nwalls = 3\n', "variants.x.walls must be a table"),
        ('base = "fig2a"\n[scene.walls]\nmodel = "gummy"\n[variants.x]\n', r"\[scene\]"),
        ('base = "fig2a"\nparameter = "e_w"\n[variants.x]\n', "parameter and values go together"),
        ('base = "fig2a"\n[variants.x]\nwalls = { model = "gummy" }\n', "no point of the sweep"),
        ('base = "fig2a"\ncheckpoint_wall = 0\n[variants.x]\n', "checkpoint_wall"),
        ('base = "fig2a"\nwindow_time = 1e9\n[variants.x]\n', "window_time"),
    ],
)
def test_variant_file_errors(tmp_path, body, match):
    from utube.scene import SceneError

    p = tmp_path / "bad.toml"
    p.write_text(body)
    with pytest.raises(SceneError, match=match):
        load_spec(p)


def test_slurm_snippet_of_the_docs_builds_its_cluster():
    """docs/sweeps.md's SLURM block, run up to its marker: dask-jobqueue builds the
    cluster object and a job script that asks SLURM for one core per worker (nothing is
    submitted)."""
    import pathlib
    import re

    text = (pathlib.Path(__file__).parents[1] / "docs" / "sweeps.md").read_text()
    block = re.search(r"```python\n# slurm-snippet.*?\n(.*?)```", text, re.S).group(1)
    head = block.split("# --- on the cluster ---")[0]
    scope: dict = {}
    exec(compile(head, "docs/sweeps.md", "exec"), scope)
    cluster = scope["cluster"]
    try:
        script = cluster.job_script()
        assert "#SBATCH" in script and "-p normal" in script and "--cpus-per-task=1" in script
        assert "source ~/venvs/utube/bin/activate" in script
    finally:
        cluster.close()


def test_a_reader_of_the_finished_file_does_not_fail_the_job(tmp_path, tiny_scene, monkeypatch):
    """Another process opens a job's run file (h5py, default locking) right after the
    run has finished, before the sweep adds the run's wall time to it: the job is still
    complete, its result counts the wall time, and a warning says the file lacks it.
    (Before: 'cannot write ...: it is open in another process', the job failed.)"""
    from utube import sweeps as sweep

    readers = []
    real_new_run = io.new_run

    def new_run_then_a_reader(path, *args, **kwargs):
        out = real_new_run(path, *args, **kwargs)
        reader = subprocess.Popen(
            [sys.executable, "-c", _HOLD_OPEN, str(path)], stdout=subprocess.PIPE, text=True
        )
        readers.append(reader)
        assert reader.stdout.readline().strip() == "open"
        return out

    monkeypatch.setattr(io, "new_run", new_run_then_a_reader)
    job = sweep.Job(
        tiny_scene, seed=3, duration=1.0, sample_interval=0.5, path=str(tmp_path / "held.h5")
    )
    try:
        with pytest.warns(RuntimeWarning, match="held.h5: the run's wall time .* was not added"):
            (result,) = sweep.run_jobs([job], workers=1)
    finally:
        for reader in readers:
            reader.kill()
            reader.communicate()
    assert len(readers) == 1
    assert result.status == "complete", result.error
    assert result.wall_time > 0
    assert len(result.series) == 3
    with h5py.File(job.path, "r") as f:  # the reader gone: the file is whole and complete
        assert io.read_status(job.path) == "complete"
        assert sweep.jobs._WALL_ATTR not in f.attrs


_HOLD_OPEN = """
import sys, time, h5py
f = h5py.File(sys.argv[1], "r")
print("open", flush=True)
time.sleep(60)
"""


def test_report_only_summarises_the_finished_runs_and_runs_nothing(tmp_path, tiny_scene, capsys):
    """`--report-only` on a sweep with one run missing and one stopped half-way: the
    summary has the finished runs alone (the complete reading's row as in the whole
    sweep's), the missing run is not started, the stopped one not continued; with
    nothing finished it is a one-line error."""
    path = _write(tmp_path, tiny_scene, "rep", duration=2.0)
    assert cli.main(["sweep", str(path), "--no-progress"]) == 0
    whole = {r["reading"]: r for r in _rows(tmp_path / "rep" / "r_summary.csv")}
    jobs = {(dict(j.tags)["variant"], j.seed): j for j in load_spec(path).jobs(files=True)}
    missing = jobs[("soft", 1)].path
    os.remove(missing)
    stopped = jobs[("soft", 0)].path  # as a run stopped at 1 of its 2 t0 leaves it
    io.new_run(stopped, jobs[("soft", 0)].scene, 0, 1.0, 0.5, overwrite=True)
    before = os.path.getmtime(stopped)
    capsys.readouterr()
    assert cli.main(["sweep", str(path), "--report-only"]) == 0
    out = capsys.readouterr().out
    assert "the report of 2 of 4 run(s)" in out
    rows = {r["reading"]: r for r in _rows(tmp_path / "rep" / "r_summary.csv")}
    assert rows["rough"] == whole["rough"]
    assert set(rows) == {"rough"}  # no finished run of "soft": no row for it
    assert not os.path.exists(missing)
    assert os.path.getmtime(stopped) == before
    for j in jobs.values():
        if os.path.exists(j.path):
            os.remove(j.path)
    assert cli.main(["sweep", str(path), "--report-only"]) == 2
    assert "no finished run in" in capsys.readouterr().err


def test_dry_run_lists_each_reading_s_finished_runs_and_work_left(tmp_path, tiny_scene, capsys):
    """`--dry-run` runs nothing and prints, per reading, the runs finished and the
    grain-steps left: none for a finished reading, one run's N x steps for a missing run."""
    path = _write(tmp_path, tiny_scene, "dry", duration=2.0)
    assert cli.main(["sweep", str(path), "--no-progress"]) == 0
    jobs = {(dict(j.tags)["variant"], j.seed): j for j in load_spec(path).jobs(files=True)}
    os.remove(jobs[("soft", 1)].path)
    capsys.readouterr()
    assert cli.main(["sweep", str(path), "--dry-run"]) == 0
    out = capsys.readouterr().out
    rows = {line.split()[0]: line.split() for line in out.splitlines() if " of " in line}
    with h5py.File(jobs[("rough", 0)].path, "r") as f:
        n = f["particles/all/diameter"].shape[0]  # the same fill in both readings
    assert rows["rough"][1:4] == ["2", "of", "2"] and float(rows["rough"][4]) == 0.0
    assert rows["soft"][1:4] == ["1", "of", "2"]
    steps = round(2.0 / jobs[("soft", 1)].scene.dt)
    assert float(rows["soft"][4]) == pytest.approx(n * steps, rel=5e-3)  # printed to 3 digits
    assert not os.path.exists(jobs[("soft", 1)].path)
