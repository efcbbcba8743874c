"""Beyond the paper: the neighbours' containers and drives, polydisperse fills, the
preset catalogue and the GSD export (docs/model.md)."""

import math
import pathlib

import numpy as np
import pytest

import utube
from utube import _core, cli, io, scenes

ROOT = pathlib.Path(__file__).parents[1]


def _partitioned(**changes):
    scene = utube.scenes.paper("fig2a").replace(
        container={
            "kind": "partitioned_box",
            "L_x": 17.0,
            "L_y": 30.0,
            "h_b": 4.0,
            "partition_thickness": 1.0,
        },
        grains={"fill_height": 14.0, "height_difference": 4.0},
        integrator={"dt": 3.125e-4, "dashpot_velocity": "predicted"},
    )
    return scene.replace(**changes) if changes else scene


def test_partitioned_box_geometry():
    scene = _partitioned()
    c = scene.container
    assert c.arm_widths == (8.0, 8.0) and c.bottom_height == 4.0
    outline, segs, corners = utube.simulation.make_container(scene).arrays()
    # the partition x in [8, 9] ends 4 d above the floor: its two lower corners
    assert sorted(map(tuple, corners.tolist())) == [(8.0, 4.0), (9.0, 4.0)]
    uneven = _partitioned(container={"d_left": 5.0, "partition_thickness": None})
    assert uneven.container.arm_widths == (5.0, 11.0)
    with pytest.raises(utube.SceneError, match="container.partition_thickness"):
        _partitioned(container={"d_left": 5.0, "d_right": 5.0, "partition_thickness": 2.0})


def _side(x, scene):
    left, right = scene.container.arm_widths
    return np.where(x < left, -1, np.where(x > scene.container.L_x - right, 1, 0))


def test_grains_cross_the_gap_and_never_the_wall_above():
    """A partitioned box shaken from an unbalanced start: grains pass from one chamber to
    the other through the gap under the wall, and none is ever inside a wall: every
    disc keeps its radius from every wall, so one under the partition is below its
    lower edge (it can only have crossed through the gap)."""
    scene = _partitioned()
    sim = utube.Simulation(scene, seed=1)
    sim.settle()
    left, right = scene.container.arm_widths
    x0, x1, gap = left, scene.container.L_x - right, scene.container.bottom_height
    middle = 0.5 * (x0 + x1)
    side0 = np.sign(sim.positions[:, 0] - middle)
    crossed = np.zeros(sim.n_grains, dtype=bool)
    for _ in range(60):
        sim.run(1.0, sample_interval=1.0, progress=False)
        pos = np.array(sim.positions)
        r = 0.5 * sim.diameters
        assert np.all(sim.container.inside(pos))
        assert (sim.container.clearance(pos) - r).min() > -1e-9
        under = (pos[:, 0] > x0) & (pos[:, 0] < x1)
        assert np.all(pos[under, 1] + r[under] <= gap + 1e-9)
        crossed |= np.sign(pos[:, 0] - middle) != side0
    assert crossed.sum() > 0
    assert sim.height_difference() < 4.0  # the unbalanced start relaxes through the gap


def test_unequal_utube_arms():
    scene = utube.scenes.paper("fig2a").replace(container={"d_left": 8.0, "d_right": 14.0})
    sim = utube.Simulation(scene, seed=0)
    nl, nr = sim.arm_counts()
    assert nr > 1.5 * nl  # the wider arm holds more grains at the same fill height
    assert abs(sim.height_difference()) < 0.5
    cfg = sim.engine_config.arms
    assert (cfg.left_x1, cfg.right_x0) == (8.0, 35.7 - 14.0)
    with pytest.raises(utube.SceneError) as err:
        utube.scenes.paper("fig2a").replace(container={"d_left": 20.0, "d_right": 20.0})
    assert str(err.value) == (
        "container.d_left = 20.0 and container.d_right = 20.0 are invalid: each must be > 0 "
        "and d_left + d_right = 40 must be < L_x = 35.7 (the partition needs a width)"
    )
    # shaken, no disc escapes or ends inside a wall
    small = utube.scenes.paper("fig2a").replace(
        container={"L_x": 20.0, "L_y": 30.0, "d_t": 6.0, "d_left": 4.0, "d_right": 8.0, "h_b": 4.0},
        grains={"fill_height": 14.0},
        integrator={"dt": 3.125e-4, "dashpot_velocity": "predicted"},
    )
    sim = utube.Simulation(small, seed=2)
    sim.settle()
    for _ in range(10):
        sim.run(1.0, progress=False)
        pos = np.array(sim.positions)
        assert np.all(sim.container.inside(pos))
        assert (sim.container.clearance(pos) - 0.5 * sim.diameters).min() > -1e-9


