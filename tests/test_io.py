"""Run files and checkpoints through the Python API (utube.io, docs/output.md)."""

from __future__ import annotations

import glob
import os

import h5py
import numpy as np
import pytest
from io_scenes import blow_up_scene, small_scene

import utube
from utube import io


def _bits(a) -> bytes:
    return np.ascontiguousarray(a).tobytes()


def _state(sim) -> tuple:
    return (_bits(sim.positions), _bits(sim.velocities), _bits(sim.forces), sim.step_count, sim.t)


@pytest.fixture(scope="module")
def settled():
    """(scene, simulation) of a settled bed, shared by the tests that shake it
    (each works on its own copy, ``_fresh_copy``)."""
    scene = small_scene()
    sim = utube.Simulation(scene, seed=3)
    sim.settle()
    return scene, sim


def _fresh_copy(settled, tmp_path):
    scene, sim = settled
    path = tmp_path / "settled.ckpt"
    sim.save_checkpoint(path)
    return utube.Simulation.load_checkpoint(path)


def test_checkpoint_round_trip_is_bit_identical(settled, tmp_path):
    whole = _fresh_copy(settled, tmp_path)
    whole.run(4.0, progress=False)

    half = _fresh_copy(settled, tmp_path)
    half.run(2.0, progress=False)
    half.save_checkpoint(tmp_path / "half.ckpt")
    resumed = utube.Simulation.load_checkpoint(tmp_path / "half.ckpt")
    assert resumed.t == half.t and resumed.step_count == half.step_count
    assert _state(resumed) == _state(half)
    resumed.run(2.0, progress=False)
    # The second half is shaken and hits the rough walls: forces carried over and
    # the random stream keyed by (seed, step) both matter.
    assert resumed.diagnostics().wall_collisions > 0
    assert _state(resumed) == _state(whole)


def test_positions_and_velocities_alone_do_not_resume_exactly(settled, tmp_path):
    """Why the checkpoint carries forces and the neighbour list's reference
    positions: rebuilt from positions and velocities, the forces of the first step
    see another velocity and the run drifts away in the last bits."""
    whole = _fresh_copy(settled, tmp_path)
    whole.run(2.0, progress=False)
    half = _fresh_copy(settled, tmp_path)
    half.run(1.0, progress=False)
    naive = utube.Simulation(
        half.scene,
        seed=half.seed,
        positions=half.positions,
        velocities=half.velocities,
        diameters=half.diameters,
    )
    naive.step(whole.step_count - half.step_count)
    assert _bits(naive.positions) != _bits(whole.positions)


def test_checkpoint_before_the_first_step(tmp_path):
    scene = small_scene()
    a = utube.Simulation(scene, seed=5)
    a.save_checkpoint(tmp_path / "fresh.ckpt")
    b = utube.Simulation.load_checkpoint(tmp_path / "fresh.ckpt")
    a.step(3000)
    b.step(3000)
    assert _state(a) == _state(b)


def test_checkpoint_after_writing_into_the_views(settled, tmp_path):
    """A write through sim.positions makes the next step start afresh; the
    checkpoint must carry that fresh start, not the forces of before the write."""
    a = _fresh_copy(settled, tmp_path)
    a.run(0.5, progress=False)
    a.velocities[:, 1] += 0.25
    a.save_checkpoint(tmp_path / "edited.ckpt")
    b = utube.Simulation.load_checkpoint(tmp_path / "edited.ckpt")
    a.step(5000)
    b.step(5000)
    assert _state(a) == _state(b)


def test_checkpoint_carries_scene_seed_and_version(settled, tmp_path):
    scene, sim = settled
    path = tmp_path / "c.ckpt"
    sim.save_checkpoint(path)
    got_scene, got_seed = io.read_scene(path)
    assert got_scene == scene and got_seed == 3
    with h5py.File(path, "r") as f:
        assert f.attrs["utube_format"] == io.CHECKPOINT_FORMAT
        assert f["parameters"].attrs["utube_version"] == utube.__version__
        assert f["parameters"].attrs["git_revision"] == io.git_revision()
        assert utube.Scene.from_toml(f["parameters"].attrs["scene_toml"]) == scene
        assert f["parameters/scene/contact"].attrs["k_n"] == scene.contact.k_n


