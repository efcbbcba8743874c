"""Observables of a state beyond the engine's own: the free surface of each arm.

Delta y (docs/model.md) compares the arms' centres of mass. ``dy_surface`` compares the
tops of their columns, which is what one reads off a picture of the tube and what
the paper's fill height L_y/2 refers to.

Definition (docs/model.md). For each arm, take the grains whose centres lie in it
(x inside the arm, y >= the arms' lower end). Two of them are linked when their gap
is below ``contact_tolerance`` (in d): r_ij < d_ij + contact_tolerance. The arm's
bed is the largest connected cluster of these links, so grains thrown up from the
surface (or a loose one stuck high on a wall) do not count. Across the arm, in bins
of width ``bin_width`` (d), the surface height of a bin is the highest disc top
y_i + d_i/2 of the bed's grains centred in it; the arm's surface height is the mean
over the bins that hold bed grains. dy_surface = h_left - h_right, signed like
Delta y.

Cost: one k-d tree and a connected-components pass per arm (scipy), about a
millisecond for the paper's tube, paid once per sample.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["surface_heights", "surface_height_difference", "CONTACT_TOLERANCE", "BIN_WIDTH"]

CONTACT_TOLERANCE = 0.1  # d
BIN_WIDTH = 1.0  # d


def _arm_surface(
    pos: np.ndarray, diam: np.ndarray, x0: float, x1: float, y0: float, tol: float, bin_width: float
) -> float:
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    sel = (pos[:, 0] >= x0) & (pos[:, 0] <= x1) & (pos[:, 1] >= y0)
    p, d = pos[sel], diam[sel]
    n = len(p)
    if n == 0:
        return math.nan
    if n > 1:
        pairs = cKDTree(p).query_pairs(r=float(d.max()) + tol, output_type="ndarray")
        if len(pairs):
            i, j = pairs[:, 0], pairs[:, 1]
            r = np.hypot(*(p[i] - p[j]).T)
            keep = r < 0.5 * (d[i] + d[j]) + tol
            i, j = i[keep], j[keep]
        else:
            i = j = np.zeros(0, dtype=np.intp)
        graph = coo_matrix((np.ones(len(i)), (i, j)), shape=(n, n))
        _, label = connected_components(graph, directed=False)
        counts = np.bincount(label)
        # Largest cluster; a tie goes to the one holding the lowest grain.
        best = np.flatnonzero(counts == counts.max())
        if len(best) > 1:
            lowest = [p[label == b, 1].min() for b in best]
            best = best[int(np.argmin(lowest))]
        else:
            best = best[0]
        bed = label == best
        p, d = p[bed], d[bed]
    nbins = max(1, int(round((x1 - x0) / bin_width)))
    b = np.clip(((p[:, 0] - x0) / (x1 - x0) * nbins).astype(int), 0, nbins - 1)
    tops = np.full(nbins, -np.inf)
    np.maximum.at(tops, b, p[:, 1] + 0.5 * d)
    return float(np.mean(tops[np.isfinite(tops)]))


def surface_heights(
    positions,
    diameters,
    arms,
    contact_tolerance: float = CONTACT_TOLERANCE,
    bin_width: float = BIN_WIDTH,
) -> tuple[float, float]:
    """(h_left, h_right): the free-surface height (d) of each arm's bed (module
    docstring). ``arms`` = (left_x0, left_x1, right_x0, right_x1, y0), as
    ``utube.fill.arm_ranges`` gives it; None (a box) gives (nan, nan)."""
    if arms is None:
        return math.nan, math.nan
    if not (contact_tolerance >= 0 and bin_width > 0):
        raise ValueError(
            f"contact_tolerance = {contact_tolerance!r} must be >= 0 and "
            f"bin_width = {bin_width!r} > 0 (d)"
        )
    pos = np.asarray(positions, dtype=float)
    diam = np.broadcast_to(np.asarray(diameters, dtype=float), (len(pos),))
    lx0, lx1, rx0, rx1, y0 = arms
    return (
        _arm_surface(pos, diam, lx0, lx1, y0, contact_tolerance, bin_width),
        _arm_surface(pos, diam, rx0, rx1, y0, contact_tolerance, bin_width),
    )


def surface_height_difference(positions, diameters, arms, **kwargs) -> float:
    """dy_surface = h_left - h_right (d), see :func:`surface_heights`."""
    left, right = surface_heights(positions, diameters, arms, **kwargs)
    return left - right