# ---- waveforms ------------------------------------------------------------------------
def _drive(waveform, **kw):
    scene = utube.scenes.paper("fig2a").replace(drive={"waveform": waveform, **kw})
    return scene, utube.Simulation(scene, seed=0).engine_config.drive


def test_effective_gravity_matches_the_waveforms():
    T = 2 * math.pi / 0.49
    t = np.linspace(0, 2 * T, 401)
    scene, d = _drive("sine")
    np.testing.assert_allclose(
        [d.g_eff(x) for x in t], -(1 + 6.83 * 0.49**2 * np.sin(0.49 * t)), rtol=0, atol=1e-12
    )
    scene, d = _drive("triangular", Gamma=1.64)
    tri = (2 / math.pi) * np.arcsin(np.sin(0.49 * t))
    np.testing.assert_allclose([d.g_eff(x) for x in t], -(1 + 1.64 * tri), rtol=0, atol=1e-12)
    assert scene.drive.Gamma == pytest.approx(1.64, rel=1e-12)
    # the same amplitude A gives a triangle 12/pi^2 times the sine's peak acceleration
    assert scene.drive.amplitude == pytest.approx(1.64 * math.pi**2 / (12 * 0.49**2), rel=1e-12)
    # the tube's velocity is the integral of its acceleration, with zero mean
    V = np.array([d.tube_velocity(x) for x in t])
    a = -(np.array([d.g_eff(x) for x in t]) + 1)
    from scipy.integrate import cumulative_trapezoid

    np.testing.assert_allclose(V - V[0], cumulative_trapezoid(a, t, initial=0.0), atol=2e-3)
    assert abs(np.trapezoid(V[:201], t[:201])) < 1e-9 * T


def test_free_flight_follows_the_triangular_drive():
    """One disc in a big box, no walls reached: its velocity in the tube frame is the
    integral of g_eff of the waveform."""
    scene = utube.Scene(
        container={"kind": "box", "L_x": 10.0, "L_y": 4000.0},
        grains={"n": 1},
        drive={"waveform": "triangular", "Gamma": 1.64},
        integrator={"dt": 1e-3},
    )
    sim = utube.Simulation(scene, positions=[[5.0, 2000.0]], velocities=[[0.0, 0.0]])
    d = sim.engine_config.drive
    sim.step(10000)  # 10 t0
    t = np.linspace(0, 10.0, 100001)
    expected = np.trapezoid([d.g_eff(x) for x in t], t)
    assert sim.velocities[0, 1] == pytest.approx(expected, rel=1e-6)


def test_drive_by_gamma_is_validated():
    with pytest.raises(utube.SceneError, match="give one of the two"):
        utube.Scene.from_toml("[drive]\nGamma = 2.0\namplitude = 3.0\n")
    s = utube.Scene.from_toml("[drive]\nGamma = 2.0\nomega = 0.5\n")
    assert s.drive.amplitude == pytest.approx(8.0) and s.drive.Gamma == pytest.approx(2.0)
    with pytest.raises(utube.SceneError, match="drive.Gamma"):
        utube.scenes.paper("fig2a").replace(drive={"Gamma": -1.0})


