"""Two-disc collisions against the analytic results of the contact law (docs/model.md)."""

import math

import numpy as np
import pytest
from conftest import Pair, box_scene

import utube

M = utube.physics.grain_mass(1.27)
M_R = M / 2
K_N, GAMMA = 20000.0, 20.0
T_COL = utube.contact_time(K_N, GAMMA, M_R)
EPS = utube.restitution(K_N, GAMMA, M_R)


def entry_phases(dt, n, dashpot="half_step", v_s=0.0, **contact):
    """n head-on collisions at v_n = 1 whose contact begins at equispaced fractions of a
    step (the approach gap 0.002 + phase dt): (restitution / EPS - 1, duration / T_COL
    - 1) for each."""
    scene = box_scene(dt=dt, gamma_s=0.0, mu=0.0, dashpot=dashpot, **contact)
    out = []
    for phase in (np.arange(n) + 0.5) / n:
        before, after, t_contact = Pair(scene, v_s=v_s, gap=0.002 + phase * dt).collide()
        out.append((-after[0] / before[0] / EPS - 1, t_contact / T_COL - 1))
    return np.array(out)


@pytest.mark.parametrize("dashpot", ["half_step", "predicted"])
def test_head_on_restitution_and_contact_time(dashpot):
    """Paper dt (1e-4 = t_col/157), docs/model.md: "tested against two-disc collisions
    to better than 0.1 %". Over 16 entry phases the mean restitution and every
    collision's duration are within 0.1 % of the reduced-mass analytic values
    (measured: restitution -0.009 % half-step, -0.001 % predicted; duration -0.052 %
    and -0.0016 %). One collision's restitution also carries the entry-phase error: the
    dashpot force jumps by gamma_n m_r v_n at entry and at exit, and where in a step
    each jump falls moves the impulse by up to half a step's worth, so v_out / v_in is
    off by up to (1 + eps) gamma_n dt / 2 = 0.93 gamma_n dt, plus the small bias: within
    gamma_n dt = 0.2 % (measured: 0.19 %). The paper's grain-mass formulas are far from
    both."""
    err = entry_phases(1e-4, 16, dashpot)
    assert abs(err[:, 0].mean()) < 1e-3
    assert np.abs(err[:, 0]).max() < GAMMA * 1e-4
    assert np.abs(err[:, 1]).max() < 1e-3
    # The paper's formulas (grain mass in place of m_r) are not what the model does.
    assert abs(T_COL * (1 + err[0, 1]) / utube.contact_time_paper(K_N, GAMMA, M) - 1) > 0.2
    assert abs(EPS * (1 + err[0, 0]) / utube.restitution_paper(K_N, GAMMA, M) - 1) > 0.05


def test_half_step_dashpot_bias_is_first_order_and_predicted_is_second():
    """Which velocity the dashpot sees (docs/model.md). The dashpot force jumps from 0 to
    gamma_n m_r |v_n| at contact entry, so one collision's restitution error is O(dt)
    with a sign set by the entry phase; averaged over equispaced entry phases that part
    cancels and leaves the bias: O(dt) for the half-step velocity, O(dt^2) predicted."""
    bias = {}
    for dashpot in ("half_step", "predicted"):
        for n in (50, 100, 200):
            dt = T_COL / (n + 0.5)
            errs = []
            for phase in (np.arange(8) + 0.5) / 8:
                scene = box_scene(dt=dt, gamma_s=0.0, mu=0.0, dashpot=dashpot)
                before, after, _ = Pair(scene, gap=0.002 + phase * dt).collide()
                errs.append(-after[0] / before[0] / EPS - 1)
            bias[dashpot, n] = float(np.mean(errs))
    for a, b in ((50, 100), (100, 200)):
        assert 1.7 < bias["half_step", a] / bias["half_step", b] < 2.3
        assert 3.3 < bias["predicted", a] / bias["predicted", b] < 4.7
    assert abs(bias["predicted", 200]) < 0.25 * abs(bias["half_step", 200])


