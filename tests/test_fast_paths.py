"""The fast engine's shortcuts give the physics of the general one.

Threads: the same bits as one thread. Compiled-out features (friction off, one grain
size): the same bits as the general kernel. Mixed precision: the double results to
float precision. Rough walls: the vectorised random directions are the scalar ones.
Timing is not tested here (benchmarks/).
"""

import numpy as np
import pytest
from conftest import Pair, box_scene, small_utube

import utube
from utube import _core


def settled_shaken(scene, seed=3, steps=2000, threads=1, simd=None):
    sim = utube.Simulation(scene, seed=seed, threads=threads, simd=simd)
    sim.settle(max_time=1.0)
    sim.step(steps)
    return sim


def state(sim):
    return (np.array(sim.positions), np.array(sim.velocities), np.array(sim.forces))


def skip_without_openmp() -> None:
    """A build without OpenMP refuses threads > 1 clearly; then there is nothing more to
    compare, and the test says so (skipped, with the reason)."""
    if _core.openmp:
        return
    with pytest.raises(ValueError, match="no OpenMP"):
        utube.Simulation(small_utube(), threads=2)
    pytest.skip("built without OpenMP: threads > 1 are refused (checked), nothing to compare")


@pytest.mark.parametrize("dashpot", ["half_step", "predicted"])
def test_threads_give_the_bits_of_one_thread(dashpot):
    skip_without_openmp()
    scene = small_utube(integrator={"dashpot_velocity": dashpot})
    one = settled_shaken(scene, threads=1)
    two = settled_shaken(scene, threads=2)
    for a, b in zip(state(one), state(two)):
        np.testing.assert_array_equal(a, b)
    assert one.peak_overlap() == two.peak_overlap()
    assert one.diagnostics().wall_collisions == two.diagnostics().wall_collisions > 0
    assert one.diagnostics().neighbour_builds == two.diagnostics().neighbour_builds


@pytest.mark.parametrize("simd", list(_core.simd_available()))
def test_thread_count_may_change_mid_run(simd):
    """On every path: on avx2 one thread takes another sweep (the contacts in full
    packs, its in sums scattered, list builds without in rows) than two (the pair
    buffer and the in rows, built when a run with two threads starts)."""
    skip_without_openmp()
    scene = small_utube()
    a = settled_shaken(scene, steps=0, simd=simd)
    b = settled_shaken(scene, steps=0, simd=simd)
    a.step(1500)
    b.threads = 2
    b.step(700)
    b.threads = 1
    b.step(800)
    for x, y in zip(state(a), state(b)):
        np.testing.assert_array_equal(x, y)


def test_threads_are_validated():
    with pytest.raises(ValueError, match="threads"):
        utube.Simulation(small_utube(), threads=0)
    sim = utube.Simulation(small_utube())
    with pytest.raises(ValueError, match="threads"):
        sim.threads = -1


def _engine(sim, specialise=True, **integrator):
    """A second engine on sim's initial state, with the specialised or general kernel
    and integrator fields changed (a test of the binding itself)."""
    from utube.simulation import engine_config

    scene = sim.scene.replace(integrator=integrator) if integrator else sim.scene
    return _core.Engine(
        sim.container,
        engine_config(scene, sim.seed, specialise=specialise),
        sim.positions,
        sim.velocities,
        0.5 * sim.diameters,
        sim.masses,
    )


@pytest.mark.parametrize("mu, gamma_s", [(0.0, 20.0), (0.5, 0.0), (0.5, 20.0)])
def test_compiled_out_paths_match_the_general_kernel(mu, gamma_s):
    """Friction off (mu = 0 or gamma_s = 0) and one grain size are compiled out; the
    general kernel (friction term evaluated, d_ij and m_r per pair) gives the same
    trajectory."""
    scene = small_utube(contact={"mu": mu, "gamma_s": gamma_s})
    sim = utube.Simulation(scene, seed=1)
    fast = _engine(sim)
    general = _engine(sim, specialise=False)
    assert fast.monodisperse and not general.monodisperse
    assert fast.friction == (mu > 0 and gamma_s > 0) and general.friction
    for e in (fast, general):
        e.step(3000)
    np.testing.assert_array_equal(fast.positions, general.positions)
    np.testing.assert_array_equal(fast.velocities, general.velocities)
    assert fast.peak_overlap() == pytest.approx(general.peak_overlap(), rel=1e-12)


def test_polydisperse_runs_the_general_kernel():
    scene = small_utube(grains={"polydispersity": 0.1})
    sim = utube.Simulation(scene, seed=2)
    assert not sim.diagnostics().monodisperse
    sim.settle(max_time=1.0)
    sim.step(1000)
    assert np.all(np.isfinite(sim.positions)) and sim.max_overlap() < 0.02


def test_mixed_forces_agree_with_double_to_float_precision():
    """The same state: each pair's force in float from double differences. The
    overlap keeps float's relative precision, so the total forces agree to a few
    float ulps of the largest force."""
    sim = settled_shaken(small_utube(), steps=500)
    forces = {}
    for precision in ("double", "mixed"):
        e = _engine(sim, precision=precision)
        e.step(0)  # forces at this state
        forces[precision] = np.array(e.forces)
    scale = np.abs(forces["double"]).max()
    assert scale > 1.0
    err = np.abs(forces["mixed"] - forces["double"]).max()
    assert 0 < err < 8 * np.finfo(np.float32).eps * scale