# ---- polydisperse fills ------------------------------------------------------------------
def test_polydisperse_fills_follow_their_distribution():
    """The fill's diameters against the distribution asked for (Kolmogorov-Smirnov): a
    p-value that is not tiny for the right distribution, a tiny one for a wrong one."""
    from scipy import stats

    base = utube.scenes.paper("fig2a")
    uni = utube.Simulation(base.replace(grains={"polydispersity": 0.2}), seed=3).diameters
    assert stats.kstest(uni, stats.uniform(loc=0.8, scale=0.4).cdf).pvalue > 1e-3
    assert stats.kstest(uni, stats.norm(loc=1.0, scale=0.1).cdf).pvalue < 1e-6
    g = base.replace(
        grains={"size_distribution": "gaussian", "size_sigma": 0.06, "polydispersity": 0.15}
    )
    gauss = utube.Simulation(g, seed=3).diameters
    dist = stats.truncnorm(-0.15 / 0.06, 0.15 / 0.06, loc=1.0, scale=0.06)
    assert stats.kstest(gauss, dist.cdf).pvalue > 1e-3
    assert stats.kstest(gauss, stats.uniform(loc=0.85, scale=0.3).cdf).pvalue < 1e-6
    assert gauss.min() >= 0.85 and gauss.max() <= 1.15
    sim = utube.Simulation(g, seed=3)
    np.testing.assert_allclose(sim.masses, 1.27 * math.pi * gauss**2 / 4, rtol=1e-15)


def test_size_distribution_options_are_validated():
    with pytest.raises(utube.SceneError, match="grains.polydispersity"):
        utube.scenes.paper("fig2a").replace(
            grains={"size_distribution": "gaussian", "size_sigma": 0.1}
        )
    with pytest.raises(utube.SceneError, match="grains.size_sigma"):
        utube.scenes.paper("fig2a").replace(grains={"size_sigma": 0.1})


# ---- the catalogue ---------------------------------------------------------------------
def test_catalogue_lists_every_preset_with_its_toml_and_picture(capsys):
    names = scenes.names()
    assert set(names) >= {"fig2a", "fig2b", "fig3", "fig4", "fig5", "akiyama2001", "ohtsuki1998"}
    for name in names:
        scene = scenes.get(name)
        assert utube.Scene.from_toml(ROOT / "scenes" / f"{name}.toml") == scene, name
        assert (ROOT / "docs" / "figures" / "scenes" / f"{name}.png").exists(), name
        assert scenes.describe(name)
    assert scenes.get("fig2b") == scenes.paper("fig2b")
    assert scenes.get("ohtsuki1998").drive.waveform == "triangular"
    assert scenes.get("akiyama2001").container.kind == "partitioned_box"
    assert cli.main(["scenes"]) == 0
    out = capsys.readouterr().out
    assert all(name in out for name in names)
    assert cli.main(["scenes", "akiyama2001"]) == 0
    assert 'kind = "partitioned_box"' in capsys.readouterr().out
    with pytest.raises(ValueError, match="unknown preset"):
        scenes.get("nosuch")


@pytest.mark.parametrize("name", ["akiyama2001", "ohtsuki1998"])
def test_neighbour_presets_run(name):
    scene = scenes.get(name).replace(integrator={"dt": 3.125e-4, "dashpot_velocity": "predicted"})
    sim = utube.Simulation(scene, seed=0)
    sim.settle(max_time=20.0)
    sim.run(3.0, progress=False)
    assert np.all(sim.container.inside(np.array(sim.positions)))
    assert np.isfinite(sim.height_difference())


# ---- GSD ------------------------------------------------------------------------------------
def _gsd_export(tmp_path, capsys):
    """The demo scene settled and run for 2 t0 with 5 snapshots, exported to GSD."""
    scene = utube.scenes.demo()
    sim = utube.Simulation(scene, seed=0)
    sim.settle()
    run = tmp_path / "run.h5"
    sim.run(2.0, sample_interval=0.5, progress=False, out=run, snapshot_interval=0.5)
    out = tmp_path / "run.gsd"
    assert cli.main(["export", str(run), "-o", str(out)]) == 0
    assert "5 frame(s)" in capsys.readouterr().out
    return scene, sim, run, out


