"""Same scene and seed: the same bits. Another seed: another run."""

import numpy as np
from conftest import small_utube

import utube


def shaken(seed, steps=3000):
    sim = utube.Simulation(small_utube(), seed=seed)
    sim.settle(max_time=2.0)
    sim.step(steps)
    return sim


def test_same_seed_bit_identical():
    a, b = shaken(4), shaken(4)
    assert a.step_count == b.step_count
    assert np.array_equal(a.positions, b.positions)
    assert np.array_equal(a.velocities, b.velocities)
    assert a.diagnostics().wall_collisions == b.diagnostics().wall_collisions > 0


def test_other_seed_differs():
    a, b = shaken(4), shaken(5)
    assert not np.array_equal(a.positions, b.positions)


def test_step_chunking_does_not_change_the_bits():
    """step(n) in one call or in pieces: the same trajectory."""
    a = utube.Simulation(small_utube(), seed=2)
    b = utube.Simulation(small_utube(), seed=2)
    a.step(600)
    for _ in range(6):
        b.step(100)
    assert np.array_equal(a.positions, b.positions)
    assert np.array_equal(a.velocities, b.velocities)


def test_views_are_zero_copy_and_writes_are_seen():
    sim = utube.Simulation(small_utube(), seed=0)
    pos = sim.positions
    assert pos.shape == (sim.n_grains, 2) and pos.dtype == np.float64
    assert not pos.flags.owndata and np.shares_memory(pos, sim.positions)
    sim.step(5)
    assert np.array_equal(pos, sim.positions)  # the view follows the engine
    before = sim.positions[0].copy()
    sim.velocities[0] = (0.0, 0.5)  # a write through the view is picked up
    sim.step(1)
    assert sim.positions[0, 1] > before[1]
    assert not sim.forces.flags.writeable


def test_step_releases_the_gil():
    """While one thread is inside step(), Python code in another keeps running. The
    main thread timestamps its ticks; the worker timestamps the step's window (just
    before the call and just after it returns). Released, the ticks fill the window:
    no gap between them is more than a fraction of it. Were the GIL held through
    step(), the main thread could run only before and after the call, so the window
    would hold one gap nearly as long as the step itself (counting ticks alone cannot
    tell: the main thread loops for a whole switch interval around the call either
    way)."""
    import threading
    import time

    sim = utube.Simulation(small_utube(), seed=0)
    window = []

    def work():
        window.append(time.perf_counter())
        sim.step(20000)
        window.append(time.perf_counter())

    ticks = []
    worker = threading.Thread(target=work)
    worker.start()
    while worker.is_alive():
        ticks.append(time.perf_counter())
    worker.join()
    start, end = window
    inside = [t for t in ticks if start < t < end]
    gaps = np.diff([start, *inside, end])
    assert len(inside) > 100
    # A quarter of the window: a tick loop preempted by the OS on a shared machine loses
    # a scheduler slice (milliseconds); the step lasts a few hundred milliseconds.
    assert gaps.max() < 0.25 * (end - start), (gaps.max(), end - start)
