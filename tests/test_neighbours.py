"""The cell-built Verlet list finds exactly the contacts (and forces) of a brute-force
search, on dense random packings, polydisperse ones, and grains at walls and corners."""

import numpy as np
import pytest
from conftest import small_utube

import utube


def random_packing(scene, poly, rng, jitter=0.12):
    """The fill lattice, every disc displaced at random by up to `jitter` d and given a
    random diameter: a dense packing with overlaps, discs against walls and corners."""
    from utube.fill import lattice_sites, make_container

    sites = lattice_sites(scene)
    pos = sites + rng.uniform(-jitter, jitter, size=sites.shape)
    pos = pos[make_container(scene).inside(pos)]
    diam = scene.grains.diameter * (1 + poly * rng.uniform(-1, 1, size=len(pos)))
    return pos, diam


def brute_contacts(pos, diam):
    diff = pos[:, None, :] - pos[None, :, :]
    dist = np.hypot(diff[..., 0], diff[..., 1])
    cut = 0.5 * (diam[:, None] + diam[None, :])
    i, j = np.nonzero(np.triu(dist < cut, k=1))
    return set(zip(i.tolist(), j.tolist()))


def brute_forces(scene, pos, vel, diam):
    """Paper eq. 1 summed over all pairs, written independently of the engine."""
    c = scene.contact
    m = np.pi * scene.grains.density * diam**2 / 4
    f = np.zeros_like(pos)
    for i, j in brute_contacts(pos, diam):
        d_ij = 0.5 * (diam[i] + diam[j])
        rij = pos[i] - pos[j]
        r = np.hypot(*rij)
        n = rij / r
        vij = vel[i] - vel[j]
        vn = vij @ n
        m_r = m[i] * m[j] / (m[i] + m[j])
        fn = c.k_n * (d_ij - r) - c.gamma_n * m_r * vn
        vs = vij - vn * n
        F = fn * n
        if np.hypot(*vs) > 0:
            F = F - min(c.gamma_s * m_r * np.hypot(*vs), c.mu * abs(fn)) * vs / np.hypot(*vs)
        f[i] += F
        f[j] -= F
    return f


def brute_wall_touches(sim):
    _, segs, corners = sim.container.arrays()
    pos, rad = sim.positions, 0.5 * sim.diameters
    out = set()
    for w, (ax, ay, bx, by, nx, ny) in enumerate(segs):
        t = np.array([bx - ax, by - ay])
        L = np.hypot(*t)
        t /= L
        rel = pos - [ax, ay]
        along, dist = rel @ t, rel @ [nx, ny]
        for i in np.nonzero((along >= 0) & (along <= L) & (dist < rad) & (dist > -rad))[0]:
            out.add((int(i), w))
    for k, q in enumerate(corners):
        for i in np.nonzero(np.hypot(*(pos - q).T) < rad)[0]:
            out.add((int(i), len(segs) + k))
    return out


@pytest.mark.parametrize("poly", [0.0, 0.3])
@pytest.mark.parametrize("seed", [1, 2])
def test_contacts_equal_brute_force(poly, seed):
    scene = small_utube(integrator={"skin": 0.3, "max_overlap": 0.9})
    rng = np.random.default_rng(seed)
    pos, diam = random_packing(scene, poly, rng)
    vel = rng.normal(0, 0.3, size=pos.shape)
    sim = utube.Simulation(scene, positions=pos, velocities=vel, diameters=diam, seed=seed)
    sim.step(0)  # builds the list and evaluates forces at the given state
    found = {tuple(p) for p in sim.contacts().tolist()}
    expected = brute_contacts(pos, diam)
    assert len(expected) > len(pos)  # dense: over two contacts per grain
    assert found == expected
    np.testing.assert_allclose(
        sim.forces, brute_forces(scene, pos, vel, diam), rtol=1e-10, atol=1e-9
    )
    # Grains touching walls and corners are all among the wall candidates.
    touching = brute_wall_touches(sim)
    cand = {tuple(p) for p in sim.wall_candidates().tolist()}
    assert touching and touching <= cand

    # As grains move the list stays exact: within the skin without a rebuild
    # (monodisperse: nobody moves skin/2), or rebuilt when wall put-backs of the
    # larger polydisperse discs move them further.
    builds = sim.diagnostics().neighbour_builds
    sim.step(10)
    if poly == 0.0:
        assert sim.diagnostics().neighbour_builds == builds
    moved = sim.positions.copy()
    found = {tuple(p) for p in sim.contacts().tolist()}
    assert found == brute_contacts(moved, diam)


def test_grains_at_the_partition_corners_are_found():
    """Discs straddling a convex corner touch the corner point; the list and the
    candidates see them."""
    scene = small_utube(drive={"waveform": "none"}, gravity={"g": 0.0})
    c = scene.container
    corners = [(c.d_t, c.bottom_height), (c.L_x - c.d_t, c.bottom_height)]
    # Below-left of the left corner and below-right of the right one, the corner
    # point is the only wall within reach; a second disc leans on each.
    pos = []
    for (cx, cy), side in zip(corners, (-1.0, 1.0)):
        u = np.array([side, -1.0]) / np.sqrt(2)
        pos.append([cx + 0.49 * u[0], cy + 0.49 * u[1]])
        pos.append([cx + 1.45 * u[0], cy + 1.45 * u[1]])
    pos = np.array(pos)
    sim = utube.Simulation(scene, positions=pos, velocities=np.zeros_like(pos))
    sim.step(0)
    touching = brute_wall_touches(sim)
    n_seg = len(sim.container.arrays()[1])
    assert {w for _, w in touching} >= {n_seg, n_seg + 1}
    cand = {tuple(p) for p in sim.wall_candidates().tolist()}
    assert touching <= cand
    assert {tuple(p) for p in sim.contacts().tolist()} == brute_contacts(pos, sim.diameters)
