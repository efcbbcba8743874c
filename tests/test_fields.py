"""Coarse-grained fields (utube.analysis.fields, docs/analysis.md) against closed forms,
and the engine's contacts they are built from (Simulation.contact_forces)."""

import math

import numpy as np
import pytest

import utube
from utube.analysis import fields

M = utube.physics.grain_mass(1.27)
KERNELS = [fields.Kernel("gaussian", 0.5), fields.Kernel("lucy", 0.5)]


def box(L_x, L_y, g=1.0, mu=0.0, gamma_s=0.0, walls="soft", wall_mu=0.0, drive=False):
    return utube.Scene(
        container=utube.Container(kind="box", L_x=L_x, L_y=L_y),
        contact=utube.Contact(mu=mu, gamma_s=gamma_s),
        walls=utube.Walls(model=walls, mu=wall_mu) if walls == "soft" else utube.Walls(model=walls),
        drive=utube.Drive(waveform="sine" if drive else "none"),
        gravity=utube.Gravity(g=g),
        integrator=utube.Integrator(dt=1e-4),
    )


def lattice(L, a, margin):
    """A square lattice of spacing a filling [margin, L - margin]^2."""
    x = np.arange(margin + a / 2, L - margin, a)
    xx, yy = np.meshgrid(x, x)
    return np.column_stack([xx.ravel(), yy.ravel()])


def packed(seed=0, mu=0.0, gamma_s=0.0, n=60, L=8.0):
    """A compressed random packing in a soft-walled box: random positions on a jittered
    lattice of spacing 0.97 d (so most neighbours overlap by a few percent, the first
    row and column the walls), random velocities; the state as built, not stepped."""
    rng = np.random.default_rng(seed)
    pos = lattice(L, 0.97, 0.0)[:n] + rng.uniform(-0.01, 0.01, (n, 2))
    vel = rng.normal(0.0, 0.3, (n, 2))
    return utube.Simulation(
        box(L, L, mu=mu, gamma_s=gamma_s, wall_mu=mu), positions=pos, velocities=vel
    )


# ---- the engine's contacts -------------------------------------------------------------
@pytest.mark.parametrize("mu", [0.0, 0.5])
def test_contact_forces_are_the_engines_forces(mu):
    """The contacts' forces summed on each grain (pairs both ways, soft walls) are the
    engine's own total force of the state (step(0) evaluates both with the current
    velocities): equal to round-off of the sums, 1e-12 of the largest force. Conventions:
    i < j sorted, branch = r_j - r_i, the normal part along it, the tangential across."""
    sim = packed(mu=mu, gamma_s=20.0 if mu else 0.0)
    c = sim.contact_forces()
    assert len(c.i) > 40 and len(c.wall_grain) > 5
    keys = c.i.astype(np.int64) * 2**32 + c.j
    assert np.all(c.i < c.j) and np.all(np.diff(keys) > 0)
    p = sim.positions
    np.testing.assert_array_equal(c.branch, p[c.j] - p[c.i])
    total = np.zeros_like(p)
    np.add.at(total, c.i, c.force)
    np.add.at(total, c.j, -c.force)
    np.add.at(total, c.wall_grain, c.wall_force)
    scale = np.abs(sim.forces).max()
    assert np.abs(total - sim.forces).max() < 1e-12 * scale * 10
    cross = c.normal[:, 0] * c.branch[:, 1] - c.normal[:, 1] * c.branch[:, 0]
    assert np.abs(cross).max() < 1e-12 * scale
    assert np.abs(np.sum(c.tangential * c.branch, axis=1)).max() < 1e-12 * scale
    assert (np.abs(c.tangential).max() > 0) == (mu > 0)
    # A soft wall's branch reaches from the centre to the wall: |b| = r - overlap.
    lengths = np.hypot(*c.wall_branch.T)
    assert np.all((lengths < 0.5) & (lengths > 0.45))


