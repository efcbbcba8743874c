"""Stability at the extremes of the paper's Table 1 (docs/performance.md).

Every corner (mass 0.25 and 2.5; k_n 7989 and 199992; gamma_n = gamma_s 7.98 and 1974;
e_w 0.05 and 1; d_t 5.5 and 16.67) at the paper's dt = 1e-4: a short U-tube column
(h_b = 3, filled to 6 d above it, 124 or 345 grains) settled for 2 t0, left at rest
0.5 t0, then shaken for one drive period. Twelve corners are overdamped
(gamma^2/4 >= k_n/m_r: no rebound, no t_col); they must run all the same. These 32
runs are validation runs (``pytest --validate``, docs/testing.md).

And the explicit stability limit (utube.stability_limit, packing factor 3) against
measurement: a dt at or past it is refused before the run with the limit in the
message; a settled bed just below it stays at rest; well above it, it blows up
(benchmarks/stability_limit.py maps the threshold: 1.05-1.1x in the paper's bed,
1.2-3x in these small columns).
"""

import itertools
import math

import numpy as np
import pytest

import utube
from utube.scenes import outer_width

A, OMEGA = 6.83, 0.49  # the paper's drive
MASSES, STIFFNESS, DAMPING = (0.25, 2.5), (7989.0, 199992.0), (7.98, 1974.0)
CORNERS = list(itertools.product(MASSES, STIFFNESS, DAMPING, (0.05, 1.0), (5.5, 16.67)))


def corner_scene(mass, k_n, gamma, e_w, d_t):
    h_b = 3.0
    return utube.scenes.paper("fig2a").replace(
        container={"L_x": outer_width(d_t), "L_y": h_b + 12.0, "d_t": d_t, "h_b": h_b},
        grains={"fill_height": h_b + 6.0, "density": mass / (math.pi / 4)},
        contact={"k_n": k_n, "gamma_n": gamma, "gamma_s": gamma},
        walls={"e_w": e_w},
    )


def overdamped(mass, k_n, gamma):
    return gamma**2 / 4 >= k_n / (mass / 2)


def test_twelve_corners_are_overdamped():
    od = [c for c in CORNERS if overdamped(*c[:3])]
    assert len(od) == 12
    for mass, k_n, gamma, *_ in od:
        with pytest.raises(utube.OverdampedError):
            utube.contact_time(k_n, gamma, mass / 2)


@pytest.mark.validate  # 32 runs, about 45 s of one core: pytest --validate
@pytest.mark.parametrize("mass, k_n, gamma, e_w, d_t", CORNERS)
def test_table1_corner_runs_settled_and_shaken(mass, k_n, gamma, e_w, d_t):
    scene = corner_scene(mass, k_n, gamma, e_w, d_t)
    assert scene.dt == 1e-4 < scene.stability_limit
    sim = utube.Simulation(scene, seed=0)
    sim.settle(max_time=2.0)
    # At rest under plain gravity the system only dissipates: no energy growth.
    sim.drive_enabled = False
    e0 = sim.total_energy()
    sim.step(5000)
    assert sim.total_energy() <= e0 + 1e-9 * abs(e0)
    # Shaken for a drive period: finite, overlaps bounded, kinetic energy bounded.
    sim.drive_enabled = True
    sim.peak_overlap(reset=True)
    ke_max = 0.0
    for _ in range(13):
        sim.step(10000)  # 13 t0 > 2 pi / 0.49
        assert np.all(np.isfinite(sim.positions)) and np.all(np.isfinite(sim.velocities))
        ke_max = max(ke_max, sim.kinetic_energy() / sim.n_grains)
    # Healthy beds peak at a few % of d when they land (docs/output.md: 7 % for the
    # paper's bed; measured here: at most 3.3 % over the 32 corners and three seeds,
    # at k_n = 7989, m = 2.5); a blow-up passes the runaway limit 0.5 within steps.
    assert sim.peak_overlap() < 0.1
    # Kinetic energy per grain stays below that of a grain at twice the tube's
    # velocity amplitude A w (measured: below 1/20 of it at every corner, the nearly
    # elastic ones, k_n = 199992, gamma = 7.98, e_w = 1, included).
    v_tube = A * OMEGA
    assert ke_max < 0.5 * mass * (2 * v_tube) ** 2


def column_scene(mass, k_n, gamma):
    """A small box column (68 grains) for the limit checks."""
    return utube.Scene(
        container=utube.Container(kind="box", L_x=8.0, L_y=16.0),
        grains=utube.Grains(fill_height=8.0, density=mass / (math.pi / 4)),
        contact=utube.Contact(k_n=k_n, gamma_n=gamma, gamma_s=gamma, mu=0.5),
        drive=utube.Drive(waveform="none"),
        integrator=utube.Integrator(
            dt=min(1e-4, 0.2 * utube.stability_limit(k_n, gamma, gamma, mass / 2))
        ),
    )


LIMIT_CASES = [(1.27 * math.pi / 4, 20000.0, 20.0)] + list(
    itertools.product(MASSES, STIFFNESS, DAMPING)
)


@pytest.mark.parametrize("mass, k_n, gamma", LIMIT_CASES)
def test_dt_past_the_limit_is_refused_with_the_limit_in_the_message(mass, k_n, gamma):
    scene = column_scene(mass, k_n, gamma)
    limit = scene.stability_limit
    assert limit == pytest.approx(utube.stability_limit(k_n, gamma, gamma, mass / 2))
    for dt in (limit * 1.0001, 10 * limit):
        with pytest.raises(utube.SceneError, match="stability limit") as exc:
            scene.replace(integrator={"dt": dt})
        assert f"{limit:.6g}" in str(exc.value)
    scene.replace(integrator={"dt": 0.999 * limit})  # just below: accepted
    if overdamped(mass, k_n, gamma):
        with pytest.raises(utube.SceneError, match="dt_over_tcol"):
            _ = scene.replace(integrator={"dt": None, "dt_over_tcol": 0.01}).dt


def _run_at(sim, dt, steps):
    """The settled bed at a time step the scene may refuse (check_stability off)."""
    scene = sim.scene.replace(integrator={"dt": dt, "check_stability": False})
    bed = utube.Simulation(scene, seed=0, positions=sim.positions, velocities=sim.velocities)
    bed.step(steps)
    return bed


@pytest.mark.parametrize("mass, k_n, gamma", LIMIT_CASES)
def test_limit_matches_measurement(mass, k_n, gamma):
    sim = utube.Simulation(column_scene(mass, k_n, gamma), seed=0)
    sim.settle(max_time=10.0)
    limit = sim.scene.stability_limit
    below = _run_at(sim, 0.95 * limit, 20000)
    # At rest, up to the wall jiggle (a grain pressed on a rough wall is re-emitted
    # at about g dt every step, so it grows with dt): mean speed below 0.15 sqrt(g d).
    assert below.kinetic_energy() / (below.n_grains * mass) < 1e-2
    assert below.peak_overlap() < 0.05
    with pytest.raises(utube.SimulationError):
        _run_at(sim, 4.0 * limit, 20000)
