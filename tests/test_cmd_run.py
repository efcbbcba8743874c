"""`utube run`: killed, interrupted and resumed runs, failures and bad input."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest
from io_scenes import blow_up_scene, small_scene

from utube import io
from utube.cli import main

# Long enough (a few seconds of wall time) to be stopped in the middle, with
# checkpoints every 40 t0 in between.
DURATION = "150"
CKPT_EVERY = "40"


def _bits(a) -> bytes:
    return np.ascontiguousarray(a).tobytes()


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("scene") / "small.toml"
    small_scene(
        output={"duration": 4.0, "sample_interval": 0.5, "snapshot_interval": 10.0}
    ).to_toml(path)
    return path


@pytest.fixture(scope="module")
def reference(scene_file, tmp_path_factory):
    """An uninterrupted run of the scene the stopped runs are compared with."""
    out = tmp_path_factory.mktemp("ref") / "ref.h5"
    assert main(_run_args(scene_file, out)) == 0
    return out


def _run_args(scene_file, out) -> list[str]:
    """The `utube run` arguments of the reference and of the stopped runs."""
    return [
        "run",
        str(scene_file),
        "-o",
        str(out),
        "--duration",
        DURATION,
        "--seed",
        "7",
        "--checkpoint-every",
        CKPT_EVERY,
        "--no-progress",
    ]


def _start(scene_file, out) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "utube.cli", *_run_args(scene_file, out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _checkpoint_time(out) -> float:
    try:
        with h5py.File(io.checkpoint_path(out), "r") as f:
            return float(f["state"].attrs["time"])
    except (OSError, KeyError):
        return -1.0


def _flushed_time(out) -> float:
    try:
        s = io.read_series(out)  # reads the running file as of its last flush
        return float(s.t[-1]) if len(s) else -1.0
    except (OSError, KeyError, ValueError):
        return -1.0


def _wait_until(proc, cond, what, timeout=60.0) -> None:
    end = time.monotonic() + timeout
    while not cond():
        if proc.poll() is not None:
            err = proc.communicate()[1]  # also closes the pipes, which a failure leaks
            pytest.fail(f"the run ended (rc {proc.returncode}) before {what}: {err}")
        if time.monotonic() > end:
            proc.kill()
            proc.communicate()
            pytest.fail(f"timed out waiting for {what}")
        time.sleep(0.01)


def _freeze(proc) -> None:
    """SIGSTOP the run and wait until it is stopped, so that what it left on disk
    can be looked at without a race."""
    proc.send_signal(signal.SIGSTOP)
    pid, status = os.waitpid(proc.pid, os.WUNTRACED)
    if not os.WIFSTOPPED(status):
        pytest.fail(f"the run ended (wait status {status}) before it could be stopped")


def _kill_with_rows_after_its_checkpoint(proc, out, timeout=60.0) -> None:
    """SIGKILL the run at a moment when its file holds rows written after its last
    checkpoint (past the one at t = 40), the case a resume must cut back."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        _freeze(proc)
        ckpt, flushed = _checkpoint_time(out), _flushed_time(out)
        if ckpt >= 40.0 and flushed > ckpt:
            proc.kill()
            proc.communicate()  # reaps it and closes its pipes
            return
        proc.send_signal(signal.SIGCONT)
        time.sleep(0.02)
    proc.kill()
    proc.communicate()
    pytest.fail("timed out waiting for rows after a checkpoint")


def _assert_same_run(path, reference) -> None:
    a, b = io.read_series(reference), io.read_series(path)
    assert len(a) == len(b) == int(float(DURATION) / 0.5) + 1
    for name, col in a.to_dict().items():
        assert _bits(getattr(b, name)) == _bits(col), name
    ta, pa, va = io.read_snapshots(reference)
    tb, pb, vb = io.read_snapshots(path)
    assert _bits(ta) == _bits(tb) and _bits(pa) == _bits(pb) and _bits(va) == _bits(vb)
    with (
        h5py.File(io.checkpoint_path(reference), "r") as fa,
        h5py.File(io.checkpoint_path(path), "r") as fb,
    ):
        for name in ("position", "velocity", "force", "reference_position"):
            assert _bits(fa["state"][name][()]) == _bits(fb["state"][name][()]), name
    assert io.read_status(path) == "complete"