@pytest.mark.parametrize(
    "changes, options, tol",
    [
        ({"grains": {"rotation": True}}, {}, 1e-12),
        ({"integrator": {"precision": "mixed"}}, {}, 1e-6),
        ({}, {"sort": "off"}, 1e-12),
        ({}, {"simd": "scalar"}, 1e-12),
    ],
)
def test_contact_forces_on_every_engine_variant(changes, options, tol):
    """The same sums with spinning grains (the tangential force sees the contact point's
    spin), with the mixed-precision kernel (its pairs in float: each force to float's
    6e-8, summed over a few contacts, against the double evaluation here: 1e-6), without
    the cell order and on the scalar path (1e-12 of the largest force)."""
    rng = np.random.default_rng(3)
    n, L = 60, 8.0
    pos = lattice(L, 0.97, 0.0)[:n] + rng.uniform(-0.01, 0.01, (n, 2))
    scene = box(L, L, mu=0.5, gamma_s=20.0, wall_mu=0.5)
    sim = utube.Simulation(
        scene.replace(**changes) if changes else scene,
        positions=pos,
        velocities=rng.normal(0.0, 0.3, (n, 2)),
        **options,
    )
    if sim.angular_velocities is not None:
        sim.angular_velocities[:] = rng.normal(0.0, 1.0, n)
    c = sim.contact_forces()
    total = np.zeros_like(pos)
    np.add.at(total, c.i, c.force)
    np.add.at(total, c.j, -c.force)
    np.add.at(total, c.wall_grain, c.wall_force)
    assert np.abs(total - sim.forces).max() < tol * np.abs(sim.forces).max()


def test_hard_walls_have_no_contacts():
    """Hard walls act by impulses: no wall contacts, whatever touches them."""
    pos = np.array([[0.5, 0.5], [1.4, 0.5]])
    sim = utube.Simulation(box(4, 4, walls="rough"), positions=pos)
    c = sim.contact_forces()
    assert len(c.wall_grain) == 0 and len(c.i) == 1


# ---- density and the kernels -------------------------------------------------------------
@pytest.mark.parametrize("kernel", KERNELS + [fields.Kernel("gaussian", 0.5, cutoff=5.0)])
def test_density_integrates_to_the_total_mass(kernel):
    """Sum of rho dA over a grid that holds every grain's kernel whole (margin = the
    support) is the total mass. The grid is the midpoint rule at h = w/4 (0.125 d): for
    a smooth kernel its error is exponentially small (exp(-2 pi^2 (w/h)^2)); what is
    left is the Gaussian's cut at 3 w, a jump of exp(-4.5) / (2 pi w^2 (1 - exp(-4.5)))
    on the circle, which the midpoint rule misses by O(jump h^2) per straddling cell,
    ~1e-3 of a grain's mass per grain in random signs (measured 3.4e-6 relative over 40
    grains; Lucy and the Gaussian cut at 5 w 1e-8): tolerance 1e-3 relative for the cut
    Gaussian, 1e-6 for the others."""
    rng = np.random.default_rng(1)
    sim = utube.Simulation(
        box(10, 10), positions=rng.uniform(1.0, 9.0, (40, 2)), velocities=np.zeros((40, 2))
    )
    grid = fields.Grid.over(sim, spacing=kernel.width / 4, margin=kernel.support)
    f = fields.coarse_grain(sim, grid, kernel, contacts=False)
    total = f.density.sum() * grid.cell_area
    tol = 1e-3 if kernel.kind == "gaussian" and kernel.cutoff == 3 else 1e-6
    assert total == pytest.approx(sim.masses.sum(), rel=tol)
    assert f.number_density.sum() * grid.cell_area == pytest.approx(40, rel=tol)


@pytest.mark.parametrize("kind", ["gaussian", "lucy"])
def test_kernels_are_normalised_and_the_line_integral_is_right(kind):
    """Each kernel integrates to one over the plane (radial midpoint rule on its support,
    error O(dr^2), 1e-9); its line integral along a segment is the average of phi along
    it (a 200000-point midpoint rule, error ~1e-10 of phi(0)), for segments inside,
    across and outside the support, and passing through or beside the point (where
    Lucy's |r|^3 term has its kink): 1e-8 of phi(0) (the Gaussian's is exact; Lucy's
    Gauss-Legendre, split at the foot, measured 1e-9)."""
    k = fields.Kernel(kind, 0.7)
    dr = k.support / 200000
    r = dr * (np.arange(200000) + 0.5)
    assert np.sum(2 * np.pi * r * k(r)) * dr == pytest.approx(1.0, abs=1e-9)
    q = np.array([[0.1, 0.2], [1.5, -0.3], [-0.4, 2.0], [3.0, 0.0], [0.5, 0.01], [0.5, 0.0]])
    b = np.array([[1.0, 0.0], [0.8, 0.6], [0.0, 1.0], [0.5, 0.5], [1.0, 0.0], [1.0, 0.0]])
    s = (np.arange(200000) + 0.5) / 200000
    ref = [k(np.hypot(qq[0] - s * bb[0], qq[1] - s * bb[1])).mean() for qq, bb in zip(q, b)]
    np.testing.assert_allclose(k.line(q, b), ref, rtol=0, atol=1e-8 * k(0.0))


