"""The readings of the paper as scene options (docs/model.md, "Readings of the paper"):
each against an analytic result of its own, and each in a short shaken run in which
no disc escapes or ends inside a wall."""

import math

import numpy as np
import pytest
from conftest import Pair, box_scene, small_utube

import utube
from utube import physics

M = physics.grain_mass(1.27)


def _thrown_at_floor(e_w, dt, dashpot="half_step", phase=0.0):
    """A disc thrown down at unit speed at the floor of a box, gravity off, touching it
    ``phase`` of a step into a step: the speed it leaves with."""
    scene = box_scene(dt=dt, wall_model="soft", e_w=e_w, mu=0.0, n=1, dashpot=dashpot)
    y0 = 0.52 + phase * dt
    sim = utube.Simulation(scene, positions=[[5.0, y0]], velocities=[[0.0, -1.0]])
    t_wall = math.pi / math.sqrt(20000.0 / M)  # longer than the damped contact
    sim.step(int(round((0.02 + 2 * t_wall) / dt)))
    assert sim.positions[0, 1] > 0.5  # it left the wall
    return float(sim.velocities[0, 1])


@pytest.mark.parametrize("dashpot", ["half_step", "predicted"])
@pytest.mark.parametrize("e_w", [0.9, 0.5, 0.1])
def test_soft_wall_restitution_is_e_w(e_w, dashpot):
    """walls.model = "soft": the normal dashpot is set so that a disc's restitution on
    the wall is e_w. The integration error is first order: at exit the literal dashpot
    force is -gamma_w m v_out (attractive), so where the last step of contact falls
    moves v_out by up to gamma_w v_out dt, and the half-step dashpot velocity adds a
    bias of that order. Over six entry phases the error stays below 2 gamma_w dt, at
    dt = 4e-5 and at dt = 1e-5, where that bound is four times smaller."""
    gamma_w = physics.soft_wall_gamma_n(20000.0, e_w, M)
    for dt in (4e-5, 1e-5):
        errs = [
            abs(_thrown_at_floor(e_w, dt, dashpot, ph) / e_w - 1) for ph in (np.arange(6) + 0.5) / 6
        ]
        assert max(errs) < 2 * gamma_w * dt, (e_w, dt, errs)


def test_soft_wall_gamma_closed_form():
    """The dashpot rate solves exp(-gamma t_c / 2) = e_w with t_c of the damped wall
    contact, and vanishes for e_w = 1."""
    for e_w in (0.05, 0.3, 0.9):
        g = physics.soft_wall_gamma_n(20000.0, e_w, M)
        t_c = math.pi / math.sqrt(20000.0 / M - g * g / 4)
        assert math.exp(-g * t_c / 2) == pytest.approx(e_w, rel=1e-12)
    assert physics.soft_wall_gamma_n(20000.0, 1.0, M) == 0.0


def test_sliding_on_a_soft_frictional_floor_decelerates_at_mu_g():
    """A disc sliding on a soft floor with walls.mu = 0.3 under gravity: while the
    Coulomb cap binds (gamma_s m |v| > mu m g, |v| > mu g / gamma_s = 0.015) it slows
    at mu g; the normal force is its weight once the landing has settled."""
    mu = 0.3
    scene = box_scene(L=40.0, dt=1e-4, g=1.0, wall_model="soft", e_w=0.5, n=1, mu=0.5).replace(
        walls={"mu": mu}
    )
    rest = 0.5 - M / 20000.0  # the floor's spring carries the weight
    sim = utube.Simulation(scene, positions=[[2.0, rest]], velocities=[[1.0, 0.0]])
    sim.step(2000)  # 0.2 t0: any transient of the start is gone
    t0, v0 = sim.t, sim.velocities[0, 0]
    sim.step(20000)  # 2 t0 more, still sliding (v > 0.3)
    t1, v1 = sim.t, sim.velocities[0, 0]
    assert v1 > 0.2
    assert (v0 - v1) / (t1 - t0) == pytest.approx(mu * 1.0, rel=2e-3)
    # ... and a frictionless floor does not slow it
    still = utube.Simulation(
        scene.replace(walls={"mu": 0.0}), positions=[[2.0, rest]], velocities=[[1.0, 0.0]]
    )
    still.step(22000)
    assert still.velocities[0, 0] == pytest.approx(1.0, abs=1e-9)


