"""The interstitial gas (air.model = "darcy", docs/model.md "Interstitial air") against
closed forms: Carman-Kozeny's steady Darcy flux through a bed, the linear diffusion of a
pressure step into a static bed, the gas mass in a closed container, a bed at rest,
Kroll's porous piston, and the dry limit of a vanishing ambient pressure."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import utube
from utube import _core

S_SQUARE = math.pi / 6  # solid fraction of a square lattice of touching discs (spheres)


def carman_kozeny(s):
    """kappa / d^2 = eps^3 / (180 s^2), by hand (the tests do not take the engine's)."""
    return (1 - s) ** 3 / (180 * s**2)


def lattice(width, rows, y0=0.0):
    """Touching discs of diameter 1 on a square lattice filling [0, width] in x, from
    y0 up: every coordinate a multiple of 1/2, so no pair or wall overlaps."""
    x, y = np.meshgrid(np.arange(width) + 0.5, np.arange(rows) + 0.5 + y0)
    return np.stack([x.ravel(), y.ravel()], axis=1)


def bed_box(width, height, *, lid=False, air=None, **sections):
    """A box with soft frictionless walls (grains at contact distance feel nothing),
    no gravity and no drive unless given."""
    base = dict(
        container=dict(kind="box", L_x=float(width), L_y=float(height), lid=lid),
        walls=dict(model="soft", mu=0.0, e_w=0.5),
        gravity=dict(g=0.0),
        drive=dict(waveform="none"),
        integrator=dict(dt=1e-4),
        air=dict(model="darcy", cell_size=1.0, **(air or {})),
    )
    base.update(sections)
    return utube.Scene(**base)


# ---- the scene section ---------------------------------------------------------------
def test_air_fields_default_round_trip_and_errors():
    scene = utube.scenes.paper("fig2a")
    assert scene.air.model == "none" and not scene.air.enabled
    wet = scene.replace(air={"model": "darcy", "pressure": 6666.0})
    assert utube.Scene.from_toml(wet.to_toml()) == wet
    assert "[air]" in wet.to_toml()
    # Old scene files (no [air]) load as dry.
    old = scene.to_toml().split("[air]")[0]  # the last table
    assert "[output]" in old and utube.Scene.from_toml(old) == scene
    for field, value, allowed in [
        ("grain_diameter", 1e-7, ">= 1e-06"),
        ("pressure", 0.0, "> 0"),
        ("viscosity", -1.0, "> 0"),
        ("grain_density", 0.0, "> 0"),
        ("cell_size", 0.5, ">= 1.0"),
        ("gas_every", 0, ">= 1"),
        ("gas_every", 2.5, "whole number"),
        ("model", "lbm", "'none', 'darcy'"),
        ("coupling", "both", "'two_way', 'one_way'"),
    ]:
        with pytest.raises(utube.SceneError, match=f"air.{field} = .*{allowed}") as info:
            scene.replace(air={field: value})
        assert "\n" not in str(info.value)


def test_dimensionless_numbers_of_the_paper_scene():
    """Pi = P0 / (rho_s g d) and Lambda = P0 t0 / mu by hand, for 200 um glass in air."""
    n = utube.air.numbers(utube.scenes.paper("fig2a"))
    d, g = 200e-6, utube.air.G0
    t0 = math.sqrt(d / g)
    assert n.pressure_number == pytest.approx(101325 / (2500 * g * d), rel=1e-12)
    assert n.diffusion_number == pytest.approx(101325 * t0 / 1.8e-5, rel=1e-12)
    s = 2 / 3 * utube.air.BED_AREA_FRACTION
    kappa = carman_kozeny(s)  # below the Stokes cap
    assert n.permeability == pytest.approx(kappa, rel=1e-12)
    assert n.kroll_number == pytest.approx(n.stokes_number / (kappa * s), rel=1e-12)


def test_permeability_is_carman_kozeny_capped_at_stokes():
    for s in (0.2, 0.4, 0.55, 0.6):
        assert _core.air_permeability(s) == pytest.approx(carman_kozeny(s), rel=1e-14)
    # Dilute: each grain feels Stokes drag, kappa = d^2 / (18 s).
    for s in (1e-3, 0.01, 0.05):
        assert _core.air_permeability(s) == pytest.approx(1 / (18 * s), rel=1e-14)


# ---- steady Darcy flow ----------------------------------------------------------------
def test_steady_darcy_flow_through_a_bed_gives_the_carman_kozeny_flux():
    """A bed (one-way: the grains keep their velocity) rising at U in a box closed below
    and open above: the gas that fills the space it leaves flows through it at the
    superficial velocity U relative to it, so in its frame the gas crosses a fixed bed
    under the pressure gradient Darcy's law needs, dp/dy = U / (Lambda kappa) (p in
    P0, y in d), kappa = Carman-Kozeny at the square lattice's s = pi/6 (spheres in a
    layer d deep). The lattice repeats every cell, so the kernel deposits exactly that s
    in the bed's interior. Tolerance 1e-3: the face coefficient's pressure, p ~ 1 to
    a few 1e-5, and the gas's compression over the run, 1e-6 of U."""
    U = 0.02
    scene = bed_box(8, 40, air={"coupling": "one_way", "gas_every": 10})
    pos = lattice(8, 16, y0=2.0)
    sim = utube.Simulation(scene, positions=pos, velocities=np.tile([0.0, U], (len(pos), 1)))
    sim.step(3000)  # many times the bed's diffusion time, 0.004 t0
    lam = utube.air.numbers(scene).diffusion_number
    expected = U / (lam * carman_kozeny(S_SQUARE))
    air = sim.air
    xc, yc = air.centres
    por = air.porosity
    bottom = sim.positions[:, 1].min()
    rows = (yc > bottom + 3.0) & (yc < bottom + 12.0)  # interior: 3 cells from each face
    assert np.allclose(1 - por[rows], S_SQUARE, rtol=1e-12, atol=0)
    grad = np.diff(air.pressure[rows], axis=0) / np.diff(yc[rows])[:, None]
    assert np.allclose(grad, expected, rtol=1e-3)
    # The drag the grains would feel: the pressure gradient over their volume share.
    f = air.forces[:, 1] / sim.masses
    inner = (sim.positions[:, 1] > bottom + 4.0) & (sim.positions[:, 1] < bottom + 11.0)
    pi_ = utube.air.numbers(scene).pressure_number
    assert np.allclose(f[inner], -pi_ * expected / S_SQUARE, rtol=2e-3)


# ---- diffusion of a pressure step -------------------------------------------------------
def test_a_pressure_step_diffuses_into_a_static_bed_as_linear_diffusion():
    """A static bed filling a box open at the top, its gas at p = 1 + delta and the
    ambient at 1: eps dp/dt = Lambda div(kappa p grad p) linearised about p = 1 is the
    diffusion equation with D = kappa P0 / (mu eps), whose solution with no flux at
    the floor and p = 1 at the top y = H is
        p - 1 = delta sum_n 4 (-1)^n / ((2n+1) pi) cos((2n+1) pi y / 2H)
                exp(-(2n+1)^2 pi^2 D t / 4 H^2).
    Checked from lambda t = 1/4 (lambda = pi^2 D / 4H^2, the slowest mode's rate), when
    the profile is sqrt(D t) = H / pi = 7.6 cells wide, to 2e-3 of delta: the grid's
    second-order error on that width ((dy / 7.6)^2 / 12 = 1.4e-3, less later), the
    linearisation (relative O(delta) = 1e-3) and backward Euler's (lambda dt_g / 2 =
    5e-4)."""
    H, delta = 24, 1e-3
    # A viscous gas, so that the slowest mode decays over many gas steps.
    scene = bed_box(4, H, air={"coupling": "one_way", "gas_every": 1, "viscosity": 9e-4})
    sim = utube.Simulation(scene, positions=lattice(4, H))
    sim.step(0)
    n = utube.air.numbers(scene)
    D = n.diffusion_number * carman_kozeny(S_SQUARE) / (1 - S_SQUARE)
    rate = math.pi**2 * D / (4 * H**2)
    assert rate * scene.dt < 2e-3
    air = sim.air
    air.set_pressure(np.full(air.shape, 1.0 + delta))
    _, yc = air.centres
    for t_rate in (0.25, 0.5, 1.0, 2.0):
        sim.step(round(t_rate / rate / scene.dt) - sim.step_count)
        t = sim.t
        k = np.arange(200)
        m = (2 * k + 1) * math.pi / (2 * H)
        exact = delta * np.sum(
            4
            * (-1.0) ** k
            / ((2 * k + 1) * math.pi)
            * np.cos(np.outer(yc, m))
            * np.exp(-(m**2) * D * t),
            axis=1,
        )
        got = air.pressure[:, 1] - 1.0
        assert np.max(np.abs(got - exact)) < 2e-3 * delta, t_rate
        assert np.allclose(air.pressure - 1.0, got[:, None], rtol=0, atol=1e-12 * delta)


# ---- the gas mass ------------------------------------------------------------------------
def shaken_box(lid):
    """120 grains in a 12 x 30 box shaken hard (Gamma = 4.5) with the gas, stepped once."""
    scene = utube.Scene(
        container=dict(kind="box", L_x=12.0, L_y=30.0, lid=lid),
        grains=dict(n=120),
        drive=dict(amplitude=2.0, omega=1.5),
        air=dict(model="darcy", gas_every=10, cell_size=1.0),
    )
    sim = utube.Simulation(scene, seed=1)
    sim.step(0)
    return sim


def test_gas_mass_in_a_closed_container_is_conserved_while_grains_move():
    """The gas mass sum eps p V changes only by fluxes through faces, which cancel in
    pairs, and through open edges, which a closed box has none of: what remains is the
    round-off of the sums and of the solve, here below 1e-13 relative over 500 gas
    steps while shaken grains fly and land (the pressure itself varies by 1e-4)."""
    sim = shaken_box(lid=True)
    m0 = sim.air.mass()
    p_range = 0.0
    for _ in range(10):
        sim.step(500)
        p_range = max(p_range, np.nanmax(np.abs(sim.air.pressure - 1)))
        assert abs(sim.air.mass() / m0 - 1) < 1e-13
    assert p_range > 1e-6  # the grains did move the gas


def test_an_open_top_lets_the_gas_in_and_out():
    """The same box open at the top: the gas now leaves and enters there (the control
    of the test above: its sum is not conserved by construction)."""
    sim = shaken_box(lid=False)
    m0 = sim.air.mass()
    sim.step(3000)
    assert abs(sim.air.mass() / m0 - 1) > 1e-9


# ---- a bed at rest -------------------------------------------------------------------------
def test_a_bed_at_rest_feels_no_force_from_the_gas():
    """Grains at rest (no gravity, no contacts, two-way): the pressure stays exactly
    uniform and the force exactly zero; the gas has no weight in the model, so there is
    no hydrostatic gradient either."""
    scene = bed_box(8, 30, air={"gas_every": 5})
    sim = utube.Simulation(scene, positions=lattice(8, 12))
    sim.step(2000)
    assert np.all(sim.air.pressure[np.isfinite(sim.air.pressure)] == 1.0)
    assert np.all(sim.air.forces == 0.0)
    assert np.all(sim.velocities == 0.0)


def test_a_bed_at_rest_on_a_still_floor_feels_only_the_drag_of_its_residual_motion():
    """The stiff plug of the Kroll tests settled on the floor under gravity, drive off:
    what force the gas leaves is the Darcy drag of the grains' residual motion, at most
    a few times Kroll's drag rate beta times the fastest grain's speed (3: a grain's
    neighbourhood moves with it), here below 1e-5 of a grain's weight."""
    sim = utube.Simulation(
        plug_scene(1.0).replace(drive={"waveform": "none"}), positions=lattice(6, 20)
    )
    assert sim.settle(max_time=20, ke_per_grain=1e-12).converged
    sim.step(2000)
    v = np.abs(sim.velocities).max()
    f = np.abs(sim.air.forces / sim.masses[:, None]).max()
    assert f <= 3 * 1.0 * v
    assert f < 1e-5


# ---- Kroll's porous piston -------------------------------------------------------------------
GAMMA, OMEGA = 2.0, 1.0
T_OFF = (math.pi + math.asin(1 / GAMMA)) / OMEGA  # g_eff turns upward: the plug takes off


def kroll_flight(beta):
    """Kroll (1954): a rigid porous plug on a floor oscillating as -A sin(w t) takes off
    when the floor's acceleration A w^2 sin(w t) falls below -g; the gas then fills the
    gap under it through the plug, which in the incompressible limit costs the plug a
    force per unit mass beta h' (Darcy's pressure drop over the plug, mu H h' / kappa,
    over its mass per area rho_s s H):
        h'' = -(g + A w^2 sin(w t)) - beta h',  h(t_off) = h'(t_off) = 0,
    until it lands (h = 0). Integrated here with scipy, independently of utube."""

    def rhs(t, u):
        return [u[1], -(1 + GAMMA * math.sin(OMEGA * t)) - beta * u[1]]

    def land(t, u):
        return u[0] if t > T_OFF + 1e-6 else 1.0

    land.terminal, land.direction = True, -1
    return solve_ivp(
        rhs, (T_OFF, T_OFF + 20), [0, 0], events=land, dense_output=True, rtol=1e-10, atol=1e-12
    )


def plug_scene(beta, cell_size=1.0, pressure=101325.0):
    """A plug of touching discs (square lattice, 6 x 20: s = pi/6, height 20 d) on the
    floor of a tall open box, stiff (k_n = 1e5) and well damped so that it flies as a
    rigid body; the grain size set so that its Kroll number is beta."""
    kappa = carman_kozeny(S_SQUARE)
    st = beta * kappa * S_SQUARE  # beta = St / (kappa s)
    d = (1.8e-5 / (2500 * st * math.sqrt(utube.air.G0))) ** (2 / 3)
    return utube.Scene(
        container=dict(kind="box", L_x=6.0, L_y=50.0, lid=False),
        walls=dict(model="soft", mu=0.0, e_w=0.5),
        contact=dict(k_n=1e5, gamma_n=200.0),
        integrator=dict(dt=5e-5),
        drive=dict(amplitude=GAMMA / OMEGA**2, omega=OMEGA),
        air=dict(model="darcy", grain_diameter=d, cell_size=cell_size, pressure=pressure),
    )


def plug_height(scene):
    """The plug's centre of mass above where it rested, sampled every 0.02 t0 over its
    first flight."""
    sim = utube.Simulation(scene, positions=lattice(6, 20))
    sim.drive_enabled = False
    sim.step(round(6.0 / scene.dt))  # at rest: the same time with and without gas
    sim.drive_enabled = True
    sim.set_time_origin()
    y0 = sim.positions[:, 1].mean()
    ts, hs = [], []
    while sim.t < T_OFF + 4.7:
        sim.step(400)
        ts.append(sim.t)
        hs.append(sim.positions[:, 1].mean() - y0)
    return np.array(ts), np.array(hs)


def deviation(ts, hs, sol):
    m = (ts > T_OFF) & (ts < sol.t[-1])
    return np.max(np.abs(hs[m] - sol.sol(ts[m])[0])) / np.max(sol.sol(ts[m])[0])


_FLIGHTS = {}


def flight(beta, cell_size=1.0, pressure=101325.0):
    """plug_height of plug_scene, each computed once per session."""
    key = (beta, cell_size, pressure)
    if key not in _FLIGHTS:
        _FLIGHTS[key] = plug_height(plug_scene(beta, cell_size, pressure))
    return _FLIGHTS[key]


@pytest.fixture(scope="module")
def dry_plug():
    return plug_height(plug_scene(1.0).replace(air={"model": "none"}))


def test_a_dry_plug_flies_freely(dry_plug):
    """The control: without gas the plug's flight is free fall relative to the floor
    (beta = 0) to 1 %: the plug's elastic give, a few 1e-3 d, is what remains."""
    assert deviation(*dry_plug, kroll_flight(0.0)) < 0.01


@pytest.mark.parametrize("beta", [0.3, 1.0, 3.0])
def test_a_porous_plug_flies_as_krolls_porous_piston(beta, dry_plug):
    """Over a range of the air number: the plug's flight follows Kroll's ODE at its
    nominal beta to 10 % of its height. The rest is the coarse-graining of the plug's
    faces: the kernel spreads each over about 1.5 cells, where the gas that fills the
    gap comes from cells partly inside the plug and crosses less of it, so the plug's
    drag is low by O(1.5 dy / H) = 7 % (dy = 1 d, H = 20 d; steady flow through the same
    plug measures 4 %, and the deviation doubles at dy = 2). Free flight is far off."""
    ts, hs = flight(beta)
    sol = kroll_flight(beta)
    assert deviation(ts, hs, sol) < 0.10
    assert deviation(*dry_plug, sol) > 0.5


def test_kroll_deviation_is_the_grid_s_not_the_model_s():
    """The remaining deviation halves as the cells halve (dy = 2 -> 1): a resolution
    error of the plug's faces, converging to Kroll's piston."""
    sol = kroll_flight(3.0)
    fine = deviation(*flight(3.0), sol)
    coarse = deviation(*flight(3.0, cell_size=2.0), sol)
    assert fine < 0.65 * coarse


# ---- the dry limit ----------------------------------------------------------------------------
def test_as_the_ambient_pressure_goes_to_zero_the_run_approaches_the_dry_run(dry_plug):
    """The gas can push the plug with at most P0 times its area (a vacuum under it):
    an acceleration of at most Pi / (s H) (Pi = P0 / (rho_s g d)), so its height
    differs from the dry flight's by at most Pi / (s H) T^2 / 2 after T = 4.7 t0; as
    P0 -> 0 that bound, and the deviation under it, go to zero. Kroll's drag itself
    (beta) does not depend on P0: it is the gas's compressibility that frees the plug."""
    ts, dry = dry_plug
    m = ts > T_OFF
    devs = []
    for p0 in (101325.0, 100.0, 1.0, 1e-4):
        scene = plug_scene(1.0, pressure=p0)
        _, hs = flight(1.0, pressure=p0)
        dev = np.max(np.abs(hs[m] - dry[m]))
        bound = utube.air.numbers(scene).pressure_number / (S_SQUARE * 20) * 4.7**2 / 2
        assert dev <= bound + 2e-3  # plus the two runs' common elastic give
        devs.append(dev)
    assert devs == sorted(devs, reverse=True)
    assert devs[-1] < 1e-4 and devs[0] > 1.0


# ---- the engine: bits, containers, checkpoints -------------------------------------------
def small_utube(**air):
    return utube.scenes.paper("fig2a").replace(
        container=dict(L_y=40.0),
        grains=dict(fill_height=25.0),
        air=dict(model="darcy", **air),
    )


def shaken(scene, steps=3000, **kw):
    sim = utube.Simulation(scene, seed=5, **kw)
    sim.step(steps)
    return sim


def test_one_way_gas_leaves_the_grains_as_dry():
    """One-way coupling computes the gas and its forces but adds nothing: the grains
    keep the dry run's bits (and the time loop's branch for the gas is off)."""
    dry = shaken(small_utube().replace(air={"model": "none"}))
    one = shaken(small_utube(coupling="one_way"))
    two = shaken(small_utube())
    assert np.array_equal(dry.positions, one.positions)
    assert np.array_equal(dry.velocities, one.velocities)
    assert np.abs(one.air.forces).max() > 0
    assert not np.array_equal(dry.positions, two.positions)


def test_air_bits_do_not_depend_on_threads():
    """The gas runs in the serial part of a step: any thread count gives the bits of one."""
    a = shaken(small_utube(gas_every=7))
    b = shaken(small_utube(gas_every=7), threads=2)
    assert np.array_equal(a.positions, b.positions)
    assert np.array_equal(a.air.pressure, b.air.pressure, equal_nan=True)


def test_a_checkpoint_with_air_resumes_bit_identically(tmp_path):
    """The gas's pressure, porosity, held forces and last gas step are part of the
    state: a run saved between two gas steps and resumed continues with the same bits."""
    scene = small_utube(gas_every=13)
    ref = shaken(scene, steps=2000)
    ref.step(1500)
    sim = shaken(scene, steps=2000)
    path = tmp_path / "air.ckpt"
    sim.save_checkpoint(path)
    back = utube.Simulation.load_checkpoint(path)
    assert back.air.step == sim.air.step and back.air.step % 13 == 0 and sim.step_count % 13
    back.step(1500)
    assert np.array_equal(back.positions, ref.positions)
    assert np.array_equal(back.velocities, ref.velocities)
    assert np.array_equal(back.air.pressure, ref.air.pressure, equal_nan=True)
    assert np.array_equal(back.air.forces, ref.air.forces)


@pytest.mark.parametrize(
    "container",
    [
        dict(kind="utube", lid=True),
        dict(kind="utube", lid=False),
        dict(kind="utube", bottom="round", lid=False),
        dict(kind="partitioned_box", L_x=21.0, lid=False),
        dict(kind="partitioned_box", L_x=21.0, lid=True),
        dict(kind="box", L_x=20.0, lid=True),
    ],
)
def test_every_container_runs_with_air(container):
    """Each container kind: the gas lives in the container's cells only (none in a
    partition; a round bend cuts cells), a closed one keeps its gas mass, and a shaken
    run goes on with a finite, positive pressure."""
    scene = utube.scenes.paper("fig2a").replace(
        container=dict(L_y=40.0, **container),
        grains=dict(fill_height=20.0),
        air=dict(model="darcy"),
    )
    sim = utube.Simulation(scene, seed=1)
    sim.step(0)
    air = sim.air
    xc, yc = air.centres
    inside = sim.container.inside(np.stack(np.meshgrid(xc, yc), -1).reshape(-1, 2))
    assert np.array_equal(air.open_fraction.ravel() > 0, inside | (air.open_fraction.ravel() > 0))
    if container["kind"] != "box":
        left, right = scene.container.arm_widths
        part = (xc > left + 0.01) & (xc < scene.container.L_x - right - 0.01)
        assert np.all(air.open_fraction[yc > scene.container.bottom_height + 0.01][:, part] == 0)
    cut = (air.open_fraction > 0) & (air.open_fraction < 1)
    assert cut.any() == (container.get("bottom") == "round")
    m0 = air.mass()
    sim.step(4000)
    p = air.pressure[np.isfinite(air.pressure)]
    assert np.all(p > 0) and p.size == air.cells
    assert np.nanmax(np.abs(air.pressure - 1)) > 0
    if container.get("lid", True):
        assert abs(air.mass() / m0 - 1) < 1e-12


def test_the_pressure_is_a_view_with_its_grid():
    sim = shaken(small_utube(), steps=100)
    air = sim.air
    p = air.pressure
    assert p.shape == air.shape == (len(air.edges_y) - 1, len(air.edges_x) - 1)
    assert not p.flags.writeable and not p.flags.owndata
    before = p.copy()
    sim.step(200)
    assert not np.array_equal(p, before, equal_nan=True)  # the view follows the engine
    assert air.origin == (0.0, 0.0) and air.edges_x[-1] == sim.scene.container.L_x
    # Grid lines through the U-tube's straight walls: the arms' edges and h_b.
    assert {11.0, 24.7}.issubset(set(np.round(air.edges_x, 12)))
    assert 11.0 in set(np.round(air.edges_y, 12))
    assert utube.Simulation(small_utube().replace(air={"model": "none"})).air is None
    assert f"shape (ny, nx) = {p.shape} cells" in repr(air)  # the order of .shape
    # p = P / P0, NaN outside the gas; pressure_pa in Pa; and the README says so
    np.testing.assert_allclose(air.pressure_pa, p * sim.scene.air.pressure)
    assert np.isnan(p[air.open_fraction == 0]).all() and np.isfinite(p[air.open_fraction > 0]).all()
    import pathlib
    import re

    readme = re.sub(r"\s+", " ", (pathlib.Path(__file__).parents[1] / "README.md").read_text())
    said = readme[readme.index("`sim.air.pressure` is") :][:400]
    assert "P/P0" in said and "NaN" in said and "`sim.air.pressure_pa`" in said


def test_run_files_record_the_pressure_at_each_snapshot(tmp_path):
    """With air, every snapshot of a run file also holds the gas's pressure, with its
    grid (docs/output.md, /fields/air_pressure)."""
    scene = small_utube()
    sim = utube.Simulation(scene, seed=2)
    path = tmp_path / "air.h5"
    sim.run(0.5, sample_interval=0.1, progress=False, out=path, snapshot_interval=0.1)
    t, p, ex, ey = utube.io.read_air_pressure(path)
    ts, pos, _ = utube.io.read_snapshots(path)
    assert np.array_equal(t, ts) and len(t) == 6
    assert p.shape == (6,) + sim.air.shape
    assert np.array_equal(p[-1], sim.air.pressure, equal_nan=True)
    assert np.array_equal(ex, sim.air.edges_x) and np.array_equal(ey, sim.air.edges_y)
    assert not np.array_equal(p[0], p[-1], equal_nan=True)
    dry = tmp_path / "dry.h5"
    utube.Simulation(scene.replace(air={"model": "none"})).run(
        0.1, progress=False, out=dry, sample_interval=0.1
    )
    with pytest.raises(utube.io.RunFileError, match="no air pressure"):
        utube.io.read_air_pressure(dry)


def test_utube_scenes_prints_the_air_numbers(capsys):
    """`utube scenes NAME` ends its TOML with a comment of the numbers [air] gives."""
    from utube import cli

    assert cli.main(["scenes", "fig2a"]) == 0
    out = capsys.readouterr().out
    last = out.strip().splitlines()[-1]
    assert last.startswith("# air (200 um grains, 101325 Pa): Pi = 2.066e+04")
    assert "Kroll beta t0 = 0.962" in last
    assert utube.Scene.from_toml(out) == utube.scenes.paper("fig2a")


def test_a_run_file_with_air_extends_bit_identically(tmp_path):
    """A run with air, stopped at t = 0.5 and extended to 1.0 from its run file's
    checkpoint, ends with the uninterrupted run's grains and gas, bit for bit."""
    scene = small_utube(gas_every=13)
    whole, part = tmp_path / "whole.h5", tmp_path / "part.h5"
    utube.io.run_to_file(utube.Simulation(scene, seed=3), 1.0, 0.1, False, whole)
    utube.io.run_to_file(utube.Simulation(scene, seed=3), 0.5, 0.1, False, part)
    sim, _ = utube.io.resume(part, duration=1.0, progress=False)
    assert np.array_equal(sim.positions, utube.io.read_snapshots(whole)[1][-1])
    a, b = utube.io.read_air_pressure(whole)[1], utube.io.read_air_pressure(part)[1]
    assert len(b) == len(a) + 1  # the extended file also keeps the state it stopped at
    assert np.array_equal(a[[0, -1]], b[[0, -1]], equal_nan=True)
    assert np.array_equal(b[-1], sim.air.pressure, equal_nan=True)
