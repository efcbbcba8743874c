"""Coarse-grained continuum fields of the grains (Goldhirsch, Granular Matter 12, 239
(2010); Weinhart et al., Granular Matter 14, 289 (2012)), docs/analysis.md.

    from utube.analysis import fields
    grid = fields.Grid.over(sim, spacing=1.0)          # or Grid.at(sim, points)
    kernel = fields.Kernel("gaussian", width=1.0)      # or "lucy"
    f = fields.coarse_grain(sim, grid, kernel)         # one snapshot
    f.density, f.velocity, f.temperature, f.stress, f.pressure

A field at a point r is a sum over grains weighted by a kernel phi(r - r_i) normalised to
one in 2D. With the grains' masses m_i and velocities v_i:

* number density n = sum phi, density rho = sum m phi, momentum j = sum m v phi, velocity
  u = j / rho;
* kinetic stress sigma_k = -(sum m v v phi - rho u u) (the fluctuations about the
  coarse-grained velocity at r, Weinhart's form);
* contact stress sigma_c = sum_c f_c b_c^T int_0^1 phi(r - a_c - s b_c) ds over the
  contacts c: for a grain pair, f the force on i from j, a = r_i and b = r_j - r_i; for a
  soft wall, f the force on the grain, a its centre and b from it to the contact point.
  Hard walls act by impulses: they have no contacts and add nothing to sigma_c;
* the stress sigma = sigma_k + sigma_c, tension positive, so a compressed bed has
  negative diagonal components and the pressure is p = -tr(sigma) / 2;
* the granular temperature T = -tr(sigma_k) / (2 n): the kinetic energy of the velocity
  fluctuations per grain and per degree of freedom (m0 g d), so that the kinetic
  pressure is n T.

Averages over snapshots (``average``, ``phase_average``) average n, rho, j, sigma_k and
sigma_c; u and T are then formed from the averages (u = <j>/<rho>, T = -tr<sigma_k>/(2<n>)),
so T is the mean fluctuation about each snapshot's own coarse-grained velocity.

Fields sampled during a run go into its run file (``record``) as a snapshot column
(``/fields/coarse_grained``), so they survive a resume; ``read_fields`` reads them.

Layer: analysis (imports the facade and ``utube.io``; docs/architecture.md).
"""

from __future__ import annotations

import math
import numbers
import time
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree
from scipy.special import erf

from ..io import readers, runfile
from ..simulation import _positive  # the facade's check of a positive argument, one copy
from ..writers import Writer

__all__ = [
    "QUANTITIES",
    "KERNELS",
    "Kernel",
    "Grid",
    "Fields",
    "coarse_grain",
    "coarse_grain_state",
    "average",
    "phase_average",
    "drive_phase",
    "stack",
    "FieldWriter",
    "record",
    "read_fields",
    "COLUMN",
]

KERNELS = ("gaussian", "lucy")
#: What a Fields' ``values`` hold, in this order along its quantity axis.
QUANTITIES = (
    "number_density",
    "density",
    "momentum_x",
    "momentum_y",
    "kinetic_stress_xx",
    "kinetic_stress_xy",
    "kinetic_stress_yy",
    "contact_stress_xx",
    "contact_stress_xy",
    "contact_stress_yx",
    "contact_stress_yy",
)
_Q = {name: k for k, name in enumerate(QUANTITIES)}
#: The run file's snapshot column (``/fields/coarse_grained``) and its kind.
COLUMN = "coarse_grained"
_KIND = "utube.analysis.fields"
# Lucy's support c for a per-axis standard deviation w: <x^2> = 5 c^2 / 56.
_LUCY_SUPPORT = math.sqrt(56.0 / 5.0)
# Gauss-Legendre points of the Lucy kernel's line integral, on each side of the foot of
# the perpendicular within the part of the branch inside its support (the Gaussian's
# is exact).
_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)
_CHUNK = 16384  # (contact, point) pairs evaluated at once


