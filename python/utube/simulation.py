"""utube.Simulation: the facade over the C++ engine (the public API, README), and the package's one
time loop (``Simulation.run``, which hands samples, snapshots and checkpoint moments
to writers, ``utube.writers``).

Nothing here knows about files: ``utube.io`` registers the writer that
``run(out=path)`` uses and how checkpoints are stored (``register_io``), and depends on
this module, never the reverse (docs/architecture.md).
"""

from __future__ import annotations

import math
import numbers
import time
from dataclasses import dataclass

import numpy as np

from . import _core
from .errors import WriteError
from .fill import arm_ranges, make_container, make_fill
from .progress import Chunker
from .scene import Scene
from .series import TimeSeries
from .signals import RunInterrupted, StopOnSignal
from .state import SimState
from .timing import Grid, plan, steps_near
from .writers import ProgressWriter, RunInfo, Sample, SeriesWriter, Writer, rows_to_series

SimulationError = _core.SimulationError

__all__ = [
    "Simulation",
    "SimulationError",
    "ContactForces",
    "SettleResult",
    "Diagnostics",
    "engine_config",
    "register_io",
]

# How run(out=...) writes and how checkpoints are stored: registered by utube.io (the
# file layer depends on this module, not the other way round). utube/__init__ imports
# utube.io, so they are set whenever the package is.
_IO: dict = {"output": None, "save_checkpoint": None, "load_checkpoint": None}


def register_io(*, output, save_checkpoint, load_checkpoint) -> None:
    """The file layer's hooks: ``output(out, sim)`` -> the Writer that
    ``Simulation.run(out=...)`` writes with; ``save_checkpoint(sim, path)``;
    ``load_checkpoint(cls, path)`` -> a ``cls`` instance."""
    _IO.update(output=output, save_checkpoint=save_checkpoint, load_checkpoint=load_checkpoint)


def _io(name: str):
    hook = _IO[name]
    if hook is None:
        raise RuntimeError(f"{name} needs utube.io: import utube (not utube.simulation alone)")
    return hook


@dataclass(frozen=True)
class SettleResult:
    time: float  # t0 spent settling
    kinetic_energy_per_grain: float
    converged: bool


@dataclass(frozen=True)
class Diagnostics:
    """Counters of the engine since it was built (they do not affect the trajectory and
    are not carried by checkpoints): rough/specular wall collisions (velocity changes)
    and put-backs, neighbour-list builds, listed pairs and list slots now, the
    engine's memory (bytes), and which compiled paths it runs."""

    wall_collisions: int
    wall_put_backs: int
    neighbour_builds: int
    neighbour_pairs: int
    neighbour_slots: int
    memory_bytes: int
    monodisperse: bool
    friction: bool
    soft_walls: bool


def engine_config(scene: Scene, seed: int, specialise: bool = True) -> _core.Config:
    """The engine's configuration for ``scene`` and ``seed``: the one place where scene
    fields become engine fields (named, typed, no defaults on the C++ side, so a field
    left out or misspelt here is an error). ``specialise=False`` runs the general
    kernel whatever the scene (for tests of the compiled-out paths)."""
    c, w = scene.contact, scene.walls
    arms = arm_ranges(scene)
    return _core.Config(
        contact=_core.ContactParams(
            k_n=c.k_n,
            gamma_n=c.gamma_n,
            gamma_s=c.gamma_s,
            mu=c.mu,
            dashpot_mass=_core.DashpotMass.__members__[c.dashpot_mass],
        ),
        walls=_core.WallParams(
            model=_core.WallModel.__members__[w.model],
            e_w=w.e_w,
            frame=_core.WallFrame.__members__[w.frame],
            trigger=_core.WallTrigger.__members__[w.trigger],
            k_n=scene.wall_k_n,
            gamma_s=scene.wall_gamma_s,
            mu=scene.wall_mu,
        ),
        drive=_core.Drive(
            g=scene.gravity.g,
            amplitude=scene.drive.amplitude,
            omega=scene.drive.omega,
            enabled=scene.drive.enabled,
            waveform=_core.Waveform.__members__[
                "triangular" if scene.drive.waveform == "triangular" else "sine"
            ],
            tilt=scene.drive.tilt,
            gravity_tilt=scene.gravity.tilt,
        ),
        arms=_core.Arms.none()
        if arms is None
        else _core.Arms(
            left_x0=arms[0], left_x1=arms[1], right_x0=arms[2], right_x1=arms[3], y0=arms[4]
        ),
        dt=scene.dt,
        skin=scene.integrator.skin,
        max_overlap=scene.integrator.max_overlap,
        dashpot=_core.DashpotVelocity.__members__[scene.integrator.dashpot_velocity],
        precision=_core.Precision.__members__[scene.integrator.precision],
        specialise=bool(specialise),
        seed=int(seed),
        rotation=bool(scene.grains.rotation),
        air=_air_params(scene),
    )