def test_gsd_export_round_trip(tmp_path, capsys):
    """A run exported and read back with gsd.hoomd: the run's positions bit for bit (in
    the log chunk; float32 and centred in the HOOMD position), types by arm, the box;
    freud computes on it."""
    import freud
    import gsd.hoomd

    scene, sim, run, out = _gsd_export(tmp_path, capsys)
    t, pos, vel = io.read_snapshots(run)
    c = scene.container
    with gsd.hoomd.open(out) as traj:
        assert len(traj) == len(t) == 5
        for k, frame in enumerate(traj):
            lg = frame.log
            assert (
                lg["particles/utube_position"].tobytes() == np.ascontiguousarray(pos[k]).tobytes()
            )
            assert (
                lg["particles/utube_velocity"].tobytes() == np.ascontiguousarray(vel[k]).tobytes()
            )
            assert lg["utube_time"][0] == t[k]
            shifted = (pos[k] - [c.L_x / 2, c.L_y / 2]).astype(np.float32)
            assert frame.particles.position[:, :2].tobytes() == shifted.tobytes()
            assert frame.configuration.dimensions == 2
            assert list(frame.configuration.box[:2]) == [c.L_x, c.L_y]
            assert frame.particles.types == ["left_arm", "right_arm", "channel"]
            nl, nr = np.bincount(frame.particles.typeid, minlength=3)[:2]
        assert (nl, nr) == tuple(sim.arm_counts())
        box = freud.box.Box(Lx=c.L_x + 6, Ly=c.L_y + 6, is2D=True)
        ld = freud.density.LocalDensity(r_max=2.0, diameter=1.0)
        ld.compute(system=(box, traj[-1].particles.position))
        assert np.all(np.isfinite(ld.density)) and ld.density.mean() > 0.5
    with pytest.raises(io.RunFileError, match="already exists"):
        io.to_gsd(run, out)


def test_ovito_reads_the_gsd_export(tmp_path, capsys):
    """OVITO, where it is installed (utube[ovito]), loads the exported file."""
    ovito_io = pytest.importorskip("ovito.io", reason="OVITO is not installed (utube[ovito])")
    *_, out = _gsd_export(tmp_path, capsys)
    assert ovito_io.import_file(str(out)).source.num_frames == 5


def test_engine_waveform_enum_reaches_the_engine():
    scene = scenes.get("ohtsuki1998")
    assert utube.Simulation(scene, seed=0).engine_config.drive.waveform == _core.Waveform.triangular


# ---- rotating grains ----------------------------------------------------------------------
def _rotating_pair(dashpot="half_step"):
    scene = utube.Scene(
        container={"kind": "box", "L_x": 10.0, "L_y": 10.0},
        gravity={"g": 0.0},
        drive={"waveform": "none"},
        grains={"n": 2, "rotation": True},
        integrator={"dt": 1e-5, "dashpot_velocity": dashpot},
    )
    sim = utube.Simulation(
        scene, positions=[[4.0, 5.0], [5.1, 5.3]], velocities=[[1.0, 0.2], [-1.0, -0.3]]
    )
    sim.angular_velocities[:] = [3.0, -1.0]
    return sim


@pytest.mark.parametrize("dashpot", ["half_step", "predicted"])
def test_oblique_collision_of_rotating_discs_conserves_angular_momentum(dashpot):
    """Two spinning discs in an oblique frictional collision: the spins change (the
    torques act), energy is lost, and the total angular momentum about a fixed point,
    sum of m r x v + I w, is conserved to round-off (the lever arms split the centres'
    distance, so the pair's torques cancel the moment of its forces exactly)."""
    sim = _rotating_pair(dashpot)
    m = sim.masses
    inertia = m * sim.diameters**2 / 8

    def angular_momentum():
        p, v, w = sim.positions, sim.velocities, sim.angular_velocities
        return float(np.sum(m * (p[:, 0] * v[:, 1] - p[:, 1] * v[:, 0]) + inertia * w))

    L0, E0 = angular_momentum(), sim.kinetic_energy()
    drift = 0.0
    for _ in range(300):
        sim.step(100)
        drift = max(drift, abs(angular_momentum() - L0))
    assert not np.allclose(sim.angular_velocities, [3.0, -1.0], atol=0.1)  # they touched
    assert sim.kinetic_energy() < 0.9 * E0
    scale = float(np.sum(m * np.abs(sim.positions * sim.velocities[:, ::-1]).sum(1)))
    assert drift < 30000 * 4 * np.finfo(float).eps * scale  # round-off of 30000 steps


