"""Initial states: discs on a triangular lattice, filling the container from the bottom.

The lattice has vertical columns (spacing sqrt(3)/2 s, every other column raised by
s/2, s = d_max (1 + gap)), symmetric about the container's vertical centre line and a
gap above the floor; a site is kept when its disc lies inside the container and clear
of every wall. The mirror symmetry gives both arms of a U-tube the same sites. In an arm of
width 11 d this packs 12 columns, close to the crystal a monodisperse 2D bed settles
into, so settling moves grains by little more than the gap.

* N derived: every site whose disc top is below the fill height plus half a lattice
  spacing (the lattice surface nearest the fill height; settling then compacts the
  bed by a fraction of d, see tests/test_presets.py).
* N given: the N lowest sites (rows across both arms fill together).
* U-tube with Delta y_0: the channel first, then the lowest n_L sites of the left arm
  and n_R of the right, with n_L + n_R fixed and n_L chosen so that Delta y of the
  lattice is closest to Delta y_0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .scene import Scene, SceneError


@dataclass(frozen=True)
class Fill:
    positions: np.ndarray  # (N, 2)
    diameters: np.ndarray  # (N,)


def make_container(scene: Scene):
    from . import _core

    c = scene.container
    if c.kind == "utube" and c.bottom == "round":
        return _core.Container.utube_round(c.L_x, c.L_y, c.d_t, c.lid, c.bend_sagitta)
    if c.kind in ("utube", "partitioned_box"):
        left, right = c.arm_widths
        return _core.Container.partitioned(c.L_x, c.L_y, left, right, c.bottom_height, c.lid)
    return _core.Container.box(c.L_x, c.L_y, c.lid)


def arm_ranges(scene: Scene):
    """(left_x0, left_x1, right_x0, right_x1, y0) of the arms, or None for a box."""
    c = scene.container
    if c.kind == "box":
        return None
    left, right = c.arm_widths
    return (0.0, left, c.L_x - right, c.L_x, c.bottom_height)


def lattice_sites(scene: Scene) -> np.ndarray:
    """All lattice sites of the container, sorted bottom-up (by y, then x)."""
    g, c = scene.grains, scene.container
    core = make_container(scene)
    d = g.max_diameter
    s = d * (1.0 + g.gap)
    r_clear = 0.5 * s
    sx = s * np.sqrt(3.0) / 2.0
    # Columns placed symmetrically about the container's centre line, either with a
    # column on it or with the line between two columns (whichever fits more discs),
    # every other column counted outwards raised by s/2: the lattice is its own mirror
    # image, so the two arms of a U-tube get the same sites and a leveled fill is level.
    rows = np.arange(int(np.floor((c.L_y - 2 * r_clear) / s)) + 2)
    best = None
    for offsets in _symmetric_columns((c.L_x / 2 - r_clear) / sx):
        off, row = (a.ravel() for a in np.meshgrid(offsets, rows, indexing="ij"))
        raised = np.floor(np.abs(off)) % 2  # 0, 1, 0, ... outwards: mirror-equal
        pts = np.stack([c.L_x / 2 + off * sx, r_clear + (row + 0.5 * raised) * s], axis=1)
        pts = pts[core.inside(pts) & (core.clearance(pts) >= r_clear)]
        if best is None or len(pts) > len(best):
            best = pts
    pts = best
    order = np.lexsort((pts[:, 0], pts[:, 1]))
    return pts[order]


def _symmetric_columns(half: float):
    """Column offsets from the centre line (in column spacings) reaching at most
    `half` out: a column on the line, or the line between two columns."""
    n = int(np.floor(half))
    yield np.arange(-n, n + 1, dtype=float)
    m = int(np.floor(half - 0.5))
    yield np.arange(-m - 1, m + 1) + 0.5


def make_fill(scene: Scene, rng: np.random.Generator) -> Fill:
    g, c = scene.grains, scene.container
    sites = lattice_sites(scene)
    top = sites[:, 1] + 0.5 * g.max_diameter
    fill_h = scene.fill_height
    tol = 1e-9
    if g.n is None:
        n = int(np.count_nonzero(top <= fill_h + 0.5 * g.max_diameter * (1 + g.gap) + tol))
        if n == 0:
            raise SceneError(f"grains.fill_height = {fill_h!r} is invalid: no grain fits below it")
    else:
        n = g.n
        if n > len(sites):
            raise SceneError(
                f"grains.n = {n} is invalid: must be <= {len(sites)}, the grains of diameter "
                f"{g.max_diameter:g} that fit the container"
            )

    if c.kind != "box" and g.height_difference != 0.0:
        chosen = _unbalanced(scene, sites, n)
    else:
        chosen = sites[:n]

    # Jitter inside the gap breaks the lattice's symmetry without creating overlaps.
    jitter = 0.25 * g.gap * g.diameter
    pos = chosen + rng.uniform(-jitter, jitter, size=chosen.shape)
    diam = diameters(g, n, rng)
    return Fill(positions=np.ascontiguousarray(pos), diameters=diam)


def diameters(g, n: int, rng: np.random.Generator) -> np.ndarray:
    """n diameters drawn as ``grains.size_distribution`` says (scene.Grains); every one
    within diameter (1 +- polydispersity), so the lattice of the largest fits them all."""
    if g.polydispersity == 0:
        return np.full(n, g.diameter)
    if g.size_distribution == "uniform":
        return g.diameter * (1.0 + g.polydispersity * rng.uniform(-1.0, 1.0, size=n))
    from scipy.stats import truncnorm

    bound = g.polydispersity / g.size_sigma
    z = truncnorm.rvs(-bound, bound, size=n, random_state=rng)
    return g.diameter * (1.0 + g.size_sigma * z)


def _unbalanced(scene: Scene, sites: np.ndarray, n: int) -> np.ndarray:
    left_x0, left_x1, right_x0, right_x1, y0 = arm_ranges(scene)
    x, y = sites[:, 0], sites[:, 1]
    in_left = (y >= y0) & (x >= left_x0) & (x <= left_x1)
    in_right = (y >= y0) & (x >= right_x0) & (x <= right_x1)
    channel = sites[~(in_left | in_right)]
    left, right = sites[in_left], sites[in_right]
    n_arms = n - len(channel)
    if n_arms < 2:
        raise SceneError(
            f"grains.height_difference = {scene.grains.height_difference!r} needs grains in "
            f"both arms, but N = {n} does not fill the bottom channel ({len(channel)} sites)"
        )
    lo = max(1, n_arms - len(right))
    hi = min(len(left), n_arms - 1)
    if lo > hi:
        raise SceneError(f"grains.n = {n} is invalid: the arms cannot hold {n_arms} grains")
    cum_l = np.cumsum(left[:, 1])
    cum_r = np.cumsum(right[:, 1])
    n_left = np.arange(lo, hi + 1)
    n_right = n_arms - n_left
    dy = cum_l[n_left - 1] / n_left - cum_r[n_right - 1] / n_right
    target = scene.grains.height_difference
    k = int(np.argmin(np.abs(dy - target)))
    if abs(dy[k] - target) > 1.0:
        raise SceneError(
            f"grains.height_difference = {target!r} is invalid: with N = {n} it must lie in "
            f"[{dy.min():.4g}, {dy.max():.4g}]"
        )
    return np.concatenate([channel, left[: n_left[k]], right[: n_right[k]]])