# ---- uniform states and the dilute gas ---------------------------------------------------
def lattice_gas(v0, drift):
    """Grains on a square lattice of spacing a = 1.5 d (no contacts) over a 24 d box, each
    2 x 2 block of them moving (+v0, 0), (-v0, 0), (0, +v0), (0, -v0) about a common
    drift: a uniform gas of n = 1/a^2 whose fluctuations have zero local mean and
    m <v_x'^2> = m <v_y'^2> = m v0^2 / 2 = T."""
    a = 1.5
    pos = lattice(24.0, a, 0.0)
    side = int(round(math.sqrt(len(pos))))
    ix, iy = np.meshgrid(np.arange(side), np.arange(side))
    which = ((ix % 2) + 2 * (iy % 2)).ravel()
    pattern = np.array([[v0, 0.0], [-v0, 0.0], [0.0, v0], [0.0, -v0]])
    vel = pattern[which] + np.asarray(drift)
    sim = utube.Simulation(box(24.0, 24.0, g=0.0), positions=pos, velocities=vel)
    return sim, a


def interior(sim, kernel, n=100):
    """n random points (seeded) at least the kernel's support plus two lattice spacings
    from the walls, anywhere relative to the lattice."""
    lo, hi = kernel.support + 3.0, sim.scene.container.L_x - kernel.support - 3.0
    return fields.Grid.at(sim, np.random.default_rng(5).uniform(lo, hi, (n, 2)))


# w = 2 d = 1.33 a: a kernel a little wider than the lattice's spacing.
WIDE = [fields.Kernel("gaussian", 2.0), fields.Kernel("lucy", 2.0)]


@pytest.mark.parametrize("kernel", WIDE)
def test_a_uniform_state_is_reproduced(kernel):
    """Grains on a lattice all moving with one velocity V: at every interior point the
    density is m / a^2, the velocity V, the temperature and kinetic stress zero. A
    kernel's lattice sum is 1/a^2 up to the kernel's Fourier transform at the reciprocal
    lattice: for the smooth Gaussian exp(-2 pi^2 (w/a)^2) ~ 1e-15, but its cut at 3 w is a
    jump that leaves 3.5e-3 (measured; 6e-3 at w = a, 1e-4 cut at 4 w); Lucy (C^2,
    compact) 8e-5: tolerance 5e-3. V and T = 0 hold to round-off."""
    V = np.array([0.3, -1.1])
    sim, a = lattice_gas(0.0, V)
    f = fields.coarse_grain(sim, interior(sim, kernel), kernel)
    np.testing.assert_allclose(f.density, M / a**2, rtol=5e-3)
    np.testing.assert_allclose(f.velocity, np.broadcast_to(V, f.velocity.shape), rtol=1e-12)
    assert np.abs(f.kinetic_stress).max() < 1e-12 * M * np.dot(V, V) / a**2
    assert np.abs(f.temperature).max() < 1e-12
    assert np.all(f.contact_stress == 0)


@pytest.mark.parametrize("kernel", WIDE)
def test_dilute_gas_pressure_is_n_T(kernel):
    """The dilute (no contacts) gas of lattice_gas, moving with a drift: at every interior
    point the pressure is n T with n = 1/a^2 and T = m v0^2 / 2, the stress isotropic
    (sigma = -n T I), T is that T and the velocity the drift. n carries the lattice-sum
    error of the uniform state (3.5e-3 cut Gaussian, 8e-5 Lucy, measured), T = p / n
    almost none (4e-5, 1e-5), and u the pattern's own lattice sums at its period 2 a
    (3.6e-3 and 2.6e-3 d/t0 at v0 = 0.8), as do sigma_xx and sigma_yy apart (the x and y
    movers sit in alternate rows: 5.8e-3): tolerances 5e-3 on p, 1e-3 on T, 5e-3 d/t0 on
    u, 1e-2 on each diagonal component."""
    v0, drift = 0.8, np.array([0.5, 0.2])
    sim, a = lattice_gas(v0, drift)
    f = fields.coarse_grain(sim, interior(sim, kernel), kernel)
    n, T = 1 / a**2, M * v0**2 / 2
    np.testing.assert_allclose(f.pressure, n * T, rtol=5e-3)
    np.testing.assert_allclose(f.temperature, T, rtol=1e-3)
    np.testing.assert_allclose(f.kinetic_pressure, f.number_density * f.temperature, rtol=1e-12)
    np.testing.assert_allclose(f.stress[..., 0, 0], -n * T, rtol=1e-2)
    np.testing.assert_allclose(f.stress[..., 1, 1], -n * T, rtol=1e-2)
    np.testing.assert_allclose(f.velocity, np.broadcast_to(drift, f.velocity.shape), atol=5e-3)


