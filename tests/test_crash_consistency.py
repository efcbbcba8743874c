"""A run killed between any two of the writes HDF5 makes to its file leaves a file that
opens and holds a prefix of the run's rows.

Every write to the run file is recorded (through h5py's file-object driver, at the one
place ``utube.io.runfile._open`` opens it); then each prefix of those writes is applied
to the file as it was when it was opened, which is what a SIGKILL right after that write
leaves on disk (the kernel keeps what a killed process wrote, in its order). Changes of
structure are made on a copy renamed onto the path, so a kill sees the copy whole or not
at all: only the writes to the open file itself need checking, and they are all here.
This is exhaustive where ``test_faults.py``'s kills at random moments are a sample.
"""

from __future__ import annotations

import os
import subprocess
import sys

import h5py
import numpy as np
import pytest
from io_scenes import blow_up_scene, small_scene

import utube
from utube import io
from utube.io import files, runfile


class Recorder:
    """A file object for h5py that keeps every write and truncation in order."""

    sessions: list[Recorder] = []

    def __init__(self, path):
        with open(path, "rb") as fh:
            self.start = fh.read()  # the file as it was when it was opened
        self.f = open(path, "r+b")  # noqa: SIM115 - h5py closes it through close()
        self.log: list[tuple[int, bytes | None]] = []
        Recorder.sessions.append(self)

    def read(self, n=-1):
        return self.f.read(n)

    def readinto(self, b):
        return self.f.readinto(b)

    def write(self, b):
        self.log.append((self.f.tell(), bytes(b)))
        return self.f.write(b)

    def truncate(self, n=None):
        n = self.f.tell() if n is None else n
        self.log.append((n, None))
        return self.f.truncate(n)

    def seek(self, offset, whence=0):
        return self.f.seek(offset, whence)

    def tell(self):
        return self.f.tell()

    def flush(self):
        return self.f.flush()

    def close(self):
        self.f.close()

    closed = property(lambda self: self.f.closed)


@pytest.fixture
def recorded(monkeypatch):
    Recorder.sessions = []
    monkeypatch.setattr(runfile, "_open", lambda path: h5py.File(Recorder(path), "a"))
    yield Recorder.sessions
    for rec in Recorder.sessions:  # h5py's driver leaves its file object open
        rec.close()


def _images(sessions):
    """The file after each recorded write: (session, write, bytes)."""
    for s, rec in enumerate(sessions):
        image = bytearray(rec.start)
        for w, (offset, data) in enumerate(rec.log):
            if data is None:
                del image[offset:]
                image.extend(b"\0" * (offset - len(image)))
            else:
                image.extend(b"\0" * (offset + len(data) - len(image)))
                image[offset : offset + len(data)] = data
            yield s, w, bytes(image)


def _check_every_prefix(sessions, final, probe) -> int:
    """Each image opens and holds a prefix of the final file's rows, bit for bit."""
    series = io.read_series(final)
    t, pos, vel = io.read_snapshots(final)
    checked = 0
    for s, w, image in _images(sessions):
        with open(probe, "wb") as fh:
            fh.write(image)
        where = f"after write {w} of session {s}"
        assert io.read_status(probe) in (
            "created",
            "settling",
            "running",
            "interrupted",
            "failed",
            "complete",
        ), where
        got = io.read_series(probe)
        k = len(got)
        assert k <= len(series), where
        for name, col in got.to_dict().items():
            assert col.tobytes() == getattr(series, name)[:k].tobytes(), (where, name)
        gt, gpos, gvel = io.read_snapshots(probe)
        m = len(gt)
        assert m <= len(t), where
        assert gt.tobytes() == t[:m].tobytes(), where
        assert gpos.tobytes() == pos[:m].tobytes() and gvel.tobytes() == vel[:m].tobytes(), where
        checked += 1
    return checked


SCENE = dict(settle={"min_time": 0.5, "max_time": 0.5})


def test_a_kill_after_any_write_of_a_run_leaves_a_prefix_of_it(recorded, tmp_path):
    out = tmp_path / "run.h5"
    io.new_run(out, small_scene(**SCENE), 1, 2.0, 0.05, 0.25, 0.5)
    n = _check_every_prefix(recorded, out, tmp_path / "probe.h5")
    # the run's own writes: rows, counts and statuses rewritten in place, many times
    assert len(recorded) >= 3 and n > 100
    assert io.read_status(out) == "complete"


def test_a_kill_after_any_write_of_a_resumed_and_extended_run_leaves_a_prefix(recorded, tmp_path):
    out = tmp_path / "run.h5"
    io.new_run(out, small_scene(**SCENE), 1, 1.0, 0.05, 0.25, 0.5)
    first = len(recorded)
    io.resume(out, duration=2.5, progress=False)
    n = _check_every_prefix(recorded[first:], out, tmp_path / "probe.h5")
    assert n > 50
    ref = tmp_path / "ref.h5"
    io.new_run(ref, small_scene(**SCENE), 1, 2.5, 0.05, 0.25, 0.5)
    assert io.read_series(out).dy.tobytes() == io.read_series(ref).dy.tobytes()