@dataclass(frozen=True)
class Kernel:
    """The coarse-graining kernel, normalised to one in 2D. ``width`` w (d) is its
    standard deviation along each axis for both kinds, so the same w is the same
    resolution:

    * "gaussian": exp(-r^2 / 2 w^2) / (2 pi w^2 (1 - exp(-cutoff^2 / 2))), cut off at
      r = cutoff w (default 3) and renormalised for the cut;
    * "lucy": 5 / (pi c^2) (1 + 3 r/c) (1 - r/c)^3 for r < c, with c = sqrt(56/5) w
      = 3.35 w (``cutoff`` does not apply)."""

    kind: str = "gaussian"
    width: float = 1.0
    cutoff: float = 3.0

    def __post_init__(self):
        if self.kind not in KERNELS:
            raise ValueError(
                f"kind = {self.kind!r} is invalid: must be one of {', '.join(KERNELS)}"
            )
        object.__setattr__(self, "width", _positive("width", self.width, "d"))
        object.__setattr__(self, "cutoff", _positive("cutoff", self.cutoff, "widths"))

    @property
    def support(self) -> float:
        """The radius (d) beyond which the kernel is zero."""
        if self.kind == "gaussian":
            return self.cutoff * self.width
        return _LUCY_SUPPORT * self.width

    def __call__(self, r) -> np.ndarray:
        """phi at distances r (d), in 1/d^2."""
        r = np.asarray(r, dtype=float)
        w, c = self.width, self.support
        if self.kind == "gaussian":
            norm = 2.0 * math.pi * w * w * -math.expm1(-0.5 * self.cutoff**2)
            return np.where(r < c, np.exp(-0.5 * (r / w) ** 2) / norm, 0.0)
        u = np.maximum(1.0 - r / c, 0.0)  # 1 + 3 r/c = 4 - 3 u
        return (5.0 / (math.pi * c * c)) * (u * u * u) * (4.0 - 3.0 * u)

    def line(self, q: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``int_0^1 phi(abs(q - s b)) ds`` for rows of q (the field point minus the segment's
        start) and b (the segment): the part of the segment inside the support, exact for
        the Gaussian (erf) and by 8-point Gauss-Legendre on each side of the point's foot
        for Lucy."""
        q = np.asarray(q, dtype=float)
        b = np.asarray(b, dtype=float)
        length = np.hypot(b[:, 0], b[:, 1])
        e = b / length[:, None]
        u = q[:, 0] * e[:, 0] + q[:, 1] * e[:, 1]  # along the segment
        h2 = np.maximum(q[:, 0] ** 2 + q[:, 1] ** 2 - u * u, 0.0)  # distance^2 from its line
        c = self.support
        k = np.sqrt(np.maximum(c * c - h2, 0.0))
        s0 = np.clip((u - k) / length, 0.0, 1.0)
        s1 = np.clip((u + k) / length, 0.0, 1.0)
        w = self.width
        if self.kind == "gaussian":
            norm = 2.0 * math.pi * w * w * -math.expm1(-0.5 * self.cutoff**2)
            a = math.sqrt(2.0) * w
            span = erf((s1 * length - u) / a) - erf((s0 * length - u) / a)
            out = np.exp(-0.5 * h2 / (w * w)) * (a * math.sqrt(math.pi) / 2.0) * span
            return np.where(s1 > s0, out / (length * norm), 0.0)
        # Split at the foot of the perpendicular from the point: phi is a polynomial in
        # r, whose |t|^3 term has its kink there (exact on each side when the point lies
        # on the segment's line, nearly so beside it).
        foot = np.clip(u / length, s0, s1)
        out = np.zeros(len(q))
        for a, z in ((s0, foot), (foot, s1)):
            s = a[:, None] + (z - a)[:, None] * (0.5 * (_GL_X + 1.0))
            dx = q[:, 0, None] - s * b[:, 0, None]
            dy = q[:, 1, None] - s * b[:, 1, None]
            # A plain sum, not a BLAS product (whose threads would spin for 8 numbers a row).
            out += 0.5 * (z - a) * (self(np.hypot(dx, dy)) * _GL_W).sum(axis=1)
        return out


class Grid:
    """Where the fields are evaluated: ``points`` (P, 2) in the container's coordinates
    (d), arranged as ``shape`` ((ny, nx) for a regular grid, (P,) for chosen points);
    ``inside`` (shape) marks the points inside the container (the U-tube's partition
    lies within its bounding box). ``Grid.over`` makes a regular grid, ``Grid.at``
    takes chosen points."""

    def __init__(self, points, shape, inside, x=None, y=None):
        self.points = np.ascontiguousarray(points, dtype=float)
        self.shape = tuple(shape)
        self.inside = np.asarray(inside, dtype=bool).reshape(self.shape)
        self.x = x
        self.y = y
        self._tree = None

    @property
    def tree(self) -> cKDTree:
        if self._tree is None:
            self._tree = cKDTree(self.points)
        return self._tree

    @property
    def cell_area(self) -> float:
        """dx dy of a regular grid (d^2): each point's share of the plane."""
        if self.x is None:
            raise ValueError("cell_area needs a regular grid (Grid.over)")
        return float((self.x[1] - self.x[0]) * (self.y[1] - self.y[0]))

    @classmethod
    def over(cls, sim_or_scene, spacing: float = 1.0, margin: float = 0.0) -> Grid:
        """A regular grid over the container's bounding box [0, L_x] x [0, L_y]: the
        centres of ceil(L / spacing) equal cells along each axis (spacing d at most).
        ``margin`` (d, >= 0) widens the box on every side (for integrals that must hold
        every kernel whole)."""
        spacing = _positive("spacing", spacing, "d")
        _margin(margin)
        scene, container = _scene_and_container(sim_or_scene)
        axes = []
        for length in (scene.container.L_x, scene.container.L_y):
            lo, hi = -margin, length + margin
            n = max(1, math.ceil((hi - lo) / spacing - 1e-9))
            h = (hi - lo) / n
            axes.append(lo + h * (np.arange(n) + 0.5))
        x, y = axes
        xx, yy = np.meshgrid(x, y)
        pts = np.column_stack([xx.ravel(), yy.ravel()])
        return cls(pts, (len(y), len(x)), container.inside(pts), x=x, y=y)

    @classmethod
    def at(cls, sim_or_scene, points, margin: float = 0.0) -> Grid:
        """Chosen points (P, 2), each inside the container's bounding box [0, L_x] x
        [0, L_y] widened by ``margin`` (d) on every side."""
        _margin(margin)
        scene, container = _scene_and_container(sim_or_scene)
        pts = np.array(points, dtype=float).reshape(-1, 2)
        if len(pts) == 0 or not np.all(np.isfinite(pts)):
            raise ValueError("points must be a non-empty (P, 2) array of finite numbers")
        lx, ly = scene.container.L_x, scene.container.L_y
        m = margin
        out = (pts[:, 0] < -m) | (pts[:, 0] > lx + m) | (pts[:, 1] < -m) | (pts[:, 1] > ly + m)
        if np.any(out):
            k = int(np.flatnonzero(out)[0])
            raise ValueError(
                f"points[{k}] = {pts[k].tolist()} is invalid: must lie inside the container's "
                f"box [{-m:g}, {lx + m:g}] x [{-m:g}, {ly + m:g}]"
            )
        return cls(pts, (len(pts),), container.inside(pts))


def _margin(margin) -> None:
    if (
        isinstance(margin, bool)
        or not isinstance(margin, numbers.Real)
        or not math.isfinite(margin)
        or margin < 0
    ):
        raise ValueError(f"margin = {margin!r} is invalid: must be a finite number >= 0 (d)")


def _scene_and_container(sim_or_scene):
    from ..fill import make_container

    if hasattr(sim_or_scene, "positions"):
        return sim_or_scene.scene, sim_or_scene.container
    return sim_or_scene, make_container(sim_or_scene)


class Fields:
    """Coarse-grained fields on a Grid. ``values`` has shape lead + (11,) + grid.shape,
    the quantities of ``QUANTITIES`` along the quantity axis; lead is () for one
    snapshot or an average, (S,) for a run's snapshots (``read_fields``), (bins,) for a
    phase average. ``t``: the time(s) (t0) of the snapshot(s) (NaN for an average);
    ``samples``: snapshots averaged (per bin for a phase average); ``phase``: the phase
    bins' centres (rad) of a phase average, else None.

    Vectors end in an axis of 2 (x, y), tensors in two (sigma[..., a, b])."""

    def __init__(self, grid: Grid, kernel: Kernel, values, t=math.nan, samples=1, phase=None):
        self.grid = grid
        self.kernel = kernel
        self.values = np.asarray(values, dtype=float)
        self.t = t
        self.samples = samples
        self.phase = phase

    def quantity(self, name: str) -> np.ndarray:
        """One of ``QUANTITIES``, shaped lead + grid.shape."""
        axis = self.values.ndim - len(self.grid.shape) - 1
        return np.take(self.values, _Q[name], axis=axis)

    def __getitem__(self, k) -> Fields:
        """The k-th snapshot or phase bin of a series or a phase average."""
        t = self.t[k] if np.ndim(self.t) else self.t
        n = self.samples[k] if np.ndim(self.samples) else self.samples
        phase = None if self.phase is None else self.phase[k]
        return Fields(self.grid, self.kernel, self.values[k], t, n, phase)

    def __len__(self) -> int:
        return self.values.shape[0] if self.values.ndim > len(self.grid.shape) + 1 else 1

    @property
    def number_density(self) -> np.ndarray:
        """n = sum phi (grains / d^2)."""
        return self.quantity("number_density")

    @property
    def density(self) -> np.ndarray:
        """rho = sum m phi (m0 / d^2)."""
        return self.quantity("density")

    @property
    def momentum(self) -> np.ndarray:
        """j = sum m v phi (m0 / (d t0)), (..., 2)."""
        return np.stack([self.quantity("momentum_x"), self.quantity("momentum_y")], axis=-1)

    @property
    def velocity(self) -> np.ndarray:
        """u = j / rho (d/t0, tube frame), (..., 2); NaN where rho = 0."""
        rho = self.density
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(rho[..., None] > 0, self.momentum / rho[..., None], np.nan)

    def _tensor(self, prefix: str, symmetric: bool) -> np.ndarray:
        xx, yy = self.quantity(prefix + "_xx"), self.quantity(prefix + "_yy")
        xy = self.quantity(prefix + "_xy")
        yx = xy if symmetric else self.quantity(prefix + "_yx")
        return np.stack([np.stack([xx, xy], -1), np.stack([yx, yy], -1)], -2)

    @property
    def kinetic_stress(self) -> np.ndarray:
        """sigma_k = -(sum m v v phi - rho u u) (m0 g / d, tension positive), (..., 2, 2)."""
        return self._tensor("kinetic_stress", True)

    @property
    def contact_stress(self) -> np.ndarray:
        """sigma_c = sum_c f_c b_c^T int phi ds (m0 g / d, tension positive), (..., 2, 2);
        sigma_c[..., a, b] = sum f_a b_b ... (not symmetric with tangential forces)."""
        return self._tensor("contact_stress", False)

    @property
    def stress(self) -> np.ndarray:
        """sigma = sigma_k + sigma_c (m0 g / d), (..., 2, 2)."""
        return self.kinetic_stress + self.contact_stress

    @property
    def pressure(self) -> np.ndarray:
        """p = -tr(sigma) / 2 (m0 g / d)."""
        s = self.stress
        return -0.5 * (s[..., 0, 0] + s[..., 1, 1])

    @property
    def kinetic_pressure(self) -> np.ndarray:
        """-tr(sigma_k) / 2 = n T (m0 g / d)."""
        return -0.5 * (self.quantity("kinetic_stress_xx") + self.quantity("kinetic_stress_yy"))

    @property
    def contact_pressure(self) -> np.ndarray:
        """-tr(sigma_c) / 2 (m0 g / d)."""
        return -0.5 * (self.quantity("contact_stress_xx") + self.quantity("contact_stress_yy"))

    @property
    def temperature(self) -> np.ndarray:
        """T = -tr(sigma_k) / (2 n): fluctuation kinetic energy per grain and per degree of
        freedom (m0 g d); NaN where n = 0."""
        n = self.number_density
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(n > 0, self.kinetic_pressure / n, np.nan)


def _bins(index: np.ndarray, weights: np.ndarray, size: int) -> np.ndarray:
    return np.bincount(index, weights=weights, minlength=size)


def _near(grid: Grid, centres: np.ndarray, radius: float):
    """(centre index, point index) of every point within ``radius`` of each centre: on a
    regular grid from the block of points around each centre (vectorised), for chosen
    points from a k-d tree."""
    empty = np.zeros(0, dtype=np.intp)
    if len(centres) == 0:
        return empty, empty
    if grid.x is None:
        hits = grid.tree.query_ball_point(centres, radius)
        counts = np.fromiter((len(h) for h in hits), dtype=np.intp, count=len(hits))
        if counts.sum() == 0:
            return empty, empty
        point = np.concatenate([np.asarray(h, dtype=np.intp) for h in hits if h])
        return np.repeat(np.arange(len(centres)), counts), point
    ny, nx = grid.shape
    hx, hy = grid.x[1] - grid.x[0] if nx > 1 else 1.0, grid.y[1] - grid.y[0] if ny > 1 else 1.0
    kx, ky = int(math.ceil(radius / hx)), int(math.ceil(radius / hy))
    ix = np.rint((centres[:, 0] - grid.x[0]) / hx).astype(np.intp)
    iy = np.rint((centres[:, 1] - grid.y[0]) / hy).astype(np.intp)
    ox, oy = np.meshgrid(np.arange(-kx, kx + 1), np.arange(-ky, ky + 1))
    px = ix[:, None] + ox.ravel()
    py = iy[:, None] + oy.ravel()
    dx = grid.x[np.clip(px, 0, nx - 1)] - centres[:, 0, None]
    dy = grid.y[np.clip(py, 0, ny - 1)] - centres[:, 1, None]
    keep = (px >= 0) & (px < nx) & (py >= 0) & (py < ny) & (dx * dx + dy * dy <= radius * radius)
    c, k = np.nonzero(keep)
    return c, py[c, k] * nx + px[c, k]


def coarse_grain_state(
    positions,
    velocities,
    masses,
    grid: Grid,
    kernel: Kernel,
    contacts=None,
    t: float = math.nan,
) -> Fields:
    """The fields of one state given as arrays: positions and velocities (N, 2), masses
    (N,), and ``contacts`` a ``utube.simulation.ContactForces`` (None: no contact
    stress)."""
    pos = np.asarray(positions, dtype=float)
    vel = np.asarray(velocities, dtype=float)
    m = np.asarray(masses, dtype=float)
    pts = grid.points
    size = len(pts)
    out = np.zeros((len(QUANTITIES), size))
    gi, pi = _near(grid, pos, kernel.support)
    phi = kernel(np.hypot(*(pts[pi] - pos[gi]).T))
    mphi = m[gi] * phi
    vx, vy = vel[gi, 0], vel[gi, 1]
    out[_Q["number_density"]] = _bins(pi, phi, size)
    rho = out[_Q["density"]] = _bins(pi, mphi, size)
    jx = out[_Q["momentum_x"]] = _bins(pi, mphi * vx, size)
    jy = out[_Q["momentum_y"]] = _bins(pi, mphi * vy, size)
    with np.errstate(invalid="ignore", divide="ignore"):
        inv = np.where(rho > 0, 1.0 / rho, 0.0)
    out[_Q["kinetic_stress_xx"]] = -(_bins(pi, mphi * vx * vx, size) - jx * jx * inv)
    out[_Q["kinetic_stress_xy"]] = -(_bins(pi, mphi * vx * vy, size) - jx * jy * inv)
    out[_Q["kinetic_stress_yy"]] = -(_bins(pi, mphi * vy * vy, size) - jy * jy * inv)
    if contacts is not None:
        starts = [pos[np.asarray(contacts.i, dtype=np.intp)]]
        branches = [np.asarray(contacts.branch, dtype=float)]
        forces = [np.asarray(contacts.normal) + np.asarray(contacts.tangential)]
        if len(contacts.wall_grain):
            starts.append(pos[np.asarray(contacts.wall_grain, dtype=np.intp)])
            branches.append(np.asarray(contacts.wall_branch, dtype=float))
            forces.append(np.asarray(contacts.wall_normal) + np.asarray(contacts.wall_tangential))
        a, b, f = (np.concatenate(v).reshape(-1, 2) for v in (starts, branches, forces))
        if len(a):
            half = 0.5 * float(np.max(np.hypot(b[:, 0], b[:, 1])))
            ci_all, pj_all = _near(grid, a + 0.5 * b, kernel.support + half)
            for k0 in range(0, len(ci_all), _CHUNK):  # in pieces that stay in cache
                ci, pj = ci_all[k0 : k0 + _CHUNK], pj_all[k0 : k0 + _CHUNK]
                q = pts[pj] - a[ci]
                # Only the points within the support of their segment (the block around
                # its middle holds more): the distance to it, clamped to its ends.
                bb = b[ci]
                s = np.clip(np.sum(q * bb, axis=1) / np.sum(bb * bb, axis=1), 0.0, 1.0)
                near = np.hypot(q[:, 0] - s * bb[:, 0], q[:, 1] - s * bb[:, 1]) < kernel.support
                ci, pj, q = ci[near], pj[near], q[near]
                line = kernel.line(q, b[ci])
                for name, (p, r) in (
                    ("xx", (0, 0)),
                    ("xy", (0, 1)),
                    ("yx", (1, 0)),
                    ("yy", (1, 1)),
                ):
                    out[_Q["contact_stress_" + name]] += _bins(pj, f[ci, p] * b[ci, r] * line, size)
    return Fields(grid, kernel, out.reshape((len(QUANTITIES),) + grid.shape), t=t)


def coarse_grain(sim, grid: Grid, kernel: Kernel, contacts: bool = True) -> Fields:
    """The fields of ``sim``'s current state (``contacts=False``: no contact stress,
    which saves the contacts' evaluation)."""
    if not isinstance(grid, Grid):
        raise TypeError("grid must be a utube.analysis.fields.Grid")
    if not isinstance(kernel, Kernel):
        raise TypeError("kernel must be a utube.analysis.fields.Kernel")
    return coarse_grain_state(
        sim.positions,
        sim.velocities,
        sim.masses,
        grid,
        kernel,
        sim.contact_forces() if contacts else None,
        t=sim.t,
    )


def drive_phase(t, omega: float) -> np.ndarray:
    """The drive's phase omega t mod 2 pi (rad): the tube is at -A sin(phase) and its
    acceleration A omega^2 sin(phase) (docs/model.md, "Drive"); t = 0 is the start of
    shaking."""
    return np.mod(omega * np.asarray(t, dtype=float), 2.0 * math.pi)


def _series(fields: Fields) -> Fields:
    if fields.values.ndim != len(fields.grid.shape) + 2:
        raise ValueError("fields must be a series of snapshots (read_fields, or stack)")
    return fields


def average(fields: Fields) -> Fields:
    """The time average of a series of snapshots (``read_fields``)."""
    fields = _series(fields)
    if len(fields) < 1:
        raise ValueError("average needs at least one snapshot")
    return Fields(fields.grid, fields.kernel, fields.values.mean(axis=0), samples=len(fields))


def phase_average(fields: Fields, omega: float, bins: int) -> Fields:
    """The average of a series of snapshots in ``bins`` equal bins of the drive's phase
    omega t mod 2 pi (``drive_phase``): values (bins, 11, ...), ``samples`` per bin (a
    bin without snapshots holds NaN), ``phase`` the bins' centres."""
    fields = _series(fields)
    if isinstance(bins, bool) or not isinstance(bins, (int, np.integer)) or bins < 1:
        raise ValueError(f"bins = {bins!r} is invalid: must be a whole number >= 1")
    omega = _positive("omega", omega, "1/t0")
    k = np.minimum((drive_phase(fields.t, omega) / (2 * math.pi) * bins).astype(int), bins - 1)
    counts = np.bincount(k, minlength=bins)
    sums = np.zeros((bins,) + fields.values.shape[1:])
    np.add.at(sums, k, fields.values)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = sums / counts.reshape((bins,) + (1,) * (sums.ndim - 1))
    centres = 2 * math.pi * (np.arange(bins) + 0.5) / bins
    return Fields(fields.grid, fields.kernel, mean, samples=counts, phase=centres)


def stack(snapshots) -> Fields:
    """Snapshots (Fields of one state each, on one grid and kernel) as a series."""
    snaps = list(snapshots)
    if not snaps:
        raise ValueError("stack needs at least one snapshot")
    values = np.stack([s.values for s in snaps])
    return Fields(snaps[0].grid, snaps[0].kernel, values, t=np.array([s.t for s in snaps]))


# ---- sampling during a run, in memory --------------------------------------------------
class FieldWriter(Writer):
    """A writer of ``Simulation.run`` that coarse-grains the state at every ``every``-th
    sample moment of the run (the run's ``sample_interval`` sets the spacing) and keeps
    the time average (``average``) and, with ``phase_bins``, the average in bins of the
    drive's phase (``phase_average``); ``keep=True`` also keeps every snapshot
    (``series``). In memory only: ``record`` puts fields into a run file."""

    def __init__(
        self,
        grid: Grid,
        kernel: Kernel,
        *,
        every: int = 1,
        phase_bins: int | None = None,
        keep: bool = False,
    ):
        if not isinstance(grid, Grid):
            raise TypeError("grid must be a utube.analysis.fields.Grid")
        if not isinstance(kernel, Kernel):
            raise TypeError("kernel must be a utube.analysis.fields.Kernel")
        if isinstance(every, bool) or not isinstance(every, (int, np.integer)) or every < 1:
            raise ValueError(f"every = {every!r} is invalid: must be a whole number >= 1")
        if phase_bins is not None and (
            isinstance(phase_bins, bool)
            or not isinstance(phase_bins, (int, np.integer))
            or phase_bins < 1
        ):
            raise ValueError(
                f"phase_bins = {phase_bins!r} is invalid: must be a whole number >= 1 (or None)"
            )
        self.grid, self.kernel, self.every, self.keep = grid, kernel, int(every), keep
        self.bins = phase_bins
        self._seen = 0
        self._sum = np.zeros((len(QUANTITIES),) + grid.shape)
        self._n = 0
        self._bin_sum = None if phase_bins is None else np.zeros((phase_bins,) + self._sum.shape)
        self._bin_n = None if phase_bins is None else np.zeros(phase_bins, dtype=np.int64)
        self._kept: list[Fields] = []
        self.omega = math.nan
        #: seconds spent coarse-graining (contacts included)
        self.seconds = 0.0

    def begin(self, sim, info) -> None:
        if self.bins is not None:
            d = sim.scene.drive
            if d.waveform == "none":
                raise ValueError("phase_bins needs a drive: the scene's drive.waveform is 'none'")
            self.omega = d.omega

    def sample(self, sim, row) -> None:
        self._seen += 1
        if (self._seen - 1) % self.every:
            return
        wall = time.perf_counter()
        f = coarse_grain(sim, self.grid, self.kernel)
        self.seconds += time.perf_counter() - wall
        self._sum += f.values
        self._n += 1
        if self.bins is not None:
            k = min(int(drive_phase(sim.t, self.omega) / (2 * math.pi) * self.bins), self.bins - 1)
            self._bin_sum[k] += f.values
            self._bin_n[k] += 1
        if self.keep:
            self._kept.append(f)

    @property
    def samples(self) -> int:
        return self._n

    @property
    def average(self) -> Fields:
        """The time average of the snapshots taken."""
        if self._n == 0:
            raise ValueError("no fields were sampled yet")
        return Fields(self.grid, self.kernel, self._sum / self._n, samples=self._n)

    @property
    def phase_average(self) -> Fields:
        """The average in each phase bin (``phase_average``'s layout)."""
        if self.bins is None:
            raise ValueError("this FieldWriter has no phase bins (phase_bins=None)")
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = self._bin_sum / self._bin_n.reshape((-1,) + (1,) * self._sum.ndim)
        centres = 2 * math.pi * (np.arange(self.bins) + 0.5) / self.bins
        return Fields(self.grid, self.kernel, mean, samples=self._bin_n.copy(), phase=centres)

    @property
    def series(self) -> Fields:
        """Every snapshot taken (``keep=True``)."""
        if not self.keep:
            raise ValueError("this FieldWriter keeps no snapshots (keep=False)")
        return stack(self._kept)


# ---- the run file ----------------------------------------------------------------------
def record(out, grid: Grid, kernel: Kernel) -> None:
    """Sample the fields at every snapshot of the run written to ``out`` (a
    ``utube.io.RunFile`` not yet begun): they go into its ``/fields/coarse_grained`` as a
    snapshot column and survive a resume (``utube.io.resume`` once this module is
    imported). ``sim.run(..., out=out, snapshot_interval=...)`` sets how often."""
    if not isinstance(grid, Grid):
        raise TypeError("grid must be a utube.analysis.fields.Grid")
    if not isinstance(kernel, Kernel):
        raise TypeError("kernel must be a utube.analysis.fields.Kernel")
    out.add_column(
        COLUMN,
        kind=_KIND,
        shape=(len(QUANTITIES),) + grid.shape,
        unit="see quantities",
        attrs={
            "quantities": list(QUANTITIES),
            "kernel": kernel.kind,
            "width": kernel.width,
            "cutoff": kernel.cutoff,
            "grid_shape": np.array(grid.shape, dtype=np.int64),
        },
        data={"points": grid.points, "inside": grid.inside},
        compute=lambda sim: coarse_grain(sim, grid, kernel).values,
    )


def _spec(group) -> tuple[Grid, Kernel]:
    shape = tuple(int(k) for k in group.attrs["grid_shape"])
    grid = Grid(group["points"][()], shape, group["inside"][()])
    if len(shape) == 2:
        pts = grid.points.reshape(shape + (2,))
        grid.x, grid.y = pts[0, :, 0], pts[:, 0, 1]
    kernel = Kernel(
        str(group.attrs["kernel"]), float(group.attrs["width"]), float(group.attrs["cutoff"])
    )
    return grid, kernel


def _column_from_file(group):
    """What a resumed run computes for the column: the file's own grid and kernel."""
    grid, kernel = _spec(group)
    return lambda sim: coarse_grain(sim, grid, kernel).values


runfile.register_column(_KIND, _column_from_file)


def read_fields(path) -> Fields:
    """The fields sampled into a run file (``record``): a series (S snapshots), ``t``
    their times (t0)."""
    t, values, group = readers.read_column(path, COLUMN, _spec)
    grid, kernel = group
    return Fields(grid, kernel, values, t=t)
