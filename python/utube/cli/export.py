"""`utube export RUN.h5 -o RUN.gsd`: a run's snapshots as a GSD trajectory (utube.io.gsd)."""

from __future__ import annotations


def add_parser(sub) -> None:
    p = sub.add_parser(
        "export",
        help="write a run file's snapshots as a GSD trajectory",
        description="Write the snapshots of a run file as a GSD trajectory "
        "(HOOMD-blue's format: OVITO, freud and others read it): "
        "positions, velocities, diameters, the box and each "
        "grain's type (left_arm, right_arm, channel), one frame "
        'per snapshot. Needs gsd (pip install "utube[viz]").',
    )
    p.add_argument("run", metavar="RUN.h5", help="the run file")
    p.add_argument("-o", "--output", metavar="RUN.gsd", required=True, help="the GSD file to write")
    p.add_argument("--overwrite", action="store_true", help="replace an existing GSD file")
    p.set_defaults(func=run)


def run(args) -> int:
    import os

    from .. import io
    from . import CLIError

    if not os.path.exists(args.run):
        raise CLIError(f"run file {args.run} does not exist")
    try:
        path = io.to_gsd(args.run, args.output, overwrite=args.overwrite)
    except RuntimeError as exc:
        raise CLIError(str(exc)) from None
    t, _, _ = io.read_snapshots(args.run)
    print(f"wrote {path}: {len(t)} frame(s), t = {t[0]:g} .. {t[-1]:g} t0")
    return 0
