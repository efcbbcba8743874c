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


# ---- the definition's details (each pinned by the mutation check, docs/testing.md) ----------
def test_the_bed_is_the_arms_own_largest_cluster_whichever_arm_is_higher():
    """The right arm higher than the left: each arm's surface is its own bed's, even
    though the other arm's bed is the larger cluster (an arm is x inside it *and* y above
    the arms' lower end, not either)."""
    pos = np.vstack([column(0, 6, 4, 7), column(10, 6, 4, 10)])
    assert surface_heights(pos, 1.0, ARMS) == pytest.approx((11.0, 14.0))


def test_loose_grains_listed_first_do_not_count():
    """The bed is the cluster of the largest size, not every cluster up to its label:
    loose grains (a flier 0.3 d above the left surface: its gap is above the 0.1 d
    tolerance, and a stuck pair on the right) listed before the columns."""
    loose = np.array([[2.5, 14.5 + 0.3], [15.5, 30.0], [15.5, 31.0]])
    pos = np.vstack([loose, column(0, 6, 4, 10), column(10, 6, 4, 7)])
    assert surface_heights(pos, 1.0, ARMS) == pytest.approx((14.0, 11.0))


def test_links_use_each_pair_own_contact_distance():
    """Polydisperse: two grains are linked when r_ij < d_ij + 0.1 with their own
    d_ij = (d_i + d_j)/2, not the largest diameter: a small disc (d = 0.5) held 0.3 d
    above the column's top disc is not in the bed, while a big disc elsewhere in the arm
    sets the search radius to 1.6."""
    col = column(0, 6, 4, 10)
    small = [[2.5, 13.5 + 0.75 + 0.3]]  # the top disc's centre is at 13.5
    big = [[5.25, 14.25]]  # d = 1.5, resting on the column's top corner grain
    pos = np.vstack([col, small, big])
    d = np.concatenate([np.ones(len(col)), [0.5, 1.5]])
    r_big = np.hypot(*(np.array(big[0]) - col[-1]))
    assert r_big < 1.25 + 0.1  # the big disc is linked to the column
    hl, _ = surface_heights(pos, d, ARMS)
    tops = np.full(6, 14.0)
    tops[5] = 14.25 + 0.75  # the big disc's bin
    assert hl == pytest.approx(tops.mean())


def test_a_bed_in_flight_above_grains_left_behind():
    """Mid-flight the bed (the largest cluster) is above a few grains left on the floor:
    its surface counts, not the lowest cluster's."""
    left_behind = np.array([[0.5, 4.5], [1.5, 4.5], [4.5, 4.5]])
    flying = column(0, 6, 10, 8)
    pos = np.vstack([left_behind, flying])
    assert surface_heights(pos, 1.0, ARMS)[0] == pytest.approx(18.0)


def test_equal_clusters_tie_to_the_one_holding_the_lowest_grain():
    """Two clusters of the same size in an arm: the bed is the one holding the lowest
    grain, whatever the order of the grains; a two-grain arm too."""
    high = column(0, 6, 30, 2)  # listed first, at low x
    low = column(0, 6, 4, 2)
    for pos in (np.vstack([high, low]), np.vstack([low, high])):
        assert surface_heights(pos, 1.0, ARMS)[0] == pytest.approx(6.0)
    pair = np.array([[0.5, 40.0], [3.5, 4.5]])  # two far apart: no links at all
    assert surface_heights(pair, 1.0, ARMS)[0] == pytest.approx(5.0)


def test_bins_of_the_given_width_across_the_arm():
    """Columns alternately 6 and 8 rows high: in bins of 1 d the surface is their mean
    (11), in bins of 2 d each bin takes its higher column (12); the right arm alike."""
    tops = [6, 8, 6, 8, 6, 8]
    left = np.vstack([column(k, 1, 4, h) for k, h in enumerate(tops)])
    right = np.vstack([column(10 + k, 1, 4, h) for k, h in enumerate(tops)])
    pos = np.vstack([left, right])
    assert surface_heights(pos, 1.0, ARMS) == pytest.approx((11.0, 11.0))
    assert surface_heights(pos, 1.0, ARMS, bin_width=2.0) == pytest.approx((12.0, 12.0))


def test_arm_edges_are_inclusive():
    """A grain centred exactly on an arm's side or its lower end is in the arm (x in
    [x0, x1], y >= y0: docs/model.md)."""
    for x in (0.0, 6.0):
        assert surface_heights([[x, 4.0]], 1.0, ARMS)[0] == pytest.approx(4.5)
    assert surface_heights([[16.0, 4.0]], 1.0, ARMS)[1] == pytest.approx(4.5)


def test_the_tolerances_are_checked():
    pos = column(0, 6, 4, 3)
    for kwargs in ({"contact_tolerance": -0.01}, {"bin_width": -1.0}, {"bin_width": 0.0}):
        with pytest.raises(ValueError, match="contact_tolerance = .* must be >= 0 and bin_width"):
            surface_heights(pos, 1.0, ARMS, **kwargs)
    # zero tolerance is allowed: only overlapping discs link (these columns touch
    # exactly, r = d, so each disc is its own cluster and the lowest one is the bed)
    assert surface_heights(pos, 1.0, ARMS, contact_tolerance=0.0)[0] == pytest.approx(5.0)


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