def test_sigkill_then_resume_equals_an_uninterrupted_run(scene_file, reference, tmp_path):
    out = tmp_path / "killed.h5"
    proc = _start(scene_file, out)
    _wait_until(proc, lambda: _checkpoint_time(out) >= 0.0, "the first checkpoint")
    _kill_with_rows_after_its_checkpoint(proc, out)
    assert proc.returncode == -signal.SIGKILL

    # The killed file opens as it is, with plain h5py: its datasets are laid out for the
    # whole run, the rows counted in utube_rows are a consistent, monotone series, and
    # the rest still hold the fill value.
    with h5py.File(out, "r") as f:
        assert f.attrs["utube_status"] == b"running"  # fixed-length: rewritten in place
        obs = f["observables"]
        n = int(obs.attrs["utube_rows"])
        steps = obs["delta_y/step"][:]
        times = obs["delta_y/time"][:]
        values = {name: obs[name]["value"][:] for name in ("delta_y", "n_left", "kinetic_energy")}
    assert len(steps) == len(io.read_series(reference)) > n > 1
    assert np.all(np.diff(steps[:n]) > 0) and np.all(np.diff(times[:n]) > 0)
    assert np.all(steps[n:] == -1) and np.all(np.isnan(times[n:]))
    assert np.all(np.isnan(values["delta_y"][n:])) and np.all(values["n_left"][n:] == -1)
    killed = io.read_series(out)
    ckpt_t = _checkpoint_time(out)
    assert np.all(np.diff(killed.t) > 0) and np.all(np.isfinite(killed.dy))
    assert killed.t[-1] > ckpt_t  # rows after the checkpoint, to be redone
    ref = io.read_series(reference)
    k = len(killed)
    assert _bits(killed.dy) == _bits(ref.dy[:k])

    res = subprocess.run(
        [sys.executable, "-m", "utube.cli", "run", "--resume", str(out), "--no-progress"],
        capture_output=True,
        text=True,
    )
    assert res.returncode == 0, res.stderr
    _assert_same_run(out, reference)


def test_sigint_stops_with_a_checkpoint_and_resumes(scene_file, reference, tmp_path):
    out = tmp_path / "stopped.h5"
    proc = _start(scene_file, out)
    _wait_until(proc, lambda: _flushed_time(out) > 50.0, "rows past t = 50")
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert "interrupted at t = " in stdout and f"--resume {out}" in stdout
    assert "Traceback" not in stderr
    assert io.read_status(out) == "interrupted"
    stop_t = _checkpoint_time(out)
    assert stop_t > 50.0 and io.read_series(out).t[-1] <= stop_t

    assert main(["run", "--resume", str(out), "--no-progress"]) == 0
    _assert_same_run(out, reference)


def test_blow_up_exits_with_the_step_time_and_grains(tmp_path, capsys):
    scene = tmp_path / "bad.toml"
    blow_up_scene().to_toml(scene)
    out = tmp_path / "bad.h5"
    assert main(["run", str(scene), "-o", str(out), "--no-progress"]) == 3
    err = capsys.readouterr().err.strip()
    assert "\n" not in err
    assert err.startswith("utube run: simulation failed: runaway overlap at step ")
    assert "(t = " in err and "grains " in err and "integrator.max_overlap" in err
    series = io.read_series(out)
    assert len(series) >= 2 and np.all(np.diff(series.t) > 0)
    assert f"holds the run up to t = {series.t[-1]:.6g} t0" in err
    assert io.read_status(out) == "failed"
    with h5py.File(out, "r") as f:
        assert f["failure/position"].shape[1] == 2

    assert main(["run", "--resume", str(out)]) == 2
    assert "resuming would repeat the failure" in capsys.readouterr().err


