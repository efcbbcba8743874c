"""`utube run`: one simulation from a scene file to an HDF5 run file (docs/output.md).

    utube run SCENE.toml -o run.h5 [--duration T] [--seed S] [--checkpoint-every T]
    utube run --resume run.h5 [--duration T]

A new run fills the container, settles it, then shakes for the duration (default
``output.duration`` of the scene), writing the Delta y series, snapshots and a
checkpoint (``run.h5.ckpt``) as it goes. ``--resume`` continues a run that was
killed or interrupted from its checkpoint; with a longer ``--duration`` it extends a
finished one.
"""

from __future__ import annotations

import os
import time
import warnings

from . import CLIError


def add_parser(sub) -> None:
    p = sub.add_parser(
        "run", help="run a scene and write it to an HDF5 file", description=__doc__.split("\n\n")[0]
    )
    p.add_argument(
        "scene",
        nargs="?",
        metavar="SCENE.toml",
        help="the scene (with --resume: optional, checked against the run's)",
    )
    p.add_argument(
        "-o",
        "--output",
        metavar="RUN.h5",
        help="the run file to write (its checkpoint goes beside it, RUN.h5.ckpt)",
    )
    p.add_argument(
        "--duration",
        type=float,
        metavar="T",
        help="shaking time in t0 (default: output.duration of the scene; with --resume: the run's)",
    )
    p.add_argument(
        "--seed",
        type=int,
        metavar="S",
        help="random seed of the fill's jitter and the rough walls' angles (default 0)",
    )
    p.add_argument(
        "--checkpoint-every",
        type=float,
        metavar="T",
        help="checkpoint every T t0 of simulated time (default: every 2 minutes of wall time)",
    )
    p.add_argument("--resume", metavar="RUN.h5", help="continue this run from its checkpoint")
    p.add_argument("--overwrite", action="store_true", help="replace an existing output file")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args) -> int:
    from .. import io

    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", RuntimeWarning)
            try:
                return _resume(args, caught) if args.resume else _new(args)
            finally:
                _print_warnings(caught)
    except io.RunInterrupted as exc:
        print(
            f"utube run: interrupted at t = {exc.t:.6g} t0 (step {exc.step}); "
            f"checkpoint written; continue with: utube run --resume {exc.path}",
            flush=True,
        )
        # As a shell reports a process ended by a signal.
        return 128 + exc.signum
    except io.RunFileError as exc:
        raise CLIError(str(exc)) from None


def _print_warnings(caught) -> None:
    import sys

    for w in caught:
        print(f"utube run: warning: {w.message}", file=sys.stderr)
    caught.clear()


def _load_scene(path: str):
    from ..scene import Scene, SceneError

    if not os.path.exists(path):
        raise CLIError(f"scene file {path} does not exist")
    if os.path.isdir(path):
        raise CLIError(f"scene file {path} is a directory")
    try:
        return Scene.from_toml(path)
    except UnicodeDecodeError:
        raise CLIError(f"{path}: not a TOML file (not UTF-8 text)") from None
    except SceneError as exc:
        raise SceneError(f"{path}: {exc}") from None


def _check_numbers(args) -> None:
    import math

    if args.duration is not None and not (math.isfinite(args.duration) and args.duration >= 0):
        raise CLIError(f"--duration {args.duration:g} is invalid: must be a number of t0 >= 0")
    if args.checkpoint_every is not None and not (
        math.isfinite(args.checkpoint_every) and args.checkpoint_every > 0
    ):
        raise CLIError(f"--checkpoint-every {args.checkpoint_every:g} is invalid: must be > 0 t0")
    if args.seed is not None and not 0 <= args.seed < 2**64:
        raise CLIError(f"--seed {args.seed} is invalid: must be an integer in [0, 2^64)")


