"""Free flight in the shaken frame, and energy conservation without dissipation."""

import math

import numpy as np
import pytest
from conftest import box_scene

import utube

A, W = 6.83, 0.49  # the paper's drive


def flight_error(dt, T=2.0, settle=False):
    """The error of a disc's flight over T against the analytic trajectory from t = 0;
    ``settle``: flown from the end of settle(), when t = 0 but the step counter is not."""
    scene = box_scene(L=200.0, dt=dt, g=1.0, drive=True)
    y0, v0 = 100.0, 3.0
    sim = utube.Simulation(scene, positions=[[50.0, y0]], velocities=[[0.7, v0]])
    if settle:
        sim.positions[0] = (50.0, 0.6)  # dropped onto the floor, settled for 1.5 t0
        sim.settle(max_time=1.5)
        assert sim.t == 0.0 and sim.step_count == int(round(1.5 / dt))
        sim.positions[0] = (50.0, y0)  # then thrown
        sim.velocities[0] = (0.7, v0)
    n = int(round(T / dt))
    sim.step(n)
    t = sim.t
    # y'' = -(g + A w^2 sin(w t)) with t = 0 at the start of shaking
    y = y0 + v0 * t - 0.5 * t**2 + A * math.sin(W * t) - A * W * t
    v = v0 - t + A * W * (math.cos(W * t) - 1.0)
    x = 50.0 + 0.7 * t
    p, u = sim.positions[0], sim.velocities[0]
    assert p[0] == pytest.approx(x, abs=n * 2.2e-16 * 2 * x)  # round-off of n additions
    return abs(p[1] - y), abs(u[1] - v)


def test_free_flight_in_the_shaken_frame():
    """One disc under gravity and the drive follows the analytic trajectory, with
    velocity Verlet's O(dt^2) error."""
    e1 = flight_error(1e-3)
    e2 = flight_error(5e-4)
    # Local error bound: the jerk A w^3 dt^2 / 12 per unit time, over T = 2.
    assert e1[0] < A * W**3 * 1e-6 * 2.0
    assert e1[0] / e2[0] == pytest.approx(4.0, rel=0.05)
    assert e1[1] / e2[1] == pytest.approx(4.0, rel=0.05)
    # At the paper's dt the trajectory is exact to 1e-8 d.
    assert flight_error(1e-4)[0] < 1e-8


def test_time_origin_and_drive_phase():
    """t counts from the start of shaking: settle() ends at t = 0, and the phase of
    g_eff follows sim.t, not the step counter: a disc thrown at the end of settle()
    (1500 steps in) follows the trajectory that starts the drive at t = 0, as closely as
    one thrown at step 0. Keyed to the step counter, the drive would be 0.73 rad ahead,
    the height off by about A (sin(w t + 0.73) - sin(w t)) ~ 3 d after 2 t0."""
    scene = box_scene(L=200.0, dt=1e-3, g=1.0, drive=True)
    sim = utube.Simulation(scene, positions=[[50.0, 199.4]], velocities=[[0.0, 0.0]])
    sim.step(100)
    assert sim.t == pytest.approx(0.1)
    sim.settle(max_time=0.5)
    assert sim.t == 0.0 and sim.step_count > 100
    fresh, settled = flight_error(1e-3), flight_error(1e-3, settle=True)
    assert settled[0] < A * W**3 * 1e-6 * 2.0  # the Verlet bound of the fresh flight
    assert settled[0] == pytest.approx(fresh[0], rel=1e-3, abs=1e-12)


def gas_energy_drift(dt, T=20.0, seed=3, g=1.0):
    """Relative change of total energy (kinetic + gravitational + contact) of a dilute
    elastic gas in a box with gravity and elastic rough walls, over T."""
    scene = box_scene(L=20.0, dt=dt, g=g, gamma_n=0.0, gamma_s=0.0, mu=0.0, e_w=1.0)
    rng = np.random.default_rng(seed)
    gx, gy = np.meshgrid(np.arange(2.0, 19.0, 2.0), np.arange(2.0, 19.0, 2.0))
    pos = np.stack([gx.ravel(), gy.ravel()], axis=1)
    vel = rng.normal(0.0, 2.0, size=pos.shape)
    sim = utube.Simulation(scene, positions=pos, velocities=vel, seed=seed)
    e0 = sim.total_energy()
    sim.step(int(round(T / dt)))
    return (sim.total_energy() - e0) / e0, sim.diagnostics().wall_collisions


def test_elastic_gas_energy_drift_is_first_order_in_dt():
    """gamma = mu = 0, e_w = 1: what is left are Verlet's error in contacts (O(dt^2),
    see test_contact) and the wall rule, which acts on the half-step velocity and puts
    the grain back by up to |v| dt against gravity or a contact's spring: O(dt) per wall
    hit. So the drift over a fixed time is first order in dt (docs/model.md: "about
    linearly"). One run's drift is chaotic (it varies by 2-3x between seeds), so the order
    is fitted to the mean of 8 seeds: measured 1.10 (12 seeds: 1.08), and its standard
    error over 8 seeds is about 0.1, so [0.75, 1.4] holds first order with a 3-sigma
    margin and fails second order (2) and a drift that did not shrink (0)."""
    dts = [4e-4, 2e-4, 1e-4, 5e-5]
    drifts = []
    for dt in dts:
        runs = [gas_energy_drift(dt, seed=seed) for seed in range(8)]
        assert all(hits > 300 for _, hits in runs)
        drifts.append(float(np.mean([d for d, _ in runs])))
    assert all(d < 0 for d in drifts)
    slope = np.polyfit(np.log(dts), np.log(np.abs(drifts)), 1)[0]
    assert 0.75 < slope < 1.4, (slope, drifts)
    # The paper's dt: docs/model.md's -0.09 % over 20 t0 and ~650 wall hits (32 seeds);
    # these 8 give -0.082 %, with a standard error of 0.016 %.
    assert -0.12e-2 < drifts[2] < -0.05e-2