def _one_line_error(capsys, argv, *needles, code=2) -> str:
    assert main(argv) == code
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert err.count("\n") == 0 and "Traceback" not in err, err
    assert err.startswith("utube run: error: "), err
    for needle in needles:
        assert needle in err, err
    return err


def test_bad_scene_files(tmp_path, capsys):
    out = str(tmp_path / "out.h5")
    _one_line_error(
        capsys, ["run", str(tmp_path / "none.toml"), "-o", out], "none.toml does not exist"
    )
    broken = tmp_path / "broken.toml"
    broken.write_text("[contact]\nk_n = \n")
    _one_line_error(capsys, ["run", str(broken), "-o", out], "broken.toml", "not valid TOML")
    unknown = tmp_path / "unknown.toml"
    unknown.write_text("[contact]\nk_nn = 3.0\n")
    _one_line_error(capsys, ["run", str(unknown), "-o", out], "contact.k_nn", "unknown key")
    bad = tmp_path / "bad.toml"
    bad.write_text("[contact]\nk_n = -5.0\n")
    _one_line_error(capsys, ["run", str(bad), "-o", out], "contact.k_n = -5.0", "must be > 0")
    # Nothing was started for any of them.
    assert not os.path.exists(out)


def test_bad_arguments(scene_file, tmp_path, capsys):
    out = str(tmp_path / "out.h5")
    _one_line_error(
        capsys,
        ["run", str(scene_file), "-o", out, "--duration", "1.00005"],
        "--duration = 1.00005",
        "not a whole number of time steps",
    )
    _one_line_error(
        capsys, ["run", str(scene_file), "-o", out, "--duration", "-1"], "--duration -1 is invalid"
    )
    _one_line_error(
        capsys,
        ["run", str(scene_file), "-o", out, "--checkpoint-every", "0"],
        "--checkpoint-every 0 is invalid",
    )
    _one_line_error(capsys, ["run", str(scene_file), "-o", out, "--seed", "-3"], "--seed -3")
    _one_line_error(capsys, ["run", str(scene_file)], "-o RUN.h5")
    assert not os.path.exists(out)


def test_output_not_writable(scene_file, tmp_path, capsys):
    scene = str(scene_file)
    _one_line_error(
        capsys, ["run", scene, "-o", str(tmp_path / "no" / "dir" / "r.h5")], "does not exist"
    )
    _one_line_error(capsys, ["run", scene, "-o", str(tmp_path)], "is a directory")
    plain = tmp_path / "file.txt"
    plain.write_text("x")
    _one_line_error(capsys, ["run", scene, "-o", str(plain / "r.h5")], "is not a directory")
    existing = tmp_path / "exists.h5"
    existing.write_bytes(b"precious")
    _one_line_error(capsys, ["run", scene, "-o", str(existing)], "already exists", "--overwrite")
    assert existing.read_bytes() == b"precious"


def test_resume_of_the_wrong_file(scene_file, reference, tmp_path, capsys):
    other = tmp_path / "other.toml"
    small_scene(
        contact={"k_n": 10000.0},
        output={"duration": 4.0, "sample_interval": 0.5, "snapshot_interval": 10.0},
    ).to_toml(other)
    _one_line_error(
        capsys,
        ["run", str(other), "--resume", str(reference)],
        "another scene",
        "contact.k_n = 20000.0 in the file, 10000.0 given",
    )
    _one_line_error(capsys, ["run", "--resume", str(reference), "--seed", "8"], "seed 7, not 8")
    plain = tmp_path / "plain.h5"
    with h5py.File(plain, "w") as f:
        f["x"] = 1
    _one_line_error(capsys, ["run", "--resume", str(plain)], "not a utube run file")
    _one_line_error(capsys, ["run", "--resume", str(scene_file)], "not an HDF5 file")
    _one_line_error(capsys, ["run", "--resume", str(tmp_path / "gone.h5")], "does not exist")
    _one_line_error(
        capsys,
        ["run", "--resume", str(reference), "-o", str(tmp_path / "x.h5")],
        "a run continues in its own file",
    )
    # A finished run resumed to its own length has nothing to do and is left alone.
    before = reference.read_bytes()
    assert main(["run", "--resume", str(reference), "--no-progress"]) == 0
    assert reference.read_bytes() == before