def test_oblique_viscous_tangential_decay():
    """Small sliding speed: the Coulomb cap never binds, so the tangential relative
    speed decays as exp(-gamma_s t_col) over the contact."""
    scene = box_scene(dt=1e-4)
    before, after, t_contact = Pair(scene, v_n=1.0, v_s=0.01).collide()
    assert after[1] / before[1] == pytest.approx(math.exp(-GAMMA * t_contact), rel=0.02)
    assert after[1] / before[1] == pytest.approx(math.exp(-GAMMA * T_COL), rel=0.02)


def test_oblique_coulomb_cap_binds():
    """Sliding fast compared with mu |F_n| / (gamma_s m_r): the tangential change is
    mu times the normal change (both in the frame of the line of centres), far below
    what viscous friction alone would take."""
    v_n, v_s = 0.01, 0.1
    scene = box_scene(dt=1e-4)
    before, after, _ = Pair(scene, v_n=v_n, v_s=v_s, gap=0.3 * v_n * T_COL).collide()
    d_normal = after[0] - before[0]
    d_tangential = before[1] - after[1]
    assert d_tangential == pytest.approx(0.5 * d_normal, rel=0.03)
    viscous = v_s * (1 - math.exp(-GAMMA * T_COL))
    assert d_tangential < 0.5 * viscous


def test_elastic_collision_energy_error_is_second_order():
    """gamma = mu = 0: the energy error after a collision shrinks as dt^2.

    The error comes from the force's kinks at contact entry and exit; it depends on
    the phase of t_col/dt, so dt = t_col/(n + 1/2) keeps that phase fixed (at a
    commensurate t_col/dt the two kinks cancel to O(dt^3)). Averaged over entry phases.
    """
    w = math.sqrt(K_N / M_R)
    t_col0 = math.pi / w
    rms = []
    dts = []
    for n in (25, 50, 100, 200):
        dt = t_col0 / (n + 0.5)
        errs = []
        for phase in (np.arange(6) + 0.5) / 6:
            scene = box_scene(dt=dt, gamma_n=0.0, gamma_s=0.0, mu=0.0)
            before, after, _ = Pair(scene, gap=0.002 + phase * dt).collide()
            errs.append(after[0] ** 2 / before[0] ** 2 - 1)
        rms.append(float(np.sqrt(np.mean(np.square(errs)))))
        dts.append(dt)
        # Each kink changes the velocity by at most (w dt)^2/8 of itself.
        assert max(abs(e) for e in errs) < 0.5 * (w * dt) ** 2
    slope = np.polyfit(np.log(dts), np.log(rms), 1)[0]
    assert 1.8 < slope < 2.2


def test_contact_law_symmetry_and_reduced_mass_polydisperse():
    """Unequal discs: momentum is conserved (F_ji = -F_ij) and the contact lasts the
    reduced-mass t_col with m_r = m_i m_j / (m_i + m_j)."""
    scene = box_scene(dt=5e-5, gamma_s=0.0, mu=0.0)
    d = np.array([1.0, 1.5])
    m = np.pi * 1.27 * d**2 / 4
    contact = d.sum() / 2
    # 40.4 steps of approach: the contact begins inside a step, not at one
    pos = np.array([[4.0, 5.0], [4.0 + contact + 40.4 * 5e-5, 5.0]])
    vel = np.array([[0.5, 0.0], [-0.5, 0.0]])
    sim = utube.Simulation(scene, positions=pos, velocities=vel, diameters=d)
    p0 = m @ sim.velocities
    dt = scene.dt
    in_contact = 0
    for _ in range(2000):
        sim.step(1)
        in_contact += np.hypot(*(sim.positions[0] - sim.positions[1])) < contact
    np.testing.assert_allclose(m @ sim.velocities, p0, atol=1e-12)
    m_r = m[0] * m[1] / m.sum()
    assert in_contact * dt == pytest.approx(utube.contact_time(K_N, GAMMA, m_r), abs=1.5 * dt)
    v_rel_after = sim.velocities[1, 0] - sim.velocities[0, 0]
    # within the entry- and exit-phase error gamma_n dt (test_head_on_restitution...)
    eps = utube.restitution(K_N, GAMMA, m_r)
    assert v_rel_after == pytest.approx(eps * 1.0, rel=GAMMA * dt)