def test_a_disc_rolling_on_a_soft_frictional_floor_keeps_rolling():
    """Rolling without slipping (v = w times the lever arm r - delta, delta the floor's
    overlap under the weight): no sliding, so no tangential force: v and w stay, and
    v = w d/2 to the overlap's 1e-4."""
    scene = utube.Scene(
        container={"kind": "box", "L_x": 100.0, "L_y": 10.0},
        drive={"waveform": "none"},
        grains={"n": 1, "rotation": True},
        walls={"model": "soft", "e_w": 0.5},
        integrator={"dt": 1e-4},
    )
    m = utube.physics.grain_mass(1.27)
    lever = 0.5 - m / 20000.0
    sim = utube.Simulation(scene, positions=[[5.0, lever]], velocities=[[1.0, 0.0]])
    sim.angular_velocities[:] = [-1.0 / lever]
    sim.step(50000)  # 5 t0, 5 d of rolling
    v, w = sim.velocities[0, 0], sim.angular_velocities[0]
    assert v == pytest.approx(1.0, rel=1e-6) and -w * lever == pytest.approx(v, rel=1e-6)
    assert -w * 0.5 == pytest.approx(v, rel=2e-4)
    # the same disc started sliding without spin is spun up by friction until it rolls
    slide = utube.Simulation(scene, positions=[[5.0, lever]], velocities=[[1.0, 0.0]])
    slide.step(50000)
    vs, ws = slide.velocities[0, 0], slide.angular_velocities[0]
    assert ws < 0 and -ws * lever == pytest.approx(vs, rel=1e-3)
    assert vs == pytest.approx(1.0 / (1 + 0.5), rel=1e-2)  # I = m r^2 / 2: v_final = v0 / (1 + 1/2)


def test_rotation_runs_resume_bit_identically(tmp_path):
    scene = utube.scenes.demo().replace(grains={"rotation": True})
    a = utube.Simulation(scene, seed=2)
    a.settle()
    a.run(1.0, progress=False)
    a.save_checkpoint(tmp_path / "r.ckpt")
    b = utube.Simulation.load_checkpoint(tmp_path / "r.ckpt")
    for sim in (a, b):
        sim.run(1.0, progress=False)
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.angular_velocities, b.angular_velocities)
    assert np.abs(a.angular_velocities).max() > 0
    assert a.get_state().torques is not None


def test_rotation_off_is_the_engine_as_before():
    """Without rotation nothing of it runs (no spins, the same compiled paths); a
    rotating scene whose grains never get a torque (no friction) moves as the
    non-rotating one."""
    base = utube.scenes.demo().replace(contact={"mu": 0.0}, walls={"model": "specular"})
    a = utube.Simulation(base, seed=1)
    b = utube.Simulation(base.replace(grains={"rotation": True}), seed=1)
    assert a.angular_velocities is None and a.get_state().torques is None
    for sim in (a, b):
        sim.step(3000)
    np.testing.assert_array_equal(a.positions, b.positions)
    assert np.all(b.angular_velocities == 0)


def test_build_info_names_the_engine_and_the_cpu():
    info = utube.build_info()
    assert info["simd"] in ("avx512", "avx2", "scalar") and info["simd"] in info["simd_available"]
    assert info["openmp"] == bool(_core.openmp) and info["version"] == utube.__version__
    assert set(info["cpu"]) >= {"vendor", "family", "model", "stepping", "model_name"}