def test_soft_walls_hold_a_shaken_bed():
    """Soft frictional walls: a shaken U-tube bed overlaps the walls by little (the
    walls' spring is the grains'), no centre ever crosses a wall, no disc escapes."""
    scene = small_utube(walls={"model": "soft"})
    sim = utube.Simulation(scene, seed=2)
    sim.settle()
    worst = 0.0
    for _ in range(20):
        sim.run(1.0, progress=False)
        worst = max(worst, sim.max_wall_overlap())
        pos = np.array(sim.positions)
        assert np.all(sim.container.inside(pos))
    # The bound, from the scene (d = m = g = 1): a disc stopped by the wall's spring from
    # the fastest impact, undamped, overlaps v sqrt(m / k_n); the column of the bed above
    # it adds its weight at the drive's peak, H m g (1 + Gamma) / k_n. The fastest impact:
    # a disc thrown up at A omega and caught 2A lower with the floor rising at A omega,
    # v = A omega + sqrt((A omega)^2 + 4 g A). Here 0.14 of the radius; the sampled
    # overlaps reach 0.02-0.06 on the three paths (the trajectories differ in their bits).
    k_n, d = scene.contact.k_n, scene.drive
    a_w = d.amplitude * d.omega
    v = a_w + math.sqrt(a_w**2 + 4 * d.amplitude)
    gamma = d.amplitude * d.omega**2
    bound = (v / math.sqrt(k_n) + scene.grains.fill_height * (1 + gamma) / k_n) / 0.5
    assert 0 < worst < bound  # fraction of the radius


def _lab_floor_hit(frame):
    """One disc falling onto the floor of a shaken box with specular elastic walls:
    the half-step velocities just before and after the wall rule, and the tube's
    velocity at that half step."""
    scene = box_scene(dt=1e-3, g=1.0, wall_model="specular", e_w=1.0, n=1, drive=True)
    scene = scene.replace(walls={"frame": frame})
    sim = utube.Simulation(scene, positions=[[5.0, 0.9]], velocities=[[0.3, -1.0]])
    drive = scene.drive
    dt, h = scene.dt, scene.dt / 2

    def g_eff(t):
        return -(1.0 + drive.amplitude * drive.omega**2 * math.sin(drive.omega * t))

    for _ in range(2000):
        t, vy = sim.t, float(sim.velocities[0, 1])
        sim.step(1)
        if sim.velocities[0, 1] > 0 > vy:
            v_half = vy + h * g_eff(t)  # the velocity the rule saw
            v_after = float(sim.velocities[0, 1]) - h * g_eff(t + dt)  # what it gave
            v_tube = -drive.amplitude * drive.omega * math.cos(drive.omega * (t + h))
            return v_half, v_after, v_tube
    raise AssertionError("no wall hit")


def test_specular_rule_in_the_tube_and_in_the_lab_frame():
    """walls.frame: the specular rule with e_w = 1 reverses the normal velocity in the
    frame it sees: v' = -v relative to the tube, or v'_lab = -v_lab with
    v_lab = v + V_tube (the tube's velocity at that half step)."""
    v, v_after, _ = _lab_floor_hit("tube")
    assert v_after == pytest.approx(-v, rel=1e-12)
    v, v_after, v_tube = _lab_floor_hit("lab")
    assert abs(v_tube) > 0.5  # the tube is moving: the frames differ
    assert v_after + v_tube == pytest.approx(-(v + v_tube), rel=1e-12)


def test_lab_frame_equals_tube_frame_while_the_tube_is_still():
    """Without the drive the tube does not move: both frames give the same bits; with
    it they do not."""
    out = {}
    for drive in ("none", "sine"):
        for frame in ("tube", "lab"):
            scene = small_utube(walls={"frame": frame}, drive={"waveform": drive})
            sim = utube.Simulation(scene, seed=4)
            sim.step(3000)
            out[drive, frame] = np.array(sim.positions)
    np.testing.assert_array_equal(out["none", "tube"], out["none", "lab"])
    assert not np.array_equal(out["sine", "tube"], out["sine", "lab"])