def test_a_refused_resume_never_says_resuming(reference, capsys):
    """The checks of --resume come before any word of resuming: a wrong seed is refused
    in one line with nothing on stdout."""
    assert main(["run", "--resume", str(reference), "--seed", "3", "--no-progress"]) == 2
    captured = capsys.readouterr()
    assert "resuming" not in captured.out and captured.out == ""
    assert "seed 7, not 3" in captured.err and captured.err.count("\n") == 1


def test_resuming_a_finished_run_says_it_is_finished(reference, capsys):
    before = reference.read_bytes()
    assert main(["run", "--resume", str(reference), "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "resuming" not in out and "done:" not in out
    assert f"utube run: {reference} is finished (t = {DURATION} t0, its whole duration)" in out
    assert "a longer --duration extends it" in out
    assert reference.read_bytes() == before


def test_missing_sweep_and_scene_files_are_one_line_errors(tmp_path, capsys, monkeypatch):
    """No raw "[Errno 2] No such file or directory" from `utube sweep` or `utube scenes`."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "dir.toml").mkdir()
    for argv, said in (
        (["sweep", "nosuch.toml"], "utube sweep: error: sweep file nosuch.toml does not exist"),
        (["scenes", "nosuch.toml"], "utube scenes: error: scene file nosuch.toml does not exist"),
        (["sweep", "dir.toml"], "utube sweep: error: sweep file dir.toml is a folder"),
        (["scenes", "dir.toml"], "utube scenes: error: scene file dir.toml is a folder"),
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.startswith(said) and err.count("\n") == 1 and "Errno" not in err, err


def test_an_os_error_on_a_file_reads_as_the_path_and_what():
    from utube.cli import _said

    assert _said(FileNotFoundError(2, "No such file or directory", "a.toml")) == (
        "a.toml: no such file or folder"
    )
    assert _said(PermissionError(13, "Permission denied", "b")) == "b: permission denied"
    assert _said(FileNotFoundError("a message of its own")) == "a message of its own"


def test_a_long_run_without_a_terminal_says_so_once_and_logs_its_end(
    scene_file, tmp_path, capsys, monkeypatch
):
    """No terminal (stderr captured), progress on: a run expected to take long says so
    in one line with the expected duration once its pace is known, and says when it
    ends; a short one prints neither. Through `utube run` and `Simulation.run`."""
    from utube import Scene, Simulation
    from utube.writers import ProgressWriter

    sim = Simulation(Scene.from_toml(scene_file), seed=0)
    sim.run(2.0, sample_interval=0.5)  # short: silent
    assert capsys.readouterr().err == ""
    monkeypatch.setattr(ProgressWriter, "LOG_AFTER", 0.0)
    monkeypatch.setattr(ProgressWriter, "LONG", 0.0)  # every run counts as long
    sim.run(2.0, sample_interval=0.5)
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2, err
    assert err[0].startswith(
        f"utube: shaking 2 t0 ({sim.n_grains} grains), expected to take about "
    )
    assert err[1].startswith("utube: complete at t = 4 t0 after ")
    assert main(["run", str(scene_file), "-o", str(tmp_path / "r.h5"), "--duration", "2"]) == 0
    err = capsys.readouterr().err
    assert err.count("expected to take about") == 1 and err.count("complete at t = 2 t0") == 1
