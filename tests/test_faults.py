"""Faults a run meets: a full disk or a file-size limit (before shaking, when the run's
file is laid out, and while shaking), SIGKILL at any moment (settling included),
truncated and corrupt files, inputs that used to pass silently. Every one ends with one
clear line, a file that still opens with only the rows that were written, and a run
that resumes to the bits of one never stopped."""

from __future__ import annotations

import contextlib
import os
import random
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from io_scenes import small_scene

import utube
from utube import cli, io

LIMITED = r"""
import resource, signal, sys
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)   # the write then fails with EFBIG
lim = int(sys.argv[1])
resource.setrlimit(resource.RLIMIT_FSIZE, (lim, lim))
from utube.cli import main
sys.exit(main(sys.argv[2:]))
"""


def _env():
    return dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))


def _bits(a) -> bytes:
    return np.ascontiguousarray(a).tobytes()


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("faults") / "s.toml"
    small_scene(
        output={"duration": 30.0, "sample_interval": 0.1, "snapshot_interval": 1.0}
    ).to_toml(path)
    return path


@pytest.fixture(scope="module")
def reference(scene_file, tmp_path_factory):
    out = tmp_path_factory.mktemp("ref") / "ref.h5"
    assert cli.main(["run", str(scene_file), "-o", str(out), "--no-progress"]) == 0
    return out


def _same_run(path, reference) -> None:
    a, b = io.read_series(path), io.read_series(reference)
    assert len(a) == len(b)
    for name, col in b.to_dict().items():
        assert _bits(getattr(a, name)) == _bits(col), name
    for x, y in zip(io.read_snapshots(path), io.read_snapshots(reference)):
        assert _bits(x) == _bits(y)
    assert io.read_status(path) == "complete"


LONG = ["--duration", "150"]  # a file of about 0.55 MB, laid out whole before shaking


@pytest.fixture(scope="module")
def reference150(scene_file, tmp_path_factory):
    out = tmp_path_factory.mktemp("ref150") / "ref150.h5"
    assert cli.main(["run", str(scene_file), "-o", str(out), "--no-progress"] + LONG) == 0
    return out


def _check_stopped_cleanly(out, proc, shaken: bool) -> None:
    """One line naming the file, exit 2, a file that opens and says write-failed;
    ``shaken``: it stopped while shaking, with rows and a whole checkpoint, else before
    (the file could not be laid out), with none."""
    err = proc.stderr.strip()
    assert proc.returncode == 2, (proc.returncode, err)
    assert err.count("\n") == 0 and "Traceback" not in err and "Exception ignored" not in err, err
    assert err.startswith(f"utube run: error: cannot write {out}"), err
    series = io.read_series(out)  # the file opens ...
    assert io.read_status(out) == "write-failed"
    t, pos, vel = io.read_snapshots(out)  # ... with only rows that were written
    if not shaken:
        assert len(series) == 0 and len(t) == 0
        return
    assert len(series) > 10 and np.all(np.diff(series.t) > 0) and np.all(np.isfinite(series.dy))
    assert len(t) >= 1 and np.all(np.isfinite(pos)) and np.all(np.isfinite(vel))
    assert utube.Simulation.load_checkpoint(out).t <= series.t[-1]  # the checkpoint is whole


def _argv(prefix, out, scene_file, extra=()):
    """A child `utube run` of the long run (``prefix``: how it is started)."""
    return prefix + ["run", str(scene_file), "-o", str(out), "--no-progress", *LONG, *extra]


def _run_child(argv):
    return subprocess.run(argv, capture_output=True, text=True, env=_env(), timeout=300)


def test_a_file_size_limit_stops_the_run_before_shaking_and_it_resumes(
    scene_file, reference150, tmp_path
):
    """RLIMIT_FSIZE in a child (EFBIG) below what the run's file needs: the file is laid
    out whole once settled, so the run stops there, before shaking, with one line naming
    the file and the cause, exit 2, no traceback; the file opens and says write-failed;
    resumed once the limit is gone, the run is the uninterrupted one bit for bit."""
    out = tmp_path / "run.h5"
    proc = _run_child(_argv([sys.executable, "-c", LIMITED, "1500000"], out, scene_file))
    _check_stopped_cleanly(out, proc, shaken=False)
    assert "File too large" in proc.stderr and "EFBIG" in proc.stderr
    assert cli.main(["run", "--resume", str(out), "--no-progress"]) == 0
    _same_run(out, reference150)


def _tmpfs(path, size) -> bool:
    os.makedirs(path, exist_ok=True)
    return (
        subprocess.run(
            ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)], capture_output=True
        ).returncode
        == 0
    )


@contextlib.contextmanager
def _tiny_disk(tmp_path):
    """An 8 MB tmpfs; where it cannot be mounted (not root, or no mount allowed) the
    test is skipped with the reason (the file-size limit test covers the same path)."""
    mnt = tmp_path / "tiny"
    if os.geteuid() != 0:
        pytest.skip("a full disk needs a tmpfs mount: not root")
    if not _tmpfs(mnt, "8m"):
        pytest.skip("a full disk needs a tmpfs mount: mount -t tmpfs was refused")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", str(mnt)], capture_output=True)