def test_mixed_short_run_tracks_double():
    """From one settled, shaken state, 0.2 t0 in each precision: the pair forces differ
    by ~1e-7 relative, the trajectories by ~1e-10 d (measured; 100x margin here)."""
    scene = small_utube()
    start = settled_shaken(scene, steps=500)
    sims = {}
    for precision in ("double", "mixed"):
        sims[precision] = utube.Simulation(
            scene.replace(integrator={"precision": precision}),
            seed=3,
            positions=start.positions,
            velocities=start.velocities,
        )
        sims[precision].step(2000)
    d, m = sims["double"], sims["mixed"]
    assert d.diagnostics().wall_collisions == m.diagnostics().wall_collisions > 0
    assert np.abs(d.positions - m.positions).max() < 1e-8
    assert np.abs(d.velocities - m.velocities).max() < 1e-6


def test_mixed_two_disc_collision_matches_the_analytic_restitution():
    scene = box_scene(precision="mixed", dt=1e-5)
    before, after, t_c = Pair(scene).collide()
    m_r = scene.grains.mass / 2
    eps = utube.restitution(scene.contact.k_n, scene.contact.gamma_n, m_r)
    t_col = utube.contact_time(scene.contact.k_n, scene.contact.gamma_n, m_r)
    assert -after[0] / before[0] == pytest.approx(eps, rel=2e-3)
    assert t_c == pytest.approx(t_col, rel=2e-3)


def _far_box(precision="mixed"):
    return utube.Scene(
        container=utube.Container(kind="box", L_x=4000.0, L_y=10.0),
        gravity=utube.Gravity(g=0.0),
        drive=utube.Drive(waveform="none"),
        integrator=utube.Integrator(dt=1e-4, precision=precision),
    )


def test_mixed_positions_stay_accurate_far_from_the_origin():
    """Positions stay double and each pair's force is computed from double differences
    (docs/performance.md, "tested at x = 3000"): the same head-on collision at x = 3000
    and near the origin gives the same restitution and contact time to 1e-6. Both are
    float arithmetic on the same differences, which agree to the double ulp at 3000
    (5e-13 d) and so round to the same floats but in a rare lane: the measured difference
    is below 1e-9. Float positions near x = 3000 are 2.4e-4 d apart, 5 % of the peak
    overlap (5e-3 d at v_n = 1): the collision would be off by percents. And a slow
    grain there keeps moving (a float position would freeze a motion of 1e-6 d per step)."""
    scene = _far_box()
    # gap 30.4 steps of approach: a whole number would start the contact exactly at a
    # step, where round-off decides which step counts and the restitution jumps by
    # gamma_n dt (docs/model.md, "Time integration").
    gap = 30.4 * scene.dt
    near = Pair(scene, gap=gap, x_c=5.0).collide()
    far = Pair(scene, gap=gap, x_c=3000.25).collide()
    (b0, a0, t0), (b1, a1, t1) = near, far
    assert -a1[0] / b1[0] == pytest.approx(-a0[0] / b0[0], rel=1e-6)
    assert t1 == pytest.approx(t0, rel=1e-6)
    m_r = scene.grains.mass / 2
    eps = utube.restitution(scene.contact.k_n, scene.contact.gamma_n, m_r)
    assert -a1[0] / b1[0] == pytest.approx(eps, rel=2 * scene.contact.gamma_n * scene.dt)
    x0 = 3000.25
    sim = utube.Simulation(scene, positions=[[x0, 5.0]], velocities=[[1e-2, 0.0]])
    sim.step(1000)
    assert sim.positions[0, 0] - x0 == pytest.approx(1e-2 * 0.1, rel=1e-6)


def test_rough_directions_vectorised_match_the_scalar_stream():
    rng = np.random.default_rng(7)
    grain = rng.integers(0, 2**31, 37).astype(np.uint32)
    wall = rng.integers(0, 12, 37).astype(np.uint32)
    seed, step = 12345678901234, 987654
    c, s = _core.rough_directions(seed, step, grain.tolist(), wall.tolist())
    for k in range(len(grain)):
        u = _core.philox_uniform(seed, step, int(grain[k]), int(wall[k]))
        assert (c[k], s[k]) == _core.cos_sin_pi(u)  # the very same bits


def test_cos_sin_pi_is_accurate():
    u = np.concatenate(
        [np.random.default_rng(3).random(20000), np.arange(9) / 8, [1 - 2**-53, 2**-53]]
    )
    u = u[u < 1]
    cs = np.array([_core.cos_sin_pi(float(x)) for x in u])
    np.testing.assert_allclose(cs[:, 0], np.cos(np.pi * u), rtol=0, atol=5e-16)
    np.testing.assert_allclose(cs[:, 1], np.sin(np.pi * u), rtol=0, atol=5e-16)
    assert np.all(cs[:, 1] >= 0)  # theta in [0, pi]: always away from the wall