@pytest.mark.parametrize("trigger", ["approach", "contact"])
def test_trigger_approach_or_every_contact_step(trigger):
    """A disc overlapping the floor while moving away from it: with "approach" it is
    only put back; with "contact" the rough rule fires anyway, giving it a speed
    e_w |v| in a random direction away from the wall."""
    scene = box_scene(dt=1e-4, wall_model="rough", e_w=0.5, n=1).replace(walls={"trigger": trigger})
    sim = utube.Simulation(scene, positions=[[5.0, 0.499]], velocities=[[0.4, 0.3]])
    sim.step(1)
    v = np.array(sim.velocities[0])
    if trigger == "approach":
        np.testing.assert_allclose(v, [0.4, 0.3], rtol=0, atol=1e-15)
    else:
        assert np.hypot(*v) == pytest.approx(0.5 * 0.5, rel=1e-12)
        assert v[1] >= 0
    assert sim.positions[0, 1] >= 0.5 - 1e-12


def test_every_step_rough_trigger_holds_a_shaken_bed():
    """The hard-wall readings and the grain-mass dashpots in a short shaken run: no disc
    escapes or ends inside a wall."""
    for changes in (
        {"walls": {"trigger": "contact"}},
        {"walls": {"frame": "lab"}},
        {"contact": {"dashpot_mass": "grain"}},
    ):
        sim = utube.Simulation(small_utube(**changes), seed=1)
        sim.settle()
        sim.run(10.0, progress=False)
        pos = np.array(sim.positions)
        assert np.all(sim.container.inside(pos))
        assert (sim.container.clearance(pos) - 0.5 * sim.diameters).min() > -1e-9


def test_grain_mass_dashpot_gives_its_closed_form():
    """contact.dashpot_mass = "grain": the dashpots multiply m = 2 m_r, so the relative
    coordinate obeys x'' = -(k_n/m_r) x - 2 gamma_n x': t_col = pi / sqrt(k_n/m_r -
    gamma_n^2) and eps_n = exp(-gamma_n t_col), i.e. contact_time/restitution with
    2 gamma_n; the reduced-mass values are not it."""
    m_r = M / 2
    scene = box_scene(dt=5e-5, gamma_s=0.0, mu=0.0, dashpot="predicted").replace(
        contact={"dashpot_mass": "grain"}
    )
    before, after, t_contact = Pair(scene, v_n=1.0).collide()
    eps = -after[0] / before[0]
    t_col = math.pi / math.sqrt(20000.0 / m_r - 20.0**2)
    assert t_col == pytest.approx(utube.contact_time(20000.0, 40.0, m_r), rel=1e-12)
    assert eps == pytest.approx(math.exp(-20.0 * t_col), rel=2e-3)
    assert t_contact == pytest.approx(t_col, rel=2e-3)
    assert abs(eps / utube.restitution(20000.0, 20.0, m_r) - 1) > 0.05
    assert scene.t_col == pytest.approx(t_col, rel=1e-12)


def test_grain_mass_dashpot_tightens_the_stability_limit():
    base = utube.scenes.paper("fig2a")
    grain = base.replace(contact={"dashpot_mass": "grain"})
    assert grain.stability_limit < base.stability_limit


# ---- the round bottom -------------------------------------------------------------------
def _round(sagitta=1e-3, **changes):
    return utube.scenes.paper("fig2a").replace(
        container={"bottom": "round", "bend_sagitta": sagitta}, **changes
    )


def test_round_bottom_geometry():
    """Outer wall a half circle of radius L_x/2, partition bottom one of radius
    L_x/2 - d_t, about (L_x/2, L_x/2): every vertex on its circle, every chord within
    bend_sagitta of it, and the fewest facets that achieve that."""
    scene = _round()
    c = scene.container
    R1, R2, xc = c.L_x / 2, c.L_x / 2 - c.d_t, c.L_x / 2
    outline, segs, corners = utube.simulation.make_container(scene).arrays()
    below = outline[outline[:, 1] < xc + 1e-9]
    r = np.hypot(below[:, 0] - xc, below[:, 1] - xc)
    on1, on2 = np.isclose(r, R1, atol=1e-12), np.isclose(r, R2, atol=1e-12)
    assert np.all(on1 | on2)
    for R, on in ((R1, on1), (R2, on2)):
        pts = below[on]
        n = len(pts) - 1
        half = math.pi / (2 * n)
        assert R * (1 - math.cos(half)) <= c.bend_sagitta * (1 + 1e-12)
        assert R * (1 - math.cos(math.pi / (2 * (n - 1)))) > c.bend_sagitta  # fewest
    # the partition's facets meet at convex vertices: corners
    assert len(corners) == int(on2.sum()) + 0  # one per vertex of the inner arc
    assert scene.container.bottom_height == pytest.approx(xc)


