"""utube.Simulation: the facade over the C++ engine (SPEC 5)."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from . import _core
from .fill import arm_ranges, make_container, make_fill
from .progress import Chunker, Progress
from .scene import Scene
from .series import TimeSeries

SimulationError = _core.SimulationError


def engine_config(scene: Scene, seed: int, specialise: bool = True) -> "_core.Config":
    """The engine's configuration for ``scene`` and ``seed``: the one place where scene
    fields become engine fields (named, typed, no defaults on the C++ side, so a field
    left out or misspelt here is an error). ``specialise=False`` runs the general
    kernel whatever the scene (for tests of the compiled-out paths)."""
    c, w = scene.contact, scene.walls
    arms = arm_ranges(scene)
    return _core.Config(
        contact=_core.ContactParams(k_n=c.k_n, gamma_n=c.gamma_n, gamma_s=c.gamma_s, mu=c.mu,
                                    dashpot_mass=_core.DashpotMass.__members__[c.dashpot_mass]),
        walls=_core.WallParams(model=_core.WallModel.__members__[w.model], e_w=w.e_w,
                               frame=_core.WallFrame.__members__[w.frame],
                               trigger=_core.WallTrigger.__members__[w.trigger],
                               k_n=scene.wall_k_n, gamma_s=scene.wall_gamma_s, mu=scene.wall_mu),
        drive=_core.Drive(g=scene.gravity.g, amplitude=scene.drive.amplitude,
                          omega=scene.drive.omega, enabled=scene.drive.enabled),
        arms=_core.Arms.none() if arms is None else _core.Arms(
            left_x0=arms[0], left_x1=arms[1], right_x0=arms[2], right_x1=arms[3], y0=arms[4]),
        dt=scene.dt, skin=scene.integrator.skin, max_overlap=scene.integrator.max_overlap,
        dashpot=_core.DashpotVelocity.__members__[scene.integrator.dashpot_velocity],
        precision=_core.Precision.__members__[scene.integrator.precision],
        specialise=bool(specialise), seed=int(seed),
    )


@dataclass(frozen=True)
class SettleResult:
    time: float  # t0 spent settling
    kinetic_energy_per_grain: float
    converged: bool


def _steps_for(duration: float, dt: float, name: str) -> int:
    """Whole number of steps in `duration`; refuses intervals that are not multiples of dt."""
    n = int(round(duration / dt))
    if abs(n * dt - duration) > 1e-9 * max(duration, dt):
        raise ValueError(f"{name} = {duration!r} is not a whole number of time steps dt = {dt!r}")
    return n


class Simulation:
    """One simulation of a scene.

    ``Simulation(scene, seed=0)`` fills the container (SPEC 2); ``positions=`` and
    ``velocities=`` ((N, 2) arrays) place the grains instead, with ``diameters=``
    (default: all ``grains.diameter``). The seed drives the fill's jitter and the
    wall-collision random stream; the same scene and seed give the same bits.

    ``positions`` and ``velocities`` are (N, 2) float64 views of the engine's memory
    (no copy; row i is grain i for the whole run). Writing into them is allowed: the
    next step notices the change and recomputes forces and neighbours.

    ``threads``: OpenMP threads of the time loop (default 1). Any number gives the
    same bits; it pays for large N (docs/performance.md).
    """

    def __init__(self, scene: Scene, seed: int = 0, positions=None, velocities=None,
                 diameters=None, threads: int = 1):
        if not isinstance(scene, Scene):
            raise TypeError("scene must be a utube.Scene")
        if not isinstance(seed, (int, np.integer)) or seed < 0 or seed >= 2**64:
            raise ValueError(f"seed = {seed!r} is invalid: must be an integer in [0, 2^64)")
        self.scene = scene
        self.seed = int(seed)
        rng = np.random.default_rng(self.seed)
        if positions is None:
            if velocities is not None or diameters is not None:
                raise ValueError("velocities= and diameters= need positions=")
            fill = make_fill(scene, rng)
            pos, diam = fill.positions, fill.diameters
        else:
            pos = np.array(positions, dtype=np.float64)
            if pos.ndim != 2 or pos.shape[1] != 2 or len(pos) == 0:
                raise ValueError(f"positions must have shape (N, 2) with N >= 1, got {pos.shape}")
            diam = (np.full(len(pos), scene.grains.diameter) if diameters is None
                    else np.array(diameters, dtype=np.float64))
            if diam.shape != (len(pos),) or not np.all(diam > 0):
                raise ValueError("diameters must have shape (N,) and be > 0")
        n = len(pos)
        vel = np.zeros((n, 2)) if velocities is None else np.array(velocities, dtype=np.float64)
        if vel.shape != (n, 2):
            raise ValueError(f"velocities must have shape ({n}, 2), got {vel.shape}")
        if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(vel))):
            raise ValueError("positions and velocities must be finite")
        self._container = make_container(scene)
        if positions is not None:
            self._check_placement(pos)
        mass = np.pi * scene.grains.density * diam**2 / 4.0
        self._engine = _core.Engine(self._container, engine_config(scene, self.seed), pos, vel,
                                    0.5 * diam, mass, threads=_check_threads(threads))

    def _check_placement(self, pos) -> None:
        inside = self._container.inside(pos)
        if not np.all(inside):
            i = int(np.flatnonzero(~inside)[0])
            raise ValueError(f"positions[{i}] = {pos[i].tolist()} lies outside the container")

    # ---- state ---------------------------------------------------------------------
    @property
    def positions(self) -> np.ndarray:
        return self._engine.positions

    @property
    def velocities(self) -> np.ndarray:
        return self._engine.velocities

    @property
    def forces(self) -> np.ndarray:
        """Contact forces of the last step (read-only view)."""
        return self._engine.forces

    @property
    def diameters(self) -> np.ndarray:
        return 2.0 * self._engine.radius

    @property
    def masses(self) -> np.ndarray:
        return self._engine.mass

    @property
    def n_grains(self) -> int:
        return self._engine.n

    @property
    def t(self) -> float:
        """Time since the start of shaking (t0); settling ends at t = 0."""
        return self._engine.t

    @property
    def step_count(self) -> int:
        """Steps taken since the start, settling included."""
        return self._engine.step_count

    @property
    def dt(self) -> float:
        return self.scene.dt

    @property
    def threads(self) -> int:
        """OpenMP threads of the time loop; settable (the bits do not change)."""
        return self._engine.threads

    @threads.setter
    def threads(self, value: int) -> None:
        self._engine.threads = _check_threads(value)

    @property
    def container(self):
        return self._container

    # ---- stepping --------------------------------------------------------------------
    def step(self, n: int = 1) -> None:
        """Advance n time steps (native loop, GIL released)."""
        if n < 0:
            raise ValueError(f"n = {n} must be >= 0")
        self._engine.step(int(n))

    def settle(self, max_time: float | None = None, ke_per_grain: float | None = None) -> SettleResult:
        """Let the grains come to rest under plain gravity (drive off), then set t = 0.

        Stops when the kinetic energy per grain falls below ``ke_per_grain`` (default
        ``scene.settle.ke_per_grain``) after at least ``settle.min_time``, or at
        ``max_time``. Hard rough walls keep the grains pressed against them jiggling
        at about |F| dt / m, so "at rest" is a floor, not zero.
        """
        cfg = self.scene.settle
        max_time = cfg.max_time if max_time is None else max_time
        tol = cfg.ke_per_grain if ke_per_grain is None else ke_per_grain
        chunk = max(1, int(round(cfg.check_interval / self.dt)))
        min_steps = int(round(cfg.min_time / self.dt))
        max_steps = int(round(max_time / self.dt))
        eng = self._engine
        drive = eng.drive_enabled
        eng.drive_enabled = False
        done = 0
        ke = eng.kinetic_energy() / self.n_grains
        try:
            while done < max_steps:
                k = min(chunk, max_steps - done)
                eng.step(k)
                done += k
                ke = eng.kinetic_energy() / self.n_grains
                if done >= min_steps and ke < tol:
                    break
        finally:
            eng.drive_enabled = drive
        eng.set_time_origin_here()
        return SettleResult(time=done * self.dt, kinetic_energy_per_grain=ke, converged=ke < tol)

    def run(self, duration: float, sample_interval: float = 1.0, progress: bool = True,
            out=None) -> TimeSeries:
        """Shake for ``duration`` (t0), sampling every ``sample_interval`` (t0).

        Returns the TimeSeries of the samples at t_start, t_start + sample_interval,
        ..., t_start + duration. ``progress`` shows a tqdm bar on a terminal.
        ``out``: an HDF5 file to write the run to as it goes, with snapshots and
        checkpoints (``utube.io.run_to_file``, docs/output.md).
        """
        if not (duration >= 0):
            raise ValueError(f"duration = {duration!r} must be >= 0")
        if not (sample_interval > 0):
            raise ValueError(f"sample_interval = {sample_interval!r} must be > 0")
        if out is not None:
            from .io import run_to_file

            return run_to_file(self, duration, sample_interval, progress, out)
        n_total = _steps_for(duration, self.dt, "duration")
        n_sample = _steps_for(sample_interval, self.dt, "sample_interval")
        t_start = self.t
        rows = [self._sample()]
        bar = Progress(duration, progress)
        chunker = Chunker()
        done = since_sample = 0
        try:
            while done < n_total:
                k = chunker.next(min(n_sample - since_sample, n_total - done))
                wall = time.perf_counter()
                self._engine.step(k)
                chunker.record(k, time.perf_counter() - wall)
                done += k
                since_sample += k
                if since_sample == n_sample or done == n_total:
                    rows.append(self._sample())
                    since_sample = 0
                bar.update(self.t - t_start, k, rows[-1][1])
        finally:
            bar.close()
        return _rows_to_series(rows)

    # ---- checkpoints ------------------------------------------------------------------
    def save_checkpoint(self, path) -> None:
        """Write the full dynamical state to ``path`` (HDF5, written to a temporary
        file and renamed, so ``path`` always holds a whole checkpoint).
        ``Simulation.load_checkpoint(path)`` continues bit-identically."""
        from .io import save_checkpoint

        save_checkpoint(self, path)

    @classmethod
    def load_checkpoint(cls, path) -> "Simulation":
        """The Simulation saved by ``save_checkpoint(path)`` (or the checkpoint that
        ``utube run`` keeps beside its output, ``run.h5.ckpt``)."""
        from .io import load_checkpoint

        return load_checkpoint(path)

    def _sample(self) -> tuple:
        dy, nl, nr = self._engine.height_difference()
        return (self.t, dy, nl, nr, self._engine.kinetic_energy(),
                self.surface_height_difference())

    # ---- observables ------------------------------------------------------------------
    def height_difference(self) -> float:
        """Delta y now: y_cm(left arm) - y_cm(right arm) (SPEC 3); NaN for a box."""
        return self._engine.height_difference()[0]

    def surface_heights(self) -> tuple[float, float]:
        """Free-surface height (d) of each arm's bed: the mean over unit-wide bins of
        the highest disc top among the grains connected to the arm's largest cluster
        (``utube.observables``, docs/model.md); NaN for a box."""
        from .observables import surface_heights

        return surface_heights(self.positions, self.diameters, arm_ranges(self.scene))

    def surface_height_difference(self) -> float:
        """dy_surface now: surface height of the left arm minus the right (d)."""
        left, right = self.surface_heights()
        return left - right

    def arm_counts(self) -> tuple[int, int]:
        _, nl, nr = self._engine.height_difference()
        return nl, nr

    def kinetic_energy(self) -> float:
        return self._engine.kinetic_energy()

    def potential_energy(self) -> float:
        return self._engine.potential_energy()

    def contact_energy(self) -> float:
        return self._engine.contact_energy()

    def total_energy(self) -> float:
        """Kinetic + gravitational + elastic contact energy (tube frame, plain gravity)."""
        return self.kinetic_energy() + self.potential_energy() + self.contact_energy()

    def max_overlap(self) -> float:
        """Largest overlap now, as a fraction of the pair's contact distance."""
        return self._engine.max_overlap()

    def peak_overlap(self, reset: bool = False) -> float:
        """Largest overlap (fraction of the contact distance) any pair reached in any
        force evaluation since the last reset; ``reset=True`` starts a new window."""
        value = self._engine.peak_overlap()
        if reset:
            self._engine.reset_peak_overlap()
        return value

    def contacts(self) -> np.ndarray:
        """(K, 2) pairs i < j of grains in contact now."""
        return self._engine.contacts()

    def fill_heights(self) -> tuple[float, float]:
        """Surface height of the grains in each arm (U-tube): the mean over unit-wide
        bins across the arm of the highest disc top in the bin."""
        c = self.scene.container
        if c.kind != "utube":
            raise ValueError("fill_heights() needs a U-tube")
        pos, rad = self.positions, 0.5 * self.diameters
        out = []
        for x0 in (0.0, c.L_x - c.d_t):
            sel = (pos[:, 0] >= x0) & (pos[:, 0] <= x0 + c.d_t) & (pos[:, 1] >= c.bottom_height)
            if not np.any(sel):
                out.append(float("nan"))
                continue
            nbins = max(1, int(c.d_t))
            b = np.clip(((pos[sel, 0] - x0) / c.d_t * nbins).astype(int), 0, nbins - 1)
            top = pos[sel, 1] + rad[sel]
            tops = np.full(nbins, -np.inf)
            np.maximum.at(tops, b, top)
            out.append(float(np.mean(tops[np.isfinite(tops)])))
        return out[0], out[1]

    def __repr__(self) -> str:
        return (f"<utube.Simulation N={self.n_grains} t={self.t:.6g} "
                f"container={self.scene.container.kind} seed={self.seed}>")


def _check_threads(threads) -> int:
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 1:
        raise ValueError(f"threads = {threads!r} is invalid: must be a whole number >= 1")
    if threads > 1 and not _core.openmp:
        raise ValueError(f"threads = {threads} is invalid: this build of utube has no OpenMP, "
                         "so threads must be 1")
    return int(threads)


def _rows_to_series(rows) -> TimeSeries:
    a = list(zip(*rows))
    return TimeSeries(t=np.array(a[0], dtype=float), dy=np.array(a[1], dtype=float),
                      n_left=np.array(a[2], dtype=np.int64), n_right=np.array(a[3], dtype=np.int64),
                      kinetic_energy=np.array(a[4], dtype=float),
                      dy_surface=np.array(a[5], dtype=float))