def _new(args) -> int:
    from .. import io
    from ..simulation import Simulation

    if args.scene is None:
        raise CLIError("give a scene file (utube run SCENE.toml -o RUN.h5), or --resume RUN.h5")
    if args.output is None:
        raise CLIError("give the output file: -o RUN.h5")
    _check_numbers(args)
    scene = _load_scene(args.scene)
    duration = scene.output.duration if args.duration is None else args.duration
    seed = 0 if args.seed is None else args.seed
    try:
        grid = io.plan(
            scene,
            0,
            duration,
            scene.output.sample_interval,
            scene.output.snapshot_interval,
            names={
                "duration": "output.duration" if args.duration is None else "--duration",
                "sample_interval": "output.sample_interval",
                "snapshot_interval": "output.snapshot_interval",
                "checkpoint_every": "--checkpoint-every",
            },
            checkpoint_every=args.checkpoint_every,
        )
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    planned = {
        "duration": duration,
        "sample_interval": scene.output.sample_interval,
        "snapshot_interval": scene.output.snapshot_interval,
        "checkpoint_every": args.checkpoint_every,
    }
    rf = io.RunFile.create(
        args.output, overwrite=args.overwrite, scene=scene, seed=seed, planned=planned
    )
    with rf:
        sim = Simulation(scene, seed=seed)
        print(
            f"utube run: {args.scene}: N = {sim.n_grains} grains, dt = {scene.dt:g} t0; "
            f"shaking {duration:g} t0 ({grid.end - grid.start} steps) -> {args.output}",
            flush=True,
        )
        wall = time.perf_counter()
        try:
            res = rf.settle(sim, progress=not args.no_progress)
        except _simulation_error() as exc:
            raise _simulation_error()(
                f"{exc} (while settling; {args.output} holds the failed state under /failure)"
            ) from None
        print(
            f"settled in {res.time:g} t0 (kinetic energy per grain "
            f"{res.kinetic_energy_per_grain:.2g}{'' if res.converged else ', not converged'})",
            flush=True,
        )
        try:
            io.run_to_file(
                sim,
                duration,
                scene.output.sample_interval,
                not args.no_progress,
                rf,
                checkpoint_every=args.checkpoint_every,
            )
        except _simulation_error() as exc:
            raise _failed(exc, args.output) from None
    _summary(sim, args.output, wall, sim.step_count)
    return 0


def _resume(args, caught) -> int:
    from .. import io
    from ..analysis import fields  # noqa: F401 - registers the coarse-grained fields' column

    path = args.resume
    if args.output is not None and os.path.abspath(args.output) != os.path.abspath(path):
        raise CLIError(
            f"-o {args.output} differs from --resume {path}: a run continues in its own file"
        )
    if args.overwrite:
        raise CLIError("--overwrite and --resume exclude each other")
    _check_numbers(args)
    scene = _load_scene(args.scene) if args.scene is not None else None
    if not os.path.exists(path):
        raise CLIError(f"run file {path} does not exist")
    said = []

    def announce(what: str, t: float, t_end: float) -> None:
        # after resume's checks: a refused resume never says "resuming"
        said.append(what)
        if what == "finished":
            print(
                f"utube run: {path} is finished (t = {t:.6g} t0, its whole duration): "
                "nothing to run; a longer --duration extends it",
                flush=True,
            )
        elif what == "restart":
            print(
                f"utube run: {path} was stopped before shaking began: settling it again "
                f"and shaking {t_end:g} t0",
                flush=True,
            )
        else:
            print(
                f"utube run: resuming {path} from its checkpoint at t = {t:.6g} t0 "
                f"(to t = {t_end:.6g} t0)",
                flush=True,
            )

    wall = time.perf_counter()
    try:
        sim, series = io.resume(
            path,
            args.duration,
            not args.no_progress,
            scene=scene,
            seed=args.seed,
            checkpoint_every=args.checkpoint_every,
            announce=announce,
        )
    except _simulation_error() as exc:
        raise _failed(exc, path) from None
    except ValueError as exc:
        if isinstance(exc, io.RunFileError):
            raise
        raise CLIError(str(exc)) from None
    if said != ["finished"]:
        _summary(sim, path, wall, None)
    return 0


def _simulation_error():
    from ..simulation import SimulationError

    return SimulationError


def _failed(exc, path: str):
    from .. import io

    series = io.read_series(path)
    held = f"up to t = {series.t[-1]:.6g} t0" if len(series) else "no samples"
    return _simulation_error()(
        f"{exc}; {path} holds the run {held} and the failed state under /failure"
    )


def _summary(sim, path: str, wall: float, steps: int | None) -> None:
    """``steps``: steps taken by this command (None: not counted, a resume)."""
    from .. import io

    wall = time.perf_counter() - wall
    series = io.read_series(path)
    dy = series.dy[-1] if len(series) else float("nan")
    speed = (
        ""
        if steps is None
        else f" ({steps * sim.n_grains / max(wall, 1e-9):.3g} particle-steps/s with settling)"
    )
    print(
        f"done: t = {sim.t:.6g} t0, Delta y = {dy:.3f} d; {wall:.1f} s wall{speed}; "
        f"{path} (checkpoint {io.checkpoint_path(path)})",
        flush=True,
    )