def _bowl(sagitta, a0=0.3, T=40.0):
    """One disc sliding in the bend's outer half circle (soft walls, mu = 0,
    e_w = 0.5), no drive: angle, radial deviation and energy every 0.02 t0."""
    scene = _round(
        sagitta,
        walls={"model": "soft", "mu": 0.0, "e_w": 0.5},
        contact={"mu": 0.0, "gamma_n": 0.0, "gamma_s": 0.0},
        drive={"waveform": "none"},
        grains={"n": 1},
    )
    R, r = scene.container.L_x / 2, 0.5
    p = [[R + (R - r) * math.sin(a0), R - (R - r) * math.cos(a0) + 1e-3]]
    sim = utube.Simulation(scene, positions=p)
    out = []
    for _ in range(int(T / 0.02)):
        sim.step(200)
        q = sim.positions[0]
        out.append(
            (
                sim.t,
                math.atan2(q[0] - R, R - q[1]),
                math.hypot(q[0] - R, q[1] - R) - (R - r),
                sim.total_energy(),
            )
        )
    return np.array(out), R - r


def test_round_bottom_facets_are_not_felt():
    """With chords within 1e-3 d of the circle (the default), a disc sliding in the
    bend follows the circle: (1) its centre stays within the sagitta plus its static
    overlap of the true path; (2) it swings with the period of a pendulum of length
    R - r (half period 2 sqrt(L/g) K(sin^2(a0/2))) to 0.1 %; (3) what the facets' kinks dissipate
    through the normal dashpot shrinks with the sagitta and is below 2 % of the swing's
    energy per 20 t0 at the default."""
    from scipy.special import ellipk

    data, L = _bowl(1e-3)
    t, ang, dev, energy = data.T
    late = t > 10
    assert np.abs(dev[late]).max() < 1.2e-3 + 2 * M / 20000.0
    k = np.flatnonzero(np.sign(ang[:-1]) != np.sign(ang[1:]))
    cross = t[k] - ang[k] / (ang[k + 1] - ang[k]) * 0.02
    assert len(cross) >= 3
    half_period = float(np.mean(np.diff(cross)))
    # 1e-3: the finite-amplitude term it must resolve is a0^2/16 = 0.56 % (a0 = 0.3);
    # measured -0.02 %, most of it the amplitude's decay to 0.296 by the facets' losses
    # (-0.013 %); Verlet's period error (w dt)^2/24 and the sampling are far smaller.
    assert half_period == pytest.approx(2 * math.sqrt(L) * ellipk(math.sin(0.15) ** 2), rel=1e-3)
    swing = L * (1 - math.cos(0.3)) * M
    half = len(t) // 2
    losses = {}
    for sag in (1e-2, 1e-3, 1e-4):
        e = _bowl(sag)[0][:, 3] if sag != 1e-3 else energy
        losses[sag] = (e[half] - e[-1]) / swing
    assert losses[1e-2] > losses[1e-3] > losses[1e-4] > 0
    assert losses[1e-3] < 0.02


@pytest.mark.parametrize("walls", [{"model": "rough"}, {"model": "soft"}])
def test_round_bottom_keeps_a_shaken_bed_inside(walls):
    """A round-bottom U-tube (smaller than the paper's) shaken: no disc outside the
    outline; with hard walls no disc inside a wall either."""
    scene = small_utube(container={"bottom": "round", "h_b": None}, walls=walls)
    sim = utube.Simulation(scene, seed=3)
    sim.settle(max_time=20.0)
    for _ in range(10):
        sim.run(1.0, progress=False)
        pos = np.array(sim.positions)
        assert np.all(sim.container.inside(pos))
        clear = (sim.container.clearance(pos) - 0.5 * sim.diameters).min()
        assert clear > (-1e-9 if walls["model"] == "rough" else -0.05)