def _fill(mnt, leave: int) -> None:
    st = os.statvfs(mnt)
    with open(mnt / "filler", "wb") as fh:
        fh.write(b"\0" * max(0, st.f_bavail * st.f_frsize - leave))


def test_a_full_disk_stops_the_run_before_shaking_and_it_resumes(
    scene_file, reference150, tmp_path
):
    """A disk with 1.5 MB left, less than the run's file needs with its margin: the
    same clean stop before shaking (ENOSPC); resumed once the filler is gone, the
    uninterrupted run's bits."""
    with _tiny_disk(tmp_path) as mnt:
        _fill(mnt, 1_500_000)
        out = mnt / "run.h5"
        proc = _run_child(_argv([sys.executable, "-m", "utube.cli"], out, scene_file))
        _check_stopped_cleanly(out, proc, shaken=False)
        assert "No space left on device" in proc.stderr and "ENOSPC" in proc.stderr
        os.unlink(mnt / "filler")
        assert cli.main(["run", "--resume", str(out), "--no-progress"]) == 0
        _same_run(out, reference150)


def test_a_disk_that_fills_while_shaking_stops_the_run_cleanly_and_it_resumes(
    scene_file, reference150, tmp_path
):
    """The disk fills up while the run shakes (the run frozen with SIGSTOP once its file
    holds rows, the disk filled, the run let go): the run file needs no more room, the
    next checkpoint does, and the run stops there, cleanly, with its rows; resumed once
    there is room, the uninterrupted run's bits."""
    with _tiny_disk(tmp_path) as mnt:
        out = mnt / "run.h5"
        argv = _argv(
            [sys.executable, "-m", "utube.cli"], out, scene_file, ["--checkpoint-every", "5"]
        )
        proc = subprocess.Popen(
            argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env()
        )
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            if out.exists() and len(io.read_series(out)) > 10:
                break
            time.sleep(0.01)
        proc.send_signal(signal.SIGSTOP)
        _fill(mnt, 0)
        proc.send_signal(signal.SIGCONT)
        _, err = proc.communicate(timeout=300)
        _check_stopped_cleanly(
            out, subprocess.CompletedProcess(argv, proc.returncode, "", err), shaken=True
        )
        assert "No space left on device" in err and "ENOSPC" in err
        os.unlink(mnt / "filler")
        assert cli.main(["run", "--resume", str(out), "--no-progress"]) == 0
        _same_run(out, reference150)


# ---- SIGKILL at random moments, settling included ---------------------------------------
KILL_SCENE = dict(
    settle={"min_time": 10.0, "max_time": 10.0},  # a settling worth hitting
    output={"duration": 8.0, "sample_interval": 0.1, "snapshot_interval": 0.5},
)