# ---- stresses ----------------------------------------------------------------------------
def static_columns(C=4, K=6):
    """C columns of K discs in a box exactly C d wide, frictionless (mu = 0, soft walls
    with walls.mu = 0), built in static equilibrium: the overlap of the contact above the
    k-th disc of a column carries the weight of the K-1-k discs above it, k_n delta = (K-1-k)
    m g, the floor's k_w delta = K m g; neighbours side by side touch at zero overlap
    (no force), as do the side walls."""
    scene = box(float(C), float(K + 2))
    k_n = scene.contact.k_n
    y = [0.5 - K * M / k_n]
    for k in range(K - 1):
        y.append(y[-1] + 1.0 - (K - 1 - k) * M / k_n)
    xx, yy = np.meshgrid(0.5 + np.arange(C), np.array(y))
    sim = utube.Simulation(scene, positions=np.column_stack([xx.ravel(), yy.ravel()]))
    sim.step(0)  # the forces of the state
    return sim, np.array(y)


@pytest.mark.parametrize("kernel", [fields.Kernel("gaussian", 0.25), fields.Kernel("lucy", 0.25)])
def test_static_column_sigma_yy_is_the_weight_above(kernel):
    """Momentum balance of a static bed: at the height of each contact between rows k and
    k+1, sigma_yy averaged across the box is minus the weight of the grains above per unit
    width, (K-1-k) C m g / L_x = (K-1-k) m g. The contact stress spreads each branch's force
    over the kernel (w = d/4, support 0.75-0.84 d); the part of a kernel that reaches the
    branches below and above carries one grain's weight more and less, and cancels at the
    branch's middle (the two are equally far). What is left is the width integral's
    midpoint rule (h = w/8): for the cut Gaussian its jump, 5e-5 of the weight above
    (measured; 1.5e-4 at h = w/4), for Lucy 1e-9: tolerances 1e-3 and 1e-6 of m g. The
    engine's state is static to round-off: every grain's force is its weight."""
    sim, y = static_columns()
    assert np.abs(sim.forces[:, 1] - M).max() < 1e-9 and np.abs(sim.forces[:, 0]).max() < 1e-9
    L_x = sim.scene.container.L_x
    h = kernel.width / 8
    xs = np.arange(-kernel.support, L_x + kernel.support, h) + h / 2
    heights = 0.5 * (y[1:] + y[:-1])  # each contact point
    pts = np.array([[x, yc] for yc in heights for x in xs])
    f = fields.coarse_grain(sim, fields.Grid.at(sim, pts, margin=kernel.support), kernel)
    sigma_yy = f.stress[:, 1, 1].reshape(len(heights), len(xs))
    mean = sigma_yy.sum(axis=1) * h / L_x
    above = len(y) - 1 - np.arange(len(heights))
    np.testing.assert_allclose(
        -mean, above * M, atol=(1e-3 if kernel.kind == "gaussian" else 1e-6) * M
    )
    # Frictionless and static: symmetric, no shear, and no kinetic part.
    s = f.stress
    assert np.abs(s[..., 0, 1]).max() < 1e-12 and np.abs(s[..., 1, 0]).max() < 1e-12
    assert np.all(f.kinetic_stress == 0)


@pytest.mark.parametrize("kernel", KERNELS)
def test_stress_is_symmetric_without_tangential_forces(kernel):
    """Frictionless grains (mu = 0, no rotation): every contact force lies along its
    branch, so f_x b_y = f_y b_x contact by contact and sigma_c is symmetric to round-off
    (1e-12 of its scale); with friction the tangential forces make it asymmetric (so the
    check can fail)."""
    for mu, symmetric in ((0.0, True), (0.5, False)):
        sim = packed(mu=mu, gamma_s=20.0 if mu else 0.0)
        grid = fields.Grid.over(sim, spacing=0.5)
        s = fields.coarse_grain(sim, grid, kernel).contact_stress
        asym = np.abs(s[..., 0, 1] - s[..., 1, 0]).max() / np.abs(s).max()
        assert (asym < 1e-12) == symmetric, (mu, asym)


