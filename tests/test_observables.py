"""dy_surface, the free-surface height difference (utube.observables), on constructed
states whose surface heights are known."""

import numpy as np
import pytest

import utube
from utube.observables import surface_height_difference, surface_heights

ARMS = (0.0, 6.0, 10.0, 16.0, 4.0)  # left x in [0, 6], right x in [10, 16], arms above y = 4


def column(x0, width, y0, rows, d=1.0):
    """A square-packed column of touching discs: centres at x0 + d/2 + i d,
    y0 + d/2 + j d; its top is at y0 + rows d."""
    xs = x0 + d / 2 + d * np.arange(int(width / d))
    ys = y0 + d / 2 + d * np.arange(rows)
    return np.array([(x, y) for y in ys for x in xs])


def test_flat_columns():
    pos = np.vstack([column(0, 6, 4, 10), column(10, 6, 4, 7)])
    hl, hr = surface_heights(pos, 1.0, ARMS)
    assert hl == pytest.approx(14.0) and hr == pytest.approx(11.0)
    assert surface_height_difference(pos, 1.0, ARMS) == pytest.approx(3.0)


def test_thrown_up_grains_and_loose_ones_do_not_count():
    """A grain in flight above the left surface and a cluster of two stuck high on the
    right wall are not connected to their arm's bed."""
    bed = np.vstack([column(0, 6, 4, 10), column(10, 6, 4, 7)])
    loose = np.array([[2.5, 20.0], [15.5, 30.0], [15.5, 31.0]])
    pos = np.vstack([bed, loose])
    assert surface_heights(pos, 1.0, ARMS) == pytest.approx((14.0, 11.0))
    # a grain just touching the surface (gap below the tolerance) does count
    resting = np.vstack([bed, [[2.5, 14.5 + 0.05]]])
    hl, _ = surface_heights(resting, 1.0, ARMS)
    assert hl == pytest.approx((14.0 * 5 + 15.05) / 6)


def test_a_step_in_the_surface_is_averaged_across_the_arm():
    left = np.vstack([column(0, 3, 4, 10), column(3, 3, 4, 6)])  # half at 14, half at 10
    right = column(10, 6, 4, 8)
    pos = np.vstack([left, right])
    assert surface_heights(pos, 1.0, ARMS) == pytest.approx((12.0, 12.0))
    assert surface_height_difference(pos, 1.0, ARMS) == pytest.approx(0.0)


def test_channel_grains_and_polydisperse_tops():
    """Grains below the arms' lower end (the channel) are not in an arm; disc tops use
    each grain's own radius."""
    pos = np.vstack([column(0, 6, 4, 5), column(10, 6, 4, 5), column(0, 16, 0, 4)])
    d = np.ones(len(pos))
    hl, hr = surface_heights(pos, d, ARMS)
    assert hl == pytest.approx(9.0) and hr == pytest.approx(9.0)
    top_left = np.flatnonzero((pos[:, 0] < 6) & (pos[:, 1] > 8))
    d2 = d.copy()
    d2[top_left] = 1.2  # bigger discs on top, same centres: tops rise by 0.1
    assert surface_heights(pos, d2, ARMS)[0] == pytest.approx(9.1)


def test_empty_arm_and_box():
    pos = column(0, 6, 4, 3)
    hl, hr = surface_heights(pos, 1.0, ARMS)
    assert hl == pytest.approx(7.0) and np.isnan(hr)
    assert np.isnan(surface_height_difference(pos, 1.0, None))
    with pytest.raises(ValueError, match="bin_width"):
        surface_heights(pos, 1.0, ARMS, bin_width=0.0)


def test_simulation_records_dy_surface():
    """In a settled unbalanced tube the surfaces differ by about twice Delta y (a
    uniform column's centre of mass sits at half its height), and every sample of a
    run carries it."""
    scene = utube.scenes.demo()
    sim = utube.Simulation(scene, seed=0)
    sim.settle()
    dy, dys = sim.height_difference(), sim.surface_height_difference()
    assert dy > 4 and dys == pytest.approx(2 * dy, rel=0.1)
    series = sim.run(3.0, sample_interval=1.0, progress=False)
    assert np.all(np.isfinite(series.dy_surface)) and len(series.dy_surface) == 4
    assert series.dy_surface[0] == pytest.approx(dys)
    fit_input = utube.TimeSeries(
        t=series.t,
        dy=series.dy,
        n_left=series.n_left,
        n_right=series.n_right,
        kinetic_energy=series.kinetic_energy,
    )
    assert np.all(np.isnan(fit_input.dy_surface))  # not recorded: NaN, not zeros
