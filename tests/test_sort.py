"""The cell sort (Simulation's ``sort="cells"``, the default) stores grains in cell
order inside the engine and renews that order at each neighbour-list build; row i of
every view, and every id a query or an error names, must stay grain i.

The checks start from fills whose grain ids were shuffled, so the sorted order is far
from the identity from the first build on. A sorted run sums each grain's forces in
another order than an unsorted one, so the two agree to round-off, not bit for bit:
over 2000 steps of a settling bed their positions differ by about 1e-13 d (measured:
3e-15 after 500 steps, 1.3e-13 after 2000, growing chaotically, 7e-10 after 10000).
The tolerance 1e-10 d keeps a thousandfold margin over that and is ten orders of
magnitude below what a grain confused with another would give (a grain diameter).
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
from conftest import small_utube

import utube

ROUND_OFF = 1e-10  # d, see above


def shuffled_fill(seed=3, poly=True):
    """A fill of the small U-tube with its ids permuted and slightly unequal grains
    (so that a radius given to the wrong grain would show)."""
    scene = small_utube()
    base = utube.Simulation(scene, seed=seed)
    rng = np.random.default_rng(seed + 100)
    p = rng.permutation(base.n_grains)
    diam = rng.uniform(0.95, 1.0, base.n_grains) if poly else None
    return scene, base.positions[p].copy(), base.velocities[p].copy(), diam


def pair(scene, pos, vel, diam, seed=3, **kw):
    return {
        s: utube.Simulation(
            scene, seed=seed, positions=pos, velocities=vel, diameters=diam, sort=s, **kw
        )
        for s in ("cells", "off")
    }


def test_sorted_and_unsorted_runs_follow_one_trajectory_grain_by_grain():
    scene, pos, vel, diam = shuffled_fill()
    sims = pair(scene, pos, vel, diam)
    on, off = sims["cells"], sims["off"]
    assert (on.sort, off.sort) == ("cells", "off")
    n = on.n_grains
    moved_slots = []
    for _ in range(4):
        for s in sims.values():
            s.step(500)
        slots = np.array(on._engine.slots)
        assert sorted(slots.tolist()) == list(range(n))  # a permutation
        moved_slots.append(int(np.sum(slots != np.arange(n))))
        np.testing.assert_array_equal(off._engine.slots, np.arange(n))
        np.testing.assert_allclose(on.positions, off.positions, rtol=0, atol=ROUND_OFF)
        np.testing.assert_allclose(on.velocities, off.velocities, rtol=0, atol=1e3 * ROUND_OFF)
        np.testing.assert_array_equal(on.diameters, diam)
        assert {tuple(c) for c in on.contacts().tolist()} == {
            tuple(c) for c in off.contacts().tolist()
        }
        np.testing.assert_array_equal(on.wall_candidates(), off.wall_candidates())
        np.testing.assert_allclose(
            on.get_state().reference_positions, off.get_state().reference_positions, atol=1e-9
        )
    # The order was far from the identity throughout, and renewed many times.
    assert min(moved_slots) > n // 2
    assert on.diagnostics().neighbour_builds >= 10
    assert on.diagnostics().neighbour_builds == off.diagnostics().neighbour_builds
    assert on.diagnostics().wall_collisions == off.diagnostics().wall_collisions
    assert on.kinetic_energy() == pytest.approx(off.kinetic_energy(), rel=1e-9)


def test_the_rough_walls_draw_by_grain_id_not_by_slot():
    """Wall collisions are the only random part: were their draws keyed by slot, the
    two runs would part at the first collision by O(1), not by round-off."""
    scene, pos, vel, diam = shuffled_fill(seed=4, poly=False)
    sims = pair(scene, pos, vel, diam, seed=4)
    for s in sims.values():
        s.step(1500)
    assert sims["cells"].diagnostics().wall_collisions > 50
    np.testing.assert_allclose(
        sims["cells"].velocities, sims["off"].velocities, rtol=0, atol=1e3 * ROUND_OFF
    )


def test_sorted_runs_repeat_their_bits_for_any_thread_count():
    scene, pos, vel, diam = shuffled_fill()
    runs = []
    for threads in (1, 2, 1):
        sim = utube.Simulation(
            scene, seed=3, positions=pos, velocities=vel, diameters=diam, threads=threads
        )
        sim.step(1200)
        runs.append((sim.positions.copy(), sim.velocities.copy(), np.array(sim._engine.slots)))
    for r in runs[1:]:
        for a, b in zip(runs[0], r):
            np.testing.assert_array_equal(a, b)


def test_a_restored_sorted_state_continues_bit_for_bit():
    """The order is a function of the list's reference positions and the ids, so a
    saved state finds it again and the restart repeats the same sums."""
    scene, pos, vel, diam = shuffled_fill()
    a = utube.Simulation(scene, seed=3, positions=pos, velocities=vel, diameters=diam)
    a.step(700)
    state, slots = a.get_state(), np.array(a._engine.slots)
    assert np.sum(slots != np.arange(a.n_grains)) > a.n_grains // 2
    a.step(800)
    b = utube.Simulation(scene, seed=3, positions=pos, velocities=vel, diameters=diam)
    b.set_state(state)
    np.testing.assert_array_equal(b._engine.slots, slots)
    b.step(800)
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.velocities, b.velocities)
    np.testing.assert_array_equal(a.forces, b.forces)


def test_writes_through_the_views_reach_the_right_grain():
    scene, pos, vel, diam = shuffled_fill()
    sims = pair(scene, pos, vel, diam)
    for s in sims.values():
        s.step(300)
    k = int(np.argmax(sims["off"].positions[:, 1]))  # the top grain: free to move
    for s in sims.values():
        s.velocities[k] = (0.0, 3.0)
        s.positions[k, 0] += 0.01
        s.step(300)
    on, off = sims["cells"], sims["off"]
    assert off.positions[k, 1] > pos[k, 1]  # it flew
    np.testing.assert_allclose(on.positions, off.positions, rtol=0, atol=ROUND_OFF)


def test_errors_name_the_grain_by_id():
    scene, pos, vel, diam = shuffled_fill()
    sim = utube.Simulation(scene, seed=3, positions=pos, velocities=vel, diameters=diam)
    sim.step(200)
    k = int(np.flatnonzero(np.array(sim._engine.slots) != np.arange(sim.n_grains))[7])
    sim.positions[k] = (-50.0, 5.0)
    with pytest.raises(utube.SimulationError, match=rf"grain {k} left the container"):
        sim.step(1)
    sim.positions[k] = (np.nan, 5.0)
    with pytest.raises(utube.SimulationError, match=rf"non-finite state .*grain {k} "):
        sim.step(1)


def test_sort_choice_and_its_errors(tmp_path):
    scene = small_utube()
    assert utube.Simulation(scene).sort == "cells"
    with pytest.raises(ValueError, match=r"sort = 'hilbert' is invalid: must be 'cells' or 'off'"):
        utube.Simulation(scene, sort="hilbert")
    code = (
        "import utube; from utube.scenes import paper; print(utube.Simulation(paper('fig2a')).sort)"
    )
    env = dict(os.environ, UTUBE_SORT="off")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "off"
    env["UTUBE_SORT"] = "morton"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode != 0
    assert "UTUBE_SORT='morton' is not one of 'cells', 'off'" in out.stderr


@pytest.mark.parametrize("sort", ["cells", "off"])
def test_a_run_file_records_the_order(tmp_path, sort):
    import h5py

    sim = utube.Simulation(utube.scenes.demo(), sort=sort)
    sim.run(0.01, sample_interval=0.005, out=tmp_path / "run.h5", progress=False)
    with h5py.File(tmp_path / "run.h5") as f:
        segments = [s.decode() if isinstance(s, bytes) else s for s in f.attrs["utube_segments"]]
    assert segments and all(f"sort {sort}," in s for s in segments)