def test_a_kill_after_any_write_of_a_failing_run_leaves_a_prefix(recorded, tmp_path):
    out = tmp_path / "bad.h5"
    sim = utube.Simulation(blow_up_scene(), seed=0)
    sim.settle()
    with pytest.raises(utube.SimulationError):
        sim.run(4.0, sample_interval=0.008, progress=False, out=out)
    assert io.read_status(out) == "failed"
    assert _check_every_prefix(recorded, out, tmp_path / "probe.h5") > 3


def test_datasets_are_laid_out_for_the_whole_run(tmp_path):
    """A finished run's datasets hold exactly its rows (the plan's count is exact: no
    fill-value tail); an extended one's too."""
    out = tmp_path / "run.h5"
    io.new_run(out, small_scene(**SCENE), 1, 1.03, 0.05, 0.25, 0.5)
    for duration in (None, 1.7):
        if duration is not None:
            io.resume(out, duration=duration, progress=False)
        with h5py.File(out, "r") as f:
            for group in ("observables", "particles/all"):
                rows = int(f[group].attrs["utube_rows"])
                for name, obj in f[group].items():
                    if isinstance(obj, h5py.Group) and "value" in obj:
                        assert obj["step"].shape[0] == obj["value"].shape[0] == rows, name
                        assert np.all(obj["step"][:] >= 0), name
    # samples at 0, 0.05, ..., 1.0, at the first run's end 1.03, then 1.05, ..., 1.7
    assert len(io.read_series(out)) == 21 + 1 + 14


def _as_written_before_the_layout(path) -> None:
    """Rewrite a run file as utube wrote them before its datasets were laid out for the
    whole run: each dataset exactly its rows long, chunks allocated on first write, the
    status a variable-length string."""
    with h5py.File(path, "a") as f:
        f.attrs["utube_status"] = "complete"
        for group in ("observables", "particles/all"):
            rows = int(f[group].attrs["utube_rows"])
            for name in list(f[group]):
                g = f[group][name]
                if not (isinstance(g, h5py.Group) and "value" in g):
                    continue
                for key in ("step", "time", "value"):
                    d = g[key]
                    if key != "value" and name not in ("delta_y", "position"):
                        continue  # links to the first element's
                    data, fill, chunks = d[:rows], d.fillvalue, d.chunks
                    del g[key]
                    g.create_dataset(
                        key,
                        data=data,
                        maxshape=(None,) + data.shape[1:],
                        chunks=chunks,
                        fillvalue=fill,
                    )
            first = "delta_y" if group == "observables" else "position"
            for name in list(f[group]):
                g = f[group][name]
                if isinstance(g, h5py.Group) and "value" in g and name != first:
                    for key in ("step", "time"):
                        del g[key]
                        g[key] = f[group][first][key]


def test_a_file_written_before_the_layout_resumes_with_every_prefix_whole(recorded, tmp_path):
    """Run files written before this layout (the campaign's) resume and extend: the
    resume lays them out on its copy, so the run's writes are in place as for a new
    file, and the result is the bits of a run never stopped."""
    out = tmp_path / "old.h5"
    io.new_run(out, small_scene(**SCENE), 1, 1.0, 0.05, 0.25, 0.5)
    _as_written_before_the_layout(out)
    with h5py.File(out, "r") as f:
        assert f["observables/delta_y/step"].shape[0] == 21
        assert isinstance(f.attrs["utube_status"], str)
    first = len(recorded)
    io.resume(out, duration=2.0, progress=False)
    assert _check_every_prefix(recorded[first:], out, tmp_path / "probe.h5") > 30
    ref = tmp_path / "ref.h5"
    io.new_run(ref, small_scene(**SCENE), 1, 2.0, 0.05, 0.25, 0.5)
    for a, b in zip(io.read_snapshots(out), io.read_snapshots(ref)):
        assert a.tobytes() == b.tobytes()
    assert io.read_series(out).dy.tobytes() == io.read_series(ref).dy.tobytes()


READER = """
import sys, h5py
try:
    f = h5py.File(sys.argv[1], "r")  # HDF5's default: a shared lock while open
except OSError:
    print("refused", flush=True)
else:
    print("open", flush=True)
    sys.stdin.read()  # holds the file until the test lets go
    f.close()
"""


def test_a_reader_when_the_file_appears_does_not_stop_the_run(tmp_path, monkeypatch):
    """A run file reaches its path by a rename (``files.atomic_h5``): when it is new and
    at each change of its structure. Another process opening it right then, with HDF5's
    default locking, must not keep the run from writing it: the run holds the new file
    open before the rename. (CI's SIGINT test, polling the file every 10 ms, once lost
    its run this way: "it is open in another process".)"""
    out = tmp_path / "run.h5"
    readers, refused = [], 0
    replace = os.replace

    def replace_then_read(src, dst, *args, **kwargs):
        nonlocal refused
        replace(src, dst, *args, **kwargs)
        if os.fspath(dst) == os.fspath(out):
            p = subprocess.Popen(
                [sys.executable, "-c", READER, os.fspath(dst)],
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                text=True,
            )
            if p.stdout.readline().strip() == "open":
                readers.append(p)
            else:
                refused += 1
                p.communicate()

    monkeypatch.setattr(files.os, "replace", replace_then_read)
    try:
        io.new_run(out, small_scene(**SCENE), 1, 1.0, 0.05, 0.25, 0.5)
    finally:
        for p in readers:
            p.communicate()
    assert io.read_status(out) == "complete"
    assert not readers and refused >= 2  # created, laid out, ...