def test_round_bottom_arms_begin_at_the_bend():
    scene = _round()
    sim = utube.Simulation(scene, seed=0)
    left, right = sim.arm_counts()
    assert left == right > 0
    assert abs(sim.height_difference()) < 0.5


# ---- validation ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    "changes, match",
    [
        ({"walls": {"model": "soft", "frame": "lab"}}, "walls.frame"),
        ({"walls": {"model": "soft", "trigger": "contact"}}, "walls.trigger"),
        ({"walls": {"model": "soft", "e_w": 0.0}}, "walls.e_w"),
        ({"walls": {"k_n": 100.0}}, "walls.k_n.*only used with walls.model = 'soft'"),
        ({"walls": {"model": "soft", "mu": -1.0}}, "walls.mu"),
        ({"walls": {"frame": "moving"}}, "walls.frame"),
        ({"walls": {"trigger": "always"}}, "walls.trigger"),
        ({"contact": {"dashpot_mass": "heavy"}}, "contact.dashpot_mass"),
        ({"container": {"bottom": "curved"}}, "container.bottom"),
        ({"container": {"bottom": "round", "h_b": 5.0}}, "container.h_b"),
        ({"container": {"bottom": "round", "bend_sagitta": 0.5}}, "container.bend_sagitta"),
    ],
)
def test_reading_options_are_validated(changes, match):
    with pytest.raises(utube.SceneError, match=match):
        utube.scenes.paper("fig2a").replace(**changes)


def test_reading_options_round_trip_through_toml(tmp_path):
    scene = utube.scenes.paper("fig2b").replace(
        walls={"model": "soft", "mu": 0.2, "k_n": 10000.0},
        contact={"dashpot_mass": "grain"},
        container={"bottom": "round"},
    )
    scene.to_toml(tmp_path / "s.toml")
    assert utube.Scene.from_toml(tmp_path / "s.toml") == scene
    assert scene.wall_k_n == 10000.0 and scene.wall_mu == 0.2 and scene.wall_gamma_s == 20.0


def test_every_scene_field_reaches_the_engine():
    """The typed boundary: the engine's Config, read back, holds the scene's fields."""
    from utube import _core

    scene = utube.scenes.paper("fig2b").replace(
        walls={"model": "soft", "e_w": 0.7, "mu": 0.2, "k_n": 15000.0, "gamma_s": 5.0},
        contact={
            "k_n": 21000.0,
            "gamma_n": 21.0,
            "gamma_s": 19.0,
            "mu": 0.4,
            "dashpot_mass": "grain",
        },
        drive={"amplitude": 5.0, "omega": 0.5},
        gravity={"g": 0.9},
        integrator={
            "dt": 2e-4,
            "skin": 0.25,
            "max_overlap": 0.4,
            "precision": "mixed",
            "dashpot_velocity": "predicted",
        },
    )
    sim = utube.Simulation(scene, seed=7)
    cfg = sim.engine_config
    c = cfg.contact
    assert (c.k_n, c.gamma_n, c.gamma_s, c.mu) == (21000.0, 21.0, 19.0, 0.4)
    assert c.dashpot_mass == _core.DashpotMass.grain
    w = cfg.walls
    assert (w.model, w.e_w, w.k_n, w.gamma_s, w.mu) == (
        _core.WallModel.soft,
        0.7,
        15000.0,
        5.0,
        0.2,
    )
    assert (w.frame, w.trigger) == (_core.WallFrame.tube, _core.WallTrigger.approach)
    d = cfg.drive
    assert (d.g, d.amplitude, d.omega, d.enabled) == (0.9, 5.0, 0.5, True)
    assert (cfg.dt, cfg.skin, cfg.max_overlap, cfg.seed) == (2e-4, 0.25, 0.4, 7)
    assert cfg.precision == _core.Precision.mixed
    assert cfg.dashpot == _core.DashpotVelocity.predicted
    a = cfg.arms
    assert a.defined and (a.left_x1, a.right_x0, a.y0) == (11.0, 35.7 - 11.0, 11.0)
    with pytest.raises(TypeError):
        _core.ContactParams(k_n=1.0, gamma_n=1.0, gamma_s=1.0, mu=0.1)  # a field left out
    with pytest.raises(TypeError):
        _core.Drive(g=1.0, amplitude=1.0, omega=1.0, enabled=True, omgea=2.0)  # misspelt