def test_checkpoint_write_is_atomic(settled, tmp_path, monkeypatch):
    scene, sim = settled
    path = tmp_path / "c.ckpt"
    sim.save_checkpoint(path)
    before = path.read_bytes()

    def broken(*args, **kwargs):
        raise OSError("disk full (simulated)")

    monkeypatch.setattr(utube.io.files, "write_parameters", broken)
    with pytest.raises(OSError, match="simulated"):
        sim.save_checkpoint(path)
    assert path.read_bytes() == before  # the old checkpoint is untouched
    assert glob.glob(str(tmp_path / ".*.tmp")) == []  # and no debris is left


def test_run_to_file_gives_the_run_without_file(settled, tmp_path):
    a = _fresh_copy(settled, tmp_path)
    b = _fresh_copy(settled, tmp_path)
    mem = a.run(3.0, sample_interval=0.1, progress=False)
    out = tmp_path / "run.h5"
    ret = b.run(3.0, sample_interval=0.1, progress=False, out=out)
    disk = io.read_series(out)
    for s in (ret, disk):
        for name, col in mem.to_dict().items():
            assert _bits(getattr(s, name)) == _bits(col), name
    assert _state(a) == _state(b)
    assert len(disk) == 31 and np.all(np.diff(disk.t) > 0)
    # Without a snapshot interval the first and the last state are kept.
    t, pos, vel = io.read_snapshots(out)
    assert pos.shape == (2, b.n_grains, 2) and vel.shape == pos.shape
    assert t[0] == 0.0 and t[-1] == b.t
    assert _bits(pos[-1]) == _bits(b.positions) and _bits(vel[-1]) == _bits(b.velocities)
    assert io.read_status(out) == "complete"
    assert io.read_scene(out) == (b.scene, b.seed)


def test_run_file_layout(settled, tmp_path):
    sim = _fresh_copy(settled, tmp_path)
    out = tmp_path / "run.h5"
    io.run_to_file(sim, 1.0, 0.1, False, out, snapshot_interval=0.25)
    with h5py.File(out, "r") as f:
        assert list(f["h5md"].attrs["version"]) == [1, 1]
        assert f["h5md/creator"].attrs["name"] == "utube"
        assert f["h5md/creator"].attrs["version"] == utube.__version__
        assert f.attrs["utube_format"] == io.RUN_FORMAT
        p = f["parameters"]
        assert p.attrs["utube_version"] == utube.__version__
        assert p.attrs["git_revision"] == io.git_revision() and p.attrs["git_revision"]
        assert int(p.attrs["seed"]) == sim.seed
        assert p["scene/container"].attrs["d_t"] == sim.scene.container.d_t
        pos = f["particles/all/position"]
        assert pos["value"].shape == (5, sim.n_grains, 2)
        assert list(pos["time"][:]) == [0.0, 0.25, 0.5, 0.75, 1.0]
        # Velocity shares position's step/time; the observables share one set too.
        assert f["particles/all/velocity/time"] == pos["time"]
        obs = f["observables"]
        assert obs["kinetic_energy/step"] == obs["delta_y/step"]
        assert obs["delta_y/value"].shape == (11,)
        assert obs["n_left/value"].dtype == np.int64
        assert np.all(obs["n_left/value"][:] + obs["n_right/value"][:] <= sim.n_grains)
    assert os.path.exists(str(out) + ".ckpt")


def test_existing_run_file_is_not_overwritten(settled, tmp_path):
    out = tmp_path / "run.h5"
    _fresh_copy(settled, tmp_path).run(0.5, 0.1, progress=False, out=out)
    before = out.read_bytes()
    with pytest.raises(io.RunFileError, match="already exists"):
        _fresh_copy(settled, tmp_path).run(0.5, 0.1, progress=False, out=out)
    assert out.read_bytes() == before