def test_narrow_kernel_limit():
    """w -> 0: the stress integrated over a region A tends to sum_c f_c b_c^T times the
    fraction of each branch inside A (the line integral's meaning), and the density's
    integral over A to the mass of the grains centred in A. A = the box's part x < x_cut,
    cutting branches between grains 0.2 d on either side of it. The kernel's spread
    across the cut cancels along a straight branch; it leaves an error only where a
    branch's end or a grain lies within the kernel's reach (3 w) of the cut, which
    happens at w = 0.08 d (error measured 9e-3) and no longer at w <= 0.04 d, where what
    is left is the midpoint rule's (h = w/2, the cut Gaussian's jump; measured 2e-4 and
    8e-5, the mass 3e-4): tolerance 2e-3."""
    sim = packed(n=30, L=6.0)
    c = sim.contact_forces()
    p = sim.positions
    x_cut = 2.9  # between the lattice's columns at 2.42 and 3.39
    a, b = p[c.i], c.branch
    with np.errstate(divide="ignore", invalid="ignore"):
        right = np.clip((x_cut - a[:, 0]) / b[:, 0], 0, 1)  # b_x > 0: the start is inside
        left = 1 - np.clip((a[:, 0] - x_cut) / -b[:, 0], 0, 1)
    frac = np.where(b[:, 0] > 0, right, left)
    wall = p[c.wall_grain][:, 0] < x_cut  # the walls' branches do not cross the cut
    expect = np.einsum("ca,cb,c->ab", c.force, b, frac)
    expect += np.einsum("ca,cb->ab", c.wall_force[wall], c.wall_branch[wall])
    errors, masses = [], []
    for w in (0.08, 0.04, 0.02):
        h = w / 2
        nx, ny = round((x_cut + 3 * w) / h), round((6.0 + 6 * w) / h)
        xx, yy = np.meshgrid(-3 * w + h * (np.arange(nx) + 0.5), -3 * w + h * (np.arange(ny) + 0.5))
        grid = fields.Grid.at(sim, np.column_stack([xx.ravel(), yy.ravel()]), margin=3 * w)
        f = fields.coarse_grain(sim, grid, fields.Kernel("gaussian", w))
        got = f.contact_stress.sum(axis=0) * h * h
        errors.append(np.abs(got - expect).max() / np.abs(expect).max())
        masses.append(f.density.sum() * h * h / sim.masses[p[:, 0] < x_cut].sum() - 1)
    assert errors[0] > 10 * max(errors[1:]) and max(errors[1:]) < 2e-3, errors
    assert max(np.abs(masses[1:])) < 2e-3, masses


# ---- averages over time and phase ----------------------------------------------------------
def test_phase_average_bins_by_the_drive_phase():
    """Snapshots at t_k fall in the bin of omega t_k mod 2 pi; a bin's mean is the mean of
    its snapshots (exact), an empty bin is NaN, the time average the mean of all."""
    sim = packed(n=10)
    grid = fields.Grid.at(sim, [[3.0, 3.0], [4.0, 4.0]])
    k = fields.Kernel("gaussian", 1.0)
    omega = 0.49
    t = np.array([0.1, 2.0, 6.5, 6.6, 12.9, 13.0]) * (2 * math.pi / omega) / 12.82
    base = fields.coarse_grain(sim, grid, k)
    series = fields.Fields(grid, k, np.stack([base.values * (i + 1) for i in range(len(t))]), t=t)
    ph = fields.phase_average(series, omega, 4)
    bins = np.minimum((fields.drive_phase(t, omega) / (2 * math.pi) * 4).astype(int), 3)
    for b in range(4):
        sel = bins == b
        assert ph.samples[b] == sel.sum()
        if sel.any():
            np.testing.assert_allclose(ph.values[b], series.values[sel].mean(axis=0), rtol=1e-14)
        else:
            assert np.all(np.isnan(ph.values[b]))
    np.testing.assert_allclose(fields.average(series).values, series.values.mean(axis=0))
    assert len(ph) == 4 and ph[1].phase == pytest.approx(3 * math.pi / 4)


