"""Initial states: discs on a triangular lattice, filling the container from the bottom.

The lattice has vertical columns (spacing sqrt(3)/2 s, every other column raised by
s/2, s = d_max (1 + gap)), anchored a gap away from the lower-left corner; a site is
kept when its disc lies inside the container and clear of every wall. In an arm of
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
    if c.kind == "utube":
        return _core.Container.utube(c.L_x, c.L_y, c.d_t, c.bottom_height, c.lid)
    return _core.Container.box(c.L_x, c.L_y)


def arm_ranges(scene: Scene):
    """(left_x0, left_x1, right_x0, right_x1, y0) of the arms, or None for a box."""
    c = scene.container
    if c.kind != "utube":
        return None
    return (0.0, c.d_t, c.L_x - c.d_t, c.L_x, c.bottom_height)


def lattice_sites(scene: Scene) -> np.ndarray:
    """All lattice sites of the container, sorted bottom-up (by y, then x)."""
    g, c = scene.grains, scene.container
    core = make_container(scene)
    d = g.max_diameter
    s = d * (1.0 + g.gap)
    r_clear = 0.5 * s
    sx = s * np.sqrt(3.0) / 2.0
    x0 = r_clear
    ncol = int(np.floor((c.L_x - 2 * r_clear) / sx)) + 1
    nrow = int(np.floor((c.L_y - 2 * r_clear) / s)) + 2
    col, row = np.meshgrid(np.arange(ncol), np.arange(nrow), indexing="ij")
    pts = np.stack([x0 + col.ravel() * sx,
                    r_clear + row.ravel() * s + 0.5 * s * (col.ravel() % 2)], axis=1)
    keep = core.inside(pts) & (core.clearance(pts) >= r_clear)
    pts = pts[keep]
    order = np.lexsort((pts[:, 0], pts[:, 1]))
    return pts[order]


def _height_difference(y_left: np.ndarray, y_right: np.ndarray) -> float:
    return float(y_left.mean() - y_right.mean())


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

    if c.kind == "utube" and g.height_difference != 0.0:
        chosen = _unbalanced(scene, sites, n)
    else:
        chosen = sites[:n]

    # Jitter inside the gap breaks the lattice's symmetry without creating overlaps.
    jitter = 0.25 * g.gap * g.diameter
    pos = chosen + rng.uniform(-jitter, jitter, size=chosen.shape)
    if g.polydispersity > 0:
        diam = g.diameter * (1.0 + g.polydispersity * rng.uniform(-1.0, 1.0, size=n))
    else:
        diam = np.full(n, g.diameter)
    return Fill(positions=np.ascontiguousarray(pos), diameters=diam)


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