def test_resume_extends_a_finished_run(settled, tmp_path):
    whole = tmp_path / "whole.h5"
    io.run_to_file(_fresh_copy(settled, tmp_path), 2.0, 0.1, False, whole, checkpoint_every=0.5)
    part = tmp_path / "part.h5"
    io.run_to_file(_fresh_copy(settled, tmp_path), 1.0, 0.1, False, part, checkpoint_every=0.5)
    sim, series = io.resume(part, duration=2.0, progress=False)
    ref = io.read_series(whole)
    for name, col in ref.to_dict().items():
        assert _bits(getattr(series, name)) == _bits(col), name
    assert _bits(sim.positions) == _bits(io.read_snapshots(whole)[1][-1])


def test_resume_checks_everything_before_touching_the_file(settled, tmp_path):
    out = tmp_path / "run.h5"
    io.run_to_file(_fresh_copy(settled, tmp_path), 1.0, 0.1, False, out)
    before = out.read_bytes()
    with pytest.raises(ValueError, match="duration = 1.00005 is not a whole number"):
        io.resume(out, duration=1.00005, progress=False)
    with pytest.raises(io.RunFileError, match="ends before the checkpoint"):
        io.resume(out, duration=0.5, progress=False)
    with pytest.raises(io.RunFileError, match="another scene: walls.e_w"):
        io.resume(out, duration=2.0, progress=False, scene=settled[0].replace(e_w=0.5))
    assert out.read_bytes() == before


def test_blow_up_is_caught_and_the_file_keeps_what_came_before(tmp_path):
    sim = utube.Simulation(blow_up_scene(), seed=0)
    sim.settle()
    out = tmp_path / "bad.h5"
    with pytest.raises(
        utube.SimulationError, match=r"runaway overlap at step \d+ \(t = .*grains \d+ and \d+"
    ):
        sim.run(4.0, sample_interval=0.008, progress=False, out=out)
    series = io.read_series(out)
    assert len(series) >= 2 and np.all(np.diff(series.t) > 0)
    assert np.all(np.isfinite(series.dy))
    with h5py.File(out, "r") as f:
        assert f.attrs["utube_status"] == b"failed"
        fail = f["failure"]
        assert "runaway overlap" in fail.attrs["message"] == f.attrs["utube_error"]
        assert fail.attrs["time"] > series.t[-1]
        assert fail["position"].shape == (sim.n_grains, 2)
        assert _bits(fail["position"][()]) == _bits(sim.positions)
    with pytest.raises(io.RunFileError, match="failed"):
        io.resume(out, progress=False)


def test_stability_check_can_only_be_bypassed_on_purpose():
    with pytest.raises(utube.SceneError, match="integrator.dt = 0.008 .*stability limit"):
        small_scene(integrator={"dt": 0.008})
    with pytest.raises(utube.SceneError, match="integrator.check_stability"):
        small_scene(integrator={"check_stability": "no"})
    assert blow_up_scene().dt == 0.008


def test_not_a_run_file(tmp_path):
    plain = tmp_path / "plain.h5"
    with h5py.File(plain, "w") as f:
        f["x"] = 1
    text = tmp_path / "notes.h5"
    text.write_text("not hdf5")
    for path, match in ((plain, "not a utube run file"), (text, "not an HDF5 file")):
        with pytest.raises(io.RunFileError, match=match):
            io.read_series(path)
        with pytest.raises(io.RunFileError, match=match):
            io.resume(path, progress=False)
    with pytest.raises(FileNotFoundError):
        io.read_series(tmp_path / "missing.h5")


def test_scene_with_dt_over_tcol_survives_the_files(tmp_path):
    """to_toml leaves the unset dt out; the run file's and the checkpoint's scene
    must still read back as the same scene."""
    scene = small_scene(integrator={"dt": None, "dt_over_tcol": 0.01})
    assert utube.Scene.from_toml(scene.to_toml()) == scene
    sim = utube.Simulation(scene, seed=1)
    out = tmp_path / "run.h5"
    sim.run(10 * scene.dt, sample_interval=5 * scene.dt, progress=False, out=out)
    assert io.read_scene(out) == (scene, 1)
    assert utube.Simulation.load_checkpoint(out).scene == scene
