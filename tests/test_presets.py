"""The paper's presets (docs/reproduction.md): the fill, the settled state, Delta y before shaking."""

import numpy as np
import pytest

import utube


@pytest.fixture(scope="module")
def fig2a():
    sim = utube.Simulation(utube.scenes.paper("fig2a"), seed=0)
    res = sim.settle()
    return sim, res


def test_fig2a_parameters():
    s = utube.scenes.paper("fig2a")
    assert (s.container.L_x, s.container.L_y, s.container.d_t) == (35.7, 120.5, 11.0)
    assert (s.contact.k_n, s.contact.gamma_n, s.contact.gamma_s, s.contact.mu) == (
        20000,
        20,
        20,
        0.5,
    )
    assert (s.walls.e_w, s.drive.amplitude, s.drive.omega, s.dt) == (0.9, 6.83, 0.49, 1e-4)
    assert s.grains.mass == pytest.approx(0.997, abs=1e-3)
    assert s.drive.Gamma == pytest.approx(1.64, abs=0.01)


def test_fig2a_fill_and_settle(fig2a):
    sim, res = fig2a
    assert 1400 <= sim.n_grains <= 2000
    assert res.converged
    L_y = sim.scene.container.L_y
    left, right = sim.fill_heights()
    assert abs(left - L_y / 2) < 1.0 and abs(right - L_y / 2) < 1.0
    # docs/model.md: N = 1610; "the surfaces of both arms lie at 59.6-59.8 d" (measured
    # 59.71-59.72 on the avx2 and scalar paths); "settles in about 15 t0" (13.5-15.5)
    assert sim.n_grains == 1610
    assert 59.6 <= left <= 59.8 and 59.6 <= right <= 59.8
    assert 12.0 <= res.time <= 18.0
    assert abs(sim.height_difference()) < 0.5
    assert sim.t == 0.0
    assert sim.max_overlap() < 0.01  # k_n keeps static overlaps near 1 % (paper)
    radius = 0.5 * sim.diameters
    assert np.min(sim.container.clearance(sim.positions) - radius) > -1e-12


def test_fig2b_starts_unbalanced():
    sim = utube.Simulation(utube.scenes.paper("fig2b"), seed=0)
    n_a = utube.Simulation(utube.scenes.paper("fig2a"), seed=0).n_grains
    assert sim.n_grains == n_a  # the same grains, moved from one arm to the other
    sim.settle()
    # docs/model.md: "fig2b starts at Delta y = 20.66-20.71 d" (the paper: 20.86 d); the
    # vector path and the machine move it by their round-off, which settling amplifies
    assert 20.6 < sim.height_difference() < 20.8


def test_presets_exist_and_differ_where_the_paper_says():
    for name in utube.scenes.PRESETS:
        assert isinstance(utube.scenes.paper(name), utube.Scene)
    with pytest.raises(ValueError, match="unknown preset"):
        utube.scenes.paper("fig9")
    assert utube.scenes.paper_point("fig3", 5.5).container.L_x == pytest.approx(23.1)
    assert utube.scenes.paper_point("fig3", 16.67).container.L_x == pytest.approx(45.44)
    assert utube.scenes.paper_point("fig4", 3.16).grains.density == 3.16
    assert utube.scenes.paper_point("fig5", 0.05).walls.e_w == 0.05


def test_a_preset_that_is_not_the_paper_s_points_to_scenes_get():
    """Every preset `utube scenes` lists is either one of the paper's (scenes.paper) or
    named by paper's error with the call that gives it (scenes.get)."""
    for name in utube.scenes.names():
        if name in utube.scenes.PRESETS:
            continue
        with pytest.raises(ValueError) as err:
            utube.scenes.paper(name)
        msg = str(err.value)
        assert f"utube.scenes.get({name!r})" in msg and "fig2a" in msg
        assert utube.scenes.get(name) == getattr(utube.scenes, name)()
    with pytest.raises(ValueError) as err:
        utube.scenes.paper("fig9")
    assert all(n in str(err.value) for n in utube.scenes.names())
    assert "utube.scenes.get" in str(err.value)


def test_n_given_fills_both_arms_evenly():
    scene = utube.scenes.paper("fig2a").replace(grains={"n": 1000})
    sim = utube.Simulation(scene, seed=0)
    assert sim.n_grains == 1000
    nl, nr = sim.arm_counts()
    assert abs(nl - nr) <= 12 and nl > 0