def test_sigkill_at_random_moments_every_file_opens_and_resumes_exactly(tmp_path):
    """20 kills at random moments of `utube run` (while settling, while shaking, inside
    a flush or a checkpoint): every file that exists opens, and every resume gives the
    bits of the uninterrupted run."""
    scene = tmp_path / "k.toml"
    small_scene(**KILL_SCENE).to_toml(scene)
    ref = tmp_path / "ref.h5"
    argv = ["run", str(scene), "--checkpoint-every", "1.0", "--no-progress"]
    t0 = time.monotonic()
    assert cli.main(argv + ["-o", str(ref)]) == 0
    span = time.monotonic() - t0
    rng = random.Random(1)
    outcomes = {"settling": 0, "shaking": 0, "no file": 0}
    for k in range(20):
        out = tmp_path / f"kill{k}.h5"
        proc = subprocess.Popen(
            [sys.executable, "-m", "utube.cli"] + argv + ["-o", str(out)],
            env=_env(),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        proc.stdout.readline()  # the first line: the engine is built, settling begins
        time.sleep(rng.uniform(0.0, 1.1 * span))
        proc.kill()
        proc.communicate()
        if not out.exists():
            outcomes["no file"] += 1
            continue
        status = io.read_status(out)  # opens
        outcomes["settling" if status in ("created", "settling") else "shaking"] += 1
        assert cli.main(["run", "--resume", str(out), "--no-progress"]) == 0, status
        _same_run(out, ref)
    assert outcomes["settling"] >= 2 and outcomes["shaking"] >= 5, outcomes


# ---- damaged files ----------------------------------------------------------------------
def _damaged(reference, tmp_path, how: str):
    out = tmp_path / f"{how}.h5"
    shutil.copy(reference, out)
    shutil.copy(io.checkpoint_path(reference), io.checkpoint_path(out))
    target = io.checkpoint_path(out) if how == "checkpoint" else out
    size = os.path.getsize(target)
    with open(target, "r+b") as fh:
        if how in ("truncated", "checkpoint"):
            fh.truncate(size // 2)
        else:
            rng = random.Random(0)
            for off in range(2048, size, 4096):
                fh.seek(off)
                fh.write(bytes(rng.randrange(256) for _ in range(64)))
    return out


@pytest.mark.parametrize("how, word", [("truncated", "truncated"), ("corrupt", "corrupt")])
def test_damaged_run_files_are_reported_as_such(reference, tmp_path, how, word):
    out = _damaged(reference, tmp_path, how)
    for read in (
        io.read_series,
        io.read_snapshots,
        io.read_status,
        io.read_scene,
        lambda p: io.resume(p, progress=False),
    ):
        with pytest.raises(io.RunFileError, match=word) as e:
            read(out)
        assert "another process" not in str(e.value)


def test_a_truncated_checkpoint_is_reported_as_such(reference, tmp_path, capsys):
    out = _damaged(reference, tmp_path, "checkpoint")
    with pytest.raises(io.RunFileError, match="truncated"):
        utube.Simulation.load_checkpoint(io.checkpoint_path(out))
    assert cli.main(["run", "--resume", str(out), "--duration", "40", "--no-progress"]) == 2
    assert "truncated" in capsys.readouterr().err


def test_a_locked_file_is_reported_as_open_elsewhere(reference, tmp_path):
    out = tmp_path / "busy.h5"
    shutil.copy(reference, out)
    shutil.copy(io.checkpoint_path(reference), io.checkpoint_path(out))
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys, time, h5py\n"
            "f = h5py.File(sys.argv[1], 'a'); print('held', flush=True)\n"
            "time.sleep(60)",
            str(out),
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(io.RunFileError, match="open in another process"):
            io.resume(out, duration=40.0, progress=False)
    finally:
        holder.kill()
        holder.communicate()


# ---- inputs that used to pass silently ---------------------------------------------------
def test_a_sine_drive_with_zero_frequency_or_amplitude_is_an_error():
    for field in ("omega", "amplitude"):
        with pytest.raises(utube.SceneError, match=rf"drive.{field} = 0.0 .*waveform = 'none'"):
            utube.scenes.paper("fig2a").replace(drive={field: 0.0})
    assert (
        not utube.scenes.paper("fig2a")
        .replace(drive={"waveform": "none", "omega": 0.0})
        .drive.enabled
    )


@pytest.mark.parametrize(
    "args, match",
    [
        ((float("inf"),), r"duration = inf is invalid: must be a finite number"),
        (("10",), r"duration = '10' is invalid: must be a number"),
        ((-1.0,), r"duration = -1.0 is invalid: must be >= 0"),
        ((1.0, 0.0), r"sample_interval = 0.0 is invalid: must be > 0"),
        ((1.0, float("nan")), r"sample_interval = nan is invalid: must be a finite number"),
        ((1.00005,), r"duration = 1.00005 is not a whole number of time steps"),
    ],
)
def test_run_durations_are_checked_with_their_name(args, match):
    sim = utube.Simulation(small_scene(), seed=0)
    with pytest.raises(ValueError, match=match):
        sim.run(*args, progress=False)
    assert sim.step_count == 0  # before any work


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"max_time": -1}, r"max_time = -1 is invalid: must be a finite number > 0"),
        ({"max_time": float("inf")}, r"max_time = inf is invalid"),
        ({"ke_per_grain": 0.0}, r"ke_per_grain = 0.0 is invalid"),
    ],
)
def test_settle_arguments_are_checked(kwargs, match):
    sim = utube.Simulation(small_scene(), seed=0)
    with pytest.raises(ValueError, match=match):
        sim.settle(**kwargs)
    assert sim.step_count == 0


def test_step_counts_are_checked():
    sim = utube.Simulation(small_scene(), seed=0)
    for bad in (-1, 2.5, "3", True):
        with pytest.raises(ValueError, match="n = "):
            sim.step(bad)


def test_second_ctrl_c_leaves_a_readable_file(scene_file, tmp_path):
    """SIGINT twice in a row: the first asks for a clean stop, the second interrupts at
    once; the file still opens and resumes."""
    out = tmp_path / "int.h5"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "utube.cli",
            "run",
            str(scene_file),
            "-o",
            str(out),
            "--duration",
            "300",
            "--no-progress",
        ],
        env=_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        with contextlib.suppress(Exception):
            if len(io.read_series(out)) > 20:
                break
        time.sleep(0.02)
    proc.send_signal(signal.SIGINT)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode in (130, 128 + signal.SIGINT), err
    assert "Traceback" not in err
    assert io.read_status(out) in ("interrupted", "running")
    assert len(io.read_series(out)) > 0
    assert cli.main(["run", "--resume", str(out), "--no-progress"]) == 0


def test_replacing_a_text_file_is_all_or_nothing(tmp_path):
    """The sweep's csv files are written beside their path and renamed: an error half
    way leaves the old file whole and no temporary."""
    from utube.io import files

    path = tmp_path / "summary.csv"
    path.write_text("old\n")
    with pytest.raises(RuntimeError), files.replacing(path) as fh:
        fh.write("new, half written")
        raise RuntimeError("killed")
    assert path.read_text() == "old\n" and os.listdir(tmp_path) == ["summary.csv"]
    with files.replacing(path) as fh:
        fh.write("new\n")
    assert path.read_text() == "new\n" and os.listdir(tmp_path) == ["summary.csv"]
