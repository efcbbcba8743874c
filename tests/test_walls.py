"""Rough walls (docs/model.md): speed e_w |v|, outgoing angle uniform in [0, pi], put-back."""

import numpy as np
import pytest
from conftest import box_scene, small_utube
from scipy import stats

import utube


def shoot_at_floor(e_w, n_shots, seed=11, model="rough"):
    """Fire one disc at the floor of a box (gravity off) from random directions; return
    the speeds before/after and the outgoing angle from the floor's tangent."""
    dt = 1e-4
    scene = box_scene(L=10.0, dt=dt, e_w=e_w, wall_model=model)
    sim = utube.Simulation(scene, positions=[[5.0, 5.0]], velocities=[[0.0, 0.0]], seed=seed)
    rng = np.random.default_rng(seed)
    before, after, angle = [], [], []
    for _ in range(n_shots):
        speed = rng.uniform(0.5, 3.0)
        phi = rng.uniform(np.pi * 1.05, np.pi * 1.95)  # pointing into the floor
        v = speed * np.array([np.cos(phi), np.sin(phi)])
        sim.positions[0] = (5.0, 0.5 - 0.5 * v[1] * dt)  # reaches the floor in this step
        sim.velocities[0] = v
        sim.step(1)
        u = sim.velocities[0].copy()
        assert sim.positions[0, 1] == pytest.approx(0.5, abs=1e-15)
        before.append(speed)
        after.append(np.hypot(*u))
        angle.append(np.arctan2(u[1], u[0]))
    return np.array(before), np.array(after), np.array(angle)


@pytest.mark.parametrize("e_w", [0.05, 0.5, 0.9, 1.0])
def test_speed_after_wall_hit_is_e_w_times_before(e_w):
    before, after, _ = shoot_at_floor(e_w, 50)
    np.testing.assert_allclose(after, e_w * before, rtol=1e-13)


def test_outgoing_angle_is_uniform_on_0_pi():
    """Kolmogorov-Smirnov against U[0, pi] on 3000 collisions with a fixed seed; the
    first two moments too, which would catch a cosine (Lambert) law."""
    _, _, angle = shoot_at_floor(0.9, 3000)
    assert np.all((angle >= 0) & (angle <= np.pi))
    assert stats.kstest(angle, stats.uniform(loc=0, scale=np.pi).cdf).pvalue > 0.01
    assert np.mean(angle) == pytest.approx(np.pi / 2, abs=4 * np.pi / np.sqrt(12 * 3000))
    assert np.var(angle) == pytest.approx(np.pi**2 / 12, rel=0.05)


def test_angles_depend_on_seed_and_repeat_for_same_seed():
    a = shoot_at_floor(0.9, 20, seed=5)[2]
    b = shoot_at_floor(0.9, 20, seed=5)[2]
    c = shoot_at_floor(0.9, 20, seed=6)[2]
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


def test_specular_wall():
    """The specular option: v_n -> -e_w v_n, v_t kept."""
    scene = box_scene(dt=1e-4, e_w=0.5, wall_model="specular")
    sim = utube.Simulation(scene, positions=[[5.0, 0.5001]], velocities=[[1.0, -2.0]])
    sim.step(1)
    np.testing.assert_allclose(sim.velocities[0], [1.0, 1.0], rtol=1e-14)


def test_corner_point_collision():
    """The partition's convex corner is a real corner: a disc aimed at it is put back
    along the corner's radius and leaves outward."""
    scene = small_utube(drive={"waveform": "none"}, gravity={"g": 0.0})
    c = scene.container
    corner = np.array([c.d_t, c.bottom_height])
    direction = np.array([1.0, 1.0]) / np.sqrt(2)
    start = corner - direction * (0.5 + 1e-5)
    sim = utube.Simulation(scene, positions=[start], velocities=[direction * 1.0])
    sim.step(1)
    r = np.hypot(*(sim.positions[0] - corner))
    assert r == pytest.approx(0.5, abs=1e-14)
    radial = (sim.positions[0] - corner) / r
    assert sim.velocities[0] @ radial > 0
    assert np.hypot(*sim.velocities[0]) == pytest.approx(scene.walls.e_w, rel=1e-13)


def test_no_disc_ends_a_step_inside_a_wall_under_load():
    """A settled column, shaken: after every step every disc is at least its radius
    away from every wall segment and corner (to round-off)."""
    scene = small_utube()
    sim = utube.Simulation(scene, seed=1)
    sim.settle()
    radius = 0.5 * sim.diameters
    worst = np.inf
    for _ in range(400):
        sim.step(25)
        worst = min(worst, float(np.min(sim.container.clearance(sim.positions) - radius)))
    for _ in range(200):  # and at every single step for a while
        sim.step(1)
        worst = min(worst, float(np.min(sim.container.clearance(sim.positions) - radius)))
    assert worst > -1e-12
    assert sim.diagnostics().wall_put_backs > 10000  # the walls were loaded all along


@pytest.mark.parametrize("model", ["rough", "specular"])
def test_a_hard_wall_leaves_a_spin_as_it_was(model):
    """docs/model.md, "Rotating grains": the hard walls' rules change velocities only.
    A spinning disc (rotation on, gravity off) thrown at the floor: the wall changes
    its velocity and puts it back, and its spin is the same bits after
    the hit as before (no torque acts on a lone disc off the floor)."""
    scene = box_scene(dt=1e-4, e_w=0.5, wall_model=model, n=1).replace(grains={"rotation": True})
    # reaches the floor within the step: 0.5 d above it less half the step's fall
    sim = utube.Simulation(scene, positions=[[5.0, 0.5 + 0.4e-4]], velocities=[[0.6, -0.8]])
    spin = 7.25
    sim.angular_velocities[0] = spin
    sim.step(1)
    assert sim.diagnostics().wall_collisions == 1
    if model == "rough":  # speed e_w |v| in a random direction away from the floor
        assert np.hypot(*sim.velocities[0]) == pytest.approx(0.5, rel=1e-13)
        assert sim.velocities[0, 1] > 0
    else:  # v_n -> -e_w v_n, v_t kept
        np.testing.assert_allclose(sim.velocities[0], [0.6, 0.4], rtol=1e-13)
    assert sim.angular_velocities[0] == spin
    sim.step(100)  # and in flight, with nothing touching it
    assert sim.angular_velocities[0] == spin