def _air_params(scene: Scene) -> _core.AirParams:
    """[air] as the engine takes it: the dimensionless numbers (utube.air)."""
    a = scene.air
    if not a.enabled:
        return _core.AirParams.none()
    from .air import numbers

    n = numbers(scene)
    return _core.AirParams(
        model=_core.AirModel.__members__[a.model],
        coupling=_core.AirCoupling.__members__[a.coupling],
        pressure_number=n.pressure_number,
        diffusion_number=n.diffusion_number,
        cell_size=a.cell_size,
        every=a.gas_every,
    )


def _check_simd(simd) -> str:
    """The vector path to run: ``simd``, else $UTUBE_SIMD, else the best; an error that
    names the choices for one this build or CPU lacks."""
    if simd is not None and not isinstance(simd, str):
        raise TypeError(f"simd must be a string or None, got {simd!r}")
    if simd is None or simd == "":
        return _core.simd_default()
    if simd not in _core.simd_available():
        raise ValueError(
            f"simd = {simd!r} is not available: this build and CPU run "
            f"{', '.join(_core.simd_available())} (compiled: {', '.join(_core.simd_compiled())})"
        )
    return simd


@dataclass(frozen=True)
class ContactForces:
    """The contacts of a state with their forces (``Simulation.contact_forces``), as
    arrays. Forces in m0 g, lengths in d.

    Grain pairs (M of them, i < j, sorted by i then j): ``i``, ``j`` (M,) grain ids;
    ``normal`` and ``tangential`` (M, 2): the normal and tangential parts of the force on
    i from j (eq. 1; the force on j is minus their sum); ``branch`` (M, 2): r_j - r_i,
    from i's centre to j's.

    Soft walls (K contacts, sorted by grain then wall; none with hard walls):
    ``wall_grain``, ``wall`` (K,): the grain and the wall's id (the container's wall
    segments, then its corners); ``wall_normal``, ``wall_tangential`` (K, 2): the force
    on the grain from the wall; ``wall_branch`` (K, 2): from the grain's centre to the
    contact point, the point of the wall nearest to the centre."""

    i: np.ndarray
    j: np.ndarray
    normal: np.ndarray
    tangential: np.ndarray
    branch: np.ndarray
    wall_grain: np.ndarray
    wall: np.ndarray
    wall_normal: np.ndarray
    wall_tangential: np.ndarray
    wall_branch: np.ndarray

    @property
    def force(self) -> np.ndarray:
        """(M, 2) total force on i from j."""
        return self.normal + self.tangential

    @property
    def wall_force(self) -> np.ndarray:
        """(K, 2) total force on each wall contact's grain."""
        return self.wall_normal + self.wall_tangential