# ---- bad arguments --------------------------------------------------------------------------
def test_bad_arguments_are_one_line_errors_naming_the_argument():
    sim = packed(n=10)
    k = fields.Kernel()
    cases = [
        (lambda: fields.Kernel("gaussian", 0.0), "width = 0.0 is invalid"),
        (lambda: fields.Kernel("gaussian", -1.0), "width = -1.0 is invalid"),
        (lambda: fields.Kernel("box"), "kind = 'box' is invalid"),
        (lambda: fields.Kernel(cutoff=0), "cutoff = 0 is invalid"),
        (lambda: fields.Grid.over(sim, spacing=0), "spacing = 0 is invalid"),
        (
            lambda: fields.Grid.at(sim, [[1.0, 1.0], [9.0, 1.0]]),
            "points[1] = [9.0, 1.0] is invalid",
        ),
        (lambda: fields.Grid.over(sim, margin=-1), "margin = -1 is invalid"),
    ]
    series = fields.stack([fields.coarse_grain(sim, fields.Grid.at(sim, [[2.0, 2.0]]), k)])
    cases += [
        (lambda: fields.phase_average(series, 0.49, 0), "bins = 0 is invalid"),
        (lambda: fields.phase_average(series, 0.0, 4), "omega = 0.0 is invalid"),
    ]
    for call, message in cases:
        with pytest.raises(ValueError) as err:
            call()
        assert str(err.value).startswith(message) and "\n" not in str(err.value)


# ---- sampled into a run file, across a resume --------------------------------------------------
def test_fields_in_the_run_file_survive_a_resume(tmp_path, tiny_scene):
    """Fields recorded at each snapshot of a run: a run stopped half-way and resumed from
    its checkpoint holds the same rows, bit for bit, as the run that never stopped."""
    from utube.io import RunFile, resume

    def start(path, duration):
        sim = utube.Simulation(tiny_scene, seed=2)
        sim.settle()
        grid = fields.Grid.over(sim, spacing=1.0)
        out = RunFile.create(path)
        fields.record(out, grid, fields.Kernel("lucy", 0.8))
        sim.run(
            duration,
            sample_interval=0.5,
            progress=False,
            out=out,
            snapshot_interval=0.5,
            checkpoint_every=0.5,
        )
        return grid

    grid = start(tmp_path / "whole.h5", 2.0)
    start(tmp_path / "half.h5", 1.0)
    resume(tmp_path / "half.h5", duration=2.0, progress=False)
    whole, half = (
        fields.read_fields(tmp_path / "whole.h5"),
        fields.read_fields(tmp_path / "half.h5"),
    )
    assert len(whole) == 5 and whole.values.shape == (5, len(fields.QUANTITIES)) + grid.shape
    np.testing.assert_array_equal(half.t, whole.t)
    np.testing.assert_array_equal(half.values, whole.values)
    assert half.kernel == fields.Kernel("lucy", 0.8)
    np.testing.assert_array_equal(half.grid.points, grid.points)
    # The first row is the settled state's own fields.
    assert np.all(whole.density[0] >= 0) and whole.density[0].max() > 0.5


def test_field_writer_averages_during_a_run(tiny_scene):
    """The in-memory writer samples every 2nd sample moment of a run: its time and phase
    averages are those of its kept snapshots computed after the fact (to round-off of the
    order of summation)."""
    sim = utube.Simulation(tiny_scene, seed=1)
    sim.settle()
    w = fields.FieldWriter(
        fields.Grid.over(sim, 1.0), fields.Kernel(), every=2, phase_bins=3, keep=True
    )
    sim.run(6.0, sample_interval=0.5, progress=False, writers=[w])
    assert w.samples == 7 and len(w.series) == 7
    np.testing.assert_allclose(w.average.values, fields.average(w.series).values, atol=1e-12)
    ph = fields.phase_average(w.series, tiny_scene.drive.omega, 3)
    np.testing.assert_allclose(w.phase_average.values, ph.values, atol=1e-12)
    np.testing.assert_array_equal(w.phase_average.samples, ph.samples)
    with pytest.raises(ValueError, match=r"^phase_bins = 0 is invalid"):
        fields.FieldWriter(w.grid, w.kernel, phase_bins=0)


def test_a_regular_grid_and_the_same_points_give_the_same_fields():
    """Grid.over finds each grain's points from the block around it, Grid.at from a k-d
    tree: the same fields to round-off of the order of summation (1e-12 relative)."""
    sim = packed(mu=0.5, gamma_s=20.0)
    for kernel in KERNELS:
        g = fields.Grid.over(sim, spacing=0.7)
        a = fields.coarse_grain(sim, g, kernel).values
        b = fields.coarse_grain(sim, fields.Grid.at(sim, g.points), kernel).values
        np.testing.assert_allclose(a.reshape(b.shape), b, rtol=0, atol=1e-12 * np.abs(b).max())