class Simulation:
    """One simulation of a scene.

    ``Simulation(scene, seed=0)`` fills the container (docs/model.md); ``positions=`` and
    ``velocities=`` ((N, 2) arrays) place the grains instead, with ``diameters=``
    (default: all ``grains.diameter``). The seed drives the fill's jitter and the
    wall-collision random stream; the same scene and seed give the same bits.

    ``positions`` and ``velocities`` are (N, 2) float64 views of memory the engine
    owns (no copy; row i is grain i for the whole run, whatever ``sort`` does inside).
    Writing into them is allowed: the next step notices the change and recomputes
    forces and neighbours.

    ``threads``: OpenMP threads of the time loop (default 1). Any number gives the
    same bits; it pays for large N (docs/performance.md).

    ``simd``: the engine's vector path, one of ``utube.build_info()["simd_available"]``
    ("avx512", "avx2", "scalar"); default ``$UTUBE_SIMD`` if set, else the best this CPU
    runs. Each path gives the same bits on every run; paths differ in the last bits
    (docs/performance.md). ``partner_loads``: how the vector paths' pair kernel loads
    partners, "gather" or "records" (per-grain records and in-register transposes, for
    CPUs with slow gathers); default ``$UTUBE_LOADS``, else "auto" (records on avx2, and
    on avx512 for the CPUs known for slow gathers and for Zen 5). Both give the same bits.

    ``sort``: "cells" (default, or ``$UTUBE_SORT``) stores the grains in cell order
    inside the engine, renewed at each neighbour-list build, so that the cost per
    particle-step stays flat as the grains mix and as N grows; the views stay in grain
    order. "off" stores grain i in slot i (the engine of utube 0.2). The two differ in
    the last bits (the forces on a grain are summed in another order); each gives the
    same bits on every run (docs/performance.md).
    """

    def __init__(
        self,
        scene: Scene,
        seed: int = 0,
        positions=None,
        velocities=None,
        diameters=None,
        threads: int = 1,
        simd: str | None = None,
        partner_loads: str | None = None,
        sort: str | None = None,
    ):
        if not isinstance(scene, Scene):
            raise TypeError("scene must be a utube.Scene")
        simd = _check_simd(simd)
        if partner_loads not in (None, "", "auto", "gather", "records"):
            raise ValueError(
                f"partner_loads = {partner_loads!r} is invalid: must be 'auto', 'gather' or "
                "'records' (or None: $UTUBE_LOADS, else 'auto')"
            )
        if sort not in (None, "", "cells", "off"):
            raise ValueError(
                f"sort = {sort!r} is invalid: must be 'cells' or 'off' "
                "(or None: $UTUBE_SORT, else 'cells')"
            )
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
            diam = (
                np.full(len(pos), scene.grains.diameter)
                if diameters is None
                else np.array(diameters, dtype=np.float64)
            )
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
        self._engine = _core.Engine(
            self._container,
            engine_config(scene, self.seed),
            pos,
            vel,
            0.5 * diam,
            mass,
            threads=_check_threads(threads),
            simd=simd,
            partner_loads=partner_loads or "",
            sort=sort or "",
        )
        self._air = None

    def _check_placement(self, pos) -> None:
        inside = self._container.inside(pos)
        if not np.all(inside):
            i = int(np.flatnonzero(~inside)[0])
            raise ValueError(f"positions[{i}] = {pos[i].tolist()} lies outside the container")

    # ---- state ---------------------------------------------------------------------
    @property
    def positions(self) -> np.ndarray:
        """(N, 2) float64 view of the positions (d), container coordinates; writable."""
        return self._engine.positions

    @property
    def velocities(self) -> np.ndarray:
        """(N, 2) float64 view of the velocities (d/t0, in the tube's frame); writable."""
        return self._engine.velocities

    @property
    def angular_velocities(self) -> np.ndarray | None:
        """(N,) float64 view of the spins (1/t0, counter-clockwise positive) with
        ``grains.rotation``; writable like the velocities. None without rotation."""
        return self._engine.angular_velocities

    @property
    def torques(self) -> np.ndarray | None:
        """(N,) contact torques of the last step (m0 g d; read-only), or None."""
        return self._engine.torques

    @property
    def forces(self) -> np.ndarray:
        """Forces of the last step (read-only view): the contacts', plus the gas's with
        two-way air (``air.forces`` alone)."""
        return self._engine.forces

    @property
    def air(self):
        """The gas (a ``utube.air.AirField``: its grid, pressure, porosity and forces)
        with ``air.model = "darcy"``; None without air."""
        if not self._engine.air:
            return None
        if self._air is None:
            from .air import AirField

            self._air = AirField(self._engine, self.scene)
        return self._air

    @property
    def diameters(self) -> np.ndarray:
        """(N,) grain diameters (d)."""
        return 2.0 * self._engine.radius

    @property
    def masses(self) -> np.ndarray:
        """(N,) grain masses (m0): rho pi d_i^2 / 4."""
        return self._engine.mass

    @property
    def n_grains(self) -> int:
        """N, the number of grains."""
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
        """The time step (t0)."""
        return self.scene.dt

    @property
    def threads(self) -> int:
        """OpenMP threads of the time loop; settable (the bits do not change)."""
        return self._engine.threads

    @threads.setter
    def threads(self, value: int) -> None:
        self._engine.threads = _check_threads(value)

    @property
    def simd(self) -> str:
        """The vector path the engine runs ("avx512", "avx2" or "scalar")."""
        return self._engine.simd

    @property
    def partner_loads(self) -> str:
        """How the pair kernel loads partners: "gather" or "records"."""
        return self._engine.partner_loads

    @property
    def sort(self) -> str:
        """How the engine stores its grains: "cells" (in cell order) or "off"."""
        return self._engine.sort

    @property
    def container(self):
        """The engine's container (outline, walls, corners; ``.arrays()``)."""
        return self._container

    @property
    def drive_enabled(self) -> bool:
        """Whether the tube is shaken (settling switches it off for its duration)."""
        return self._engine.drive_enabled

    @drive_enabled.setter
    def drive_enabled(self, on: bool) -> None:
        self._engine.drive_enabled = bool(on)

    def set_time_origin(self) -> None:
        """Make now t = 0 (the start of shaking; ``settle()`` ends with it)."""
        self._engine.set_time_origin_here()

    @property
    def engine_config(self):
        """The configuration the engine runs with (``utube._core.Config``, read-only):
        every engine field as the Scene set it."""
        return self._engine.config

    def diagnostics(self) -> Diagnostics:
        """The engine's counters now (a ``Diagnostics``)."""
        e = self._engine
        return Diagnostics(
            wall_collisions=e.wall_collisions,
            wall_put_backs=e.wall_put_backs,
            neighbour_builds=e.neighbour_builds,
            neighbour_pairs=e.neighbour_pairs,
            neighbour_slots=e.neighbour_slots,
            memory_bytes=e.memory_bytes(),
            monodisperse=e.monodisperse,
            friction=e.friction,
            soft_walls=e.soft_walls,
        )

    def wall_candidates(self) -> np.ndarray:
        """(K, 2) (grain, wall id) pairs the walls are checked for until the next
        neighbour-list build (wall ids: segments, then corners)."""
        return self._engine.wall_candidates()

    # ---- the state as plain arrays ---------------------------------------------------
    def get_state(self) -> SimState:
        """A copy of the full dynamical state. Forces and the neighbour list are
        brought up to date first (a state new or written to through the views gets
        them as the next step would), so ``set_state`` continues bit-identically."""
        e = self._engine
        e.prepare()
        rot = e.rotation
        return SimState(
            positions=np.array(e.positions),
            velocities=np.array(e.velocities),
            forces=np.array(e.forces),
            reference_positions=np.array(e.reference_positions),
            step=e.step_count,
            step_origin=e.step_origin,
            drive_enabled=e.drive_enabled,
            angular_velocities=np.array(e.angular_velocities) if rot else None,
            torques=np.array(e.torques) if rot else None,
            air_pressure=np.array(e.air_pressure) if e.air else None,
            air_porosity=e.air_porosity if e.air else None,
            air_force=np.array(e.air_force) if e.air else None,
            air_step=e.air_step if e.air else None,
        )

    def set_state(self, state: SimState) -> None:
        """Put a state from ``get_state`` back (of this scene's N grains)."""
        if not isinstance(state, SimState):
            raise TypeError("set_state takes a utube.SimState (from get_state)")
        if state.n_grains != self.n_grains:
            raise ValueError(
                f"the state holds {state.n_grains} grains, this simulation {self.n_grains}"
            )
        if (state.angular_velocities is not None) != bool(self._engine.rotation):
            raise ValueError("the state's spins do not match grains.rotation of this scene")
        e = self._engine
        if (state.air_pressure is not None) != bool(e.air):
            raise ValueError("the state's gas does not match air.model of this scene")
        e.restore(
            state.positions,
            state.velocities,
            state.forces,
            state.reference_positions,
            state.step,
            state.step_origin,
            state.angular_velocities,
            state.torques,
            state.air_force,
        )
        if e.air:
            e.air_restore(state.air_pressure, state.air_porosity, state.air_step)
        e.drive_enabled = state.drive_enabled

    # ---- stepping --------------------------------------------------------------------
    def step(self, n: int = 1) -> None:
        """Advance n time steps (native loop, GIL released)."""
        if isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < 0:
            raise ValueError(f"n = {n!r} is invalid: must be a whole number of steps >= 0")
        self._engine.step(int(n))

    def settle(
        self,
        max_time: float | None = None,
        ke_per_grain: float | None = None,
        progress: bool = False,
    ) -> SettleResult:
        """Let the grains come to rest under plain gravity (drive off), then set t = 0.

        Stops when the kinetic energy per grain falls below ``ke_per_grain`` (m0 g d;
        default ``scene.settle.ke_per_grain``) after at least ``settle.min_time``, or at
        ``max_time`` (t0; default ``settle.max_time``). Hard rough walls keep the
        grains pressed against them jiggling at about abs(F) dt / m, so "at rest" is a
        floor, not zero. ``progress``: a tqdm bar of the settling time against
        ``max_time`` with the kinetic energy per grain (on a terminal).
        """
        cfg = self.scene.settle
        max_time = cfg.max_time if max_time is None else _positive("max_time", max_time, "t0")
        tol = (
            cfg.ke_per_grain
            if ke_per_grain is None
            else _positive("ke_per_grain", ke_per_grain, "m0 g d")
        )
        chunk = steps_near(cfg.check_interval, self.dt, minimum=1)
        min_steps = steps_near(cfg.min_time, self.dt)
        max_steps = steps_near(max_time, self.dt, minimum=1)
        eng = self._engine
        drive = eng.drive_enabled
        eng.drive_enabled = False
        done = 0
        ke = eng.kinetic_energy() / self.n_grains
        bar = None
        if progress:
            from tqdm.auto import tqdm

            bar = tqdm(
                total=max_steps * self.dt,
                unit="t0",
                disable=None,
                desc="settling",
                dynamic_ncols=True,
                bar_format="{desc}: {n:.1f}/{total:.0f} t0 at most [{elapsed}{postfix}]",
            )
        try:
            while done < max_steps:
                k = min(chunk, max_steps - done)
                eng.step(k)
                done += k
                ke = eng.kinetic_energy() / self.n_grains
                if bar is not None:
                    bar.set_postfix_str(f"KE/N = {ke:.2g} (at rest below {tol:.2g})", refresh=False)
                    bar.update(done * self.dt - bar.n)
                if done >= min_steps and ke < tol:
                    break
        finally:
            eng.drive_enabled = drive
            if bar is not None:
                bar.close()
        eng.set_time_origin_here()
        return SettleResult(time=done * self.dt, kinetic_energy_per_grain=ke, converged=ke < tol)

    def run(
        self,
        duration: float,
        sample_interval: float = 1.0,
        progress: bool = True,
        out=None,
        *,
        writers=(),
        snapshot_interval=None,
        checkpoint_every: float | None = None,
    ) -> TimeSeries:
        """Shake for ``duration`` (t0), sampling every ``sample_interval`` (t0).

        Returns the TimeSeries of the samples at t_start, t_start + sample_interval,
        ..., t_start + duration. ``progress`` shows a tqdm bar on a terminal.
        ``writers``: more ``utube.writers.Writer`` objects to hand the run to.
        ``out``: an HDF5 run file to write the run to as it goes, with snapshots every
        ``snapshot_interval`` t0 (default the scene's ``output.snapshot_interval``) and
        checkpoints (every ``checkpoint_every`` t0, else every two minutes of wall
        time), see docs/output.md. Every interval must be a whole number of steps;
        errors name the argument before any work starts.
        """
        writers = list(writers)
        for w in writers:
            if not isinstance(w, Writer):
                raise TypeError(
                    f"writers must be utube.writers.Writer objects, got {type(w).__name__}"
                )
        if out is not None and snapshot_interval is None:
            snapshot_interval = self.scene.output.snapshot_interval
        grid = plan(
            self.dt, self.step_count, duration, sample_interval, snapshot_interval, checkpoint_every
        )
        if out is not None:
            writers.append(_io("output")(out, self))
        info = RunInfo(
            grid=grid,
            t_start=self.t,
            duration=float(duration),
            sample_interval=float(sample_interval),
            snapshot_interval=None if snapshot_interval is None else float(snapshot_interval),
        )
        series = SeriesWriter()
        self.run_grid(grid, info, [series, ProgressWriter(progress)] + writers)
        return series.series

    def run_grid(self, grid: Grid, info: RunInfo, writers) -> None:
        """The time loop itself, for a run whose plan is made (``run`` makes it;
        ``utube.io.resume`` continues a run file's). Steps the engine in chunks of a
        fraction of a second and calls the writers (``utube.writers``) at the plan's
        moments. A SimulationError (a blow-up) ends the writers with "failed" and is
        raised; a WriteError of a writer stops the run, ends the writers with
        "write-failed" and is raised; SIGINT/SIGTERM, when a writer handles them, stop
        it at the end of the chunk with a checkpoint and raise RunInterrupted."""
        ws = list(writers)
        eng = self._engine
        step = self.step_count
        if not grid.start <= step <= grid.end:
            raise ValueError(
                f"the run's plan spans steps {grid.start}..{grid.end}, the "
                f"simulation is at step {step}"
            )
        snap_ws = [w for w in ws if w.snapshots]
        walls = [w.checkpoint_wall for w in ws if w.checkpoint_wall is not None]
        ckpt_wall = min(walls) if walls else None
        status, error = "interrupted", None
        with StopOnSignal(any(w.handles_signals for w in ws)) as stop:
            try:
                for w in ws:
                    w.begin(self, info)
                if not info.resumed:
                    self._emit_sample(ws)
                    for w in snap_ws:
                        w.snapshot(self)
                    for w in ws:  # a start to resume from
                        w.checkpoint(self)
                next_sample = grid.next_sample(step)
                next_snap = grid.next_snapshot(step) if snap_ws else grid.end
                next_ckpt = grid.next_checkpoint(step)
                last_ckpt = time.monotonic()
                chunker = Chunker()
                while step < grid.end and stop.signum is None:
                    target = min(
                        next_sample,
                        next_snap,
                        grid.end,
                        grid.end if next_ckpt is None else next_ckpt,
                    )
                    k = chunker.next(target - step)
                    wall = time.perf_counter()
                    eng.step(k)
                    chunker.record(k, time.perf_counter() - wall)
                    step = eng.step_count
                    if step == next_sample:
                        self._emit_sample(ws)
                        next_sample = grid.next_sample(step)
                    if snap_ws and step == next_snap:
                        if step < grid.end:
                            for w in snap_ws:
                                w.snapshot(self)
                        next_snap = grid.next_snapshot(step)
                    if step < grid.end:
                        due = next_ckpt == step or (
                            next_ckpt is None
                            and ckpt_wall is not None
                            and time.monotonic() - last_ckpt >= ckpt_wall
                        )
                        if next_ckpt == step:
                            next_ckpt = grid.next_checkpoint(step)
                        if due:
                            for w in ws:
                                w.checkpoint(self)
                            last_ckpt = time.monotonic()
                    for w in ws:
                        w.tick(self)
                status = "complete" if step == grid.end else "interrupted"
            except SimulationError as exc:
                status, error = "failed", exc
                raise
            except WriteError as exc:
                status, error = "write-failed", exc
                raise
            except BaseException as exc:  # a second Ctrl-C, or a writer's own error
                status, error = "interrupted", exc
                raise
            finally:
                _end_all(self, ws, status, error)
        if stop.signum is not None:
            # Also when the signal came during the last chunk: the caller asked to stop.
            path = next((w.path for w in ws if getattr(w, "path", None)), "")
            ckpt = next((w.checkpoint_path for w in ws if getattr(w, "checkpoint_path", None)), "")
            raise RunInterrupted(path, self.t, self.step_count, stop.signum, ckpt)

    def _emit_sample(self, writers) -> None:
        row = self._sample_row()
        for w in writers:
            w.sample(self, row)

    def _sample_row(self) -> Sample:
        dy, nl, nr = self._engine.height_difference()
        return Sample(
            self.step_count,
            self.t,
            dy,
            nl,
            nr,
            self._engine.kinetic_energy(),
            self.surface_height_difference(),
        )

    # ---- checkpoints ------------------------------------------------------------------
    def save_checkpoint(self, path) -> None:
        """Write the full dynamical state to ``path`` (HDF5, written to a temporary
        file and renamed, so ``path`` always holds a whole checkpoint;
        ``utube.io.checkpoint``). ``Simulation.load_checkpoint(path)`` continues
        bit-identically."""
        _io("save_checkpoint")(self, path)

    @classmethod
    def load_checkpoint(cls, path) -> Simulation:
        """The Simulation saved by ``save_checkpoint(path)`` (or the checkpoint that
        ``utube run`` keeps beside its output, ``run.h5.ckpt``; the run file's path
        works too)."""
        return _io("load_checkpoint")(cls, path)

    def _sample(self) -> tuple:
        return tuple(self._sample_row())[1:]

    # ---- observables ------------------------------------------------------------------
    def height_difference(self) -> float:
        """Delta y now: y_cm(left arm) - y_cm(right arm) (docs/model.md); NaN for a box."""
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
        """(N_left, N_right): grains whose centres lie in each arm now."""
        _, nl, nr = self._engine.height_difference()
        return nl, nr

    def kinetic_energy(self) -> float:
        """Kinetic energy (m0 g d, tube frame; rotation included with grains.rotation)."""
        return self._engine.kinetic_energy()

    def potential_energy(self) -> float:
        """Gravitational energy m g y summed (m0 g d; zero at y = 0, plain gravity);
        with ``gravity.tilt`` = beta, m g (y cos beta - x sin beta), zero at the origin."""
        return self._engine.potential_energy()

    def contact_energy(self) -> float:
        """Elastic energy of the contacts, k_n/2 overlap^2 summed (m0 g d; soft walls too)."""
        return self._engine.contact_energy()

    def total_energy(self) -> float:
        """Kinetic + gravitational + elastic contact energy (tube frame, plain gravity)."""
        return self.kinetic_energy() + self.potential_energy() + self.contact_energy()

    def max_overlap(self) -> float:
        """Largest overlap now, as a fraction of the pair's contact distance."""
        return self._engine.max_overlap()

    def max_wall_overlap(self) -> float:
        """Largest soft-wall overlap now, as a fraction of the grain's radius (0 with
        hard walls, which put grains back)."""
        return self._engine.max_wall_overlap()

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

    def contact_forces(self) -> ContactForces:
        """The contacts now with their forces (``ContactForces``): eq. 1 evaluated by the
        engine's own contact-law function (``cpp/contact.hpp``) at the current state, on
        demand (a run that never asks pays nothing). Grain pairs i < j: the force on i
        from j, split into its normal and tangential parts, and the branch vector
        r_j - r_i; soft walls: the grain, the wall's id, the force on the grain and the
        branch from its centre to the contact point. Hard walls act by impulses and have
        no contacts here. The dashpot sees the current velocities (the time loop's last
        force pass saw those of the half step or the prediction: an O(dt) difference in
        the dashpot terms); always double precision. It calls ``step(0)`` first, which
        takes up a state written through the views (or a new one) as the next step would,
        and otherwise does nothing: the run's bits are unchanged."""
        self._engine.step(0)
        return ContactForces(**self._engine.contact_forces())

    def fill_heights(self) -> tuple[float, float]:
        """Surface height of the grains in each arm (U-tube or partitioned box): the mean
        over unit-wide bins across the arm of the highest disc top in the bin (all grains,
        including any in flight; ``surface_heights`` keeps the bed's only)."""
        arms = arm_ranges(self.scene)
        if arms is None:
            raise ValueError("fill_heights() needs a U-tube or a partitioned box")
        pos, rad = self.positions, 0.5 * self.diameters
        out = []
        for x0, x1 in ((arms[0], arms[1]), (arms[2], arms[3])):
            width = x1 - x0
            sel = (pos[:, 0] >= x0) & (pos[:, 0] <= x1) & (pos[:, 1] >= arms[4])
            if not np.any(sel):
                out.append(float("nan"))
                continue
            nbins = max(1, int(width))
            b = np.clip(((pos[sel, 0] - x0) / width * nbins).astype(int), 0, nbins - 1)
            top = pos[sel, 1] + rad[sel]
            tops = np.full(nbins, -np.inf)
            np.maximum.at(tops, b, top)
            out.append(float(np.mean(tops[np.isfinite(tops)])))
        return out[0], out[1]

    def __repr__(self) -> str:
        return (
            f"<utube.Simulation N={self.n_grains} t={self.t:.6g} "
            f"container={self.scene.container.kind} seed={self.seed}>"
        )


def _check_threads(threads) -> int:
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 1:
        raise ValueError(f"threads = {threads!r} is invalid: must be a whole number >= 1")
    if threads > 1 and not _core.openmp:
        raise ValueError(
            f"threads = {threads} is invalid: this build of utube has no OpenMP, "
            "so threads must be 1"
        )
    return int(threads)


def _rows_to_series(rows) -> TimeSeries:
    """TimeSeries of (t, dy, n_left, n_right, kinetic_energy, dy_surface) rows."""
    return rows_to_series([(0,) + tuple(r) for r in rows])


def _positive(name: str, value, unit: str) -> float:
    if (
        isinstance(value, bool)
        or not isinstance(value, numbers.Real)
        or not math.isfinite(value)
        or not value > 0
    ):
        raise ValueError(f"{name} = {value!r} is invalid: must be a finite number > 0 ({unit})")
    return float(value)


def _end_all(sim, writers, status: str, error) -> None:
    """End every writer; the first writer's own error while ending is raised after all
    have been ended (unless an error is already on its way)."""
    first = None
    for w in writers:
        try:
            w.end(sim, status, error)
        except Exception as exc:  # noqa: BLE001 - keep ending the others
            first = first or exc
    if first is not None and error is None:
        raise first
