"""`utube scenes`: the preset catalogue (utube.scenes.names / get / describe)."""

from __future__ import annotations


def add_parser(sub) -> None:
    p = sub.add_parser(
        "scenes",
        help="list the preset scenes, or print one as TOML",
        description="List every preset scene with a line on what it is; with "
        "a NAME, print that scene as TOML (to start a scene file "
        "from: utube scenes fig2a > my.toml).",
    )
    p.add_argument(
        "name",
        nargs="?",
        default=None,
        help="a preset (or a scene .toml file) to print as TOML, with what follows from it "
        "(the time step, t_col, the dimensionless numbers of its [air] scales) as comments",
    )
    p.add_argument(
        "--write",
        metavar="DIR",
        default=None,
        help="write every preset as DIR/NAME.toml (the repository keeps them in scenes/)",
    )
    p.add_argument(
        "--pictures",
        metavar="DIR",
        default=None,
        help="with --write: also a picture of each initial fill, DIR/NAME.png",
    )
    p.set_defaults(func=run)


def run(args) -> int:
    from .. import air, scenes
    from . import CLIError

    if args.write is not None:
        for path in scenes.write_catalogue(args.write, args.pictures):
            print(f"wrote {path}")
        return 0
    if args.pictures is not None:
        raise CLIError("--pictures goes with --write DIR")
    if args.name is not None:
        if args.name.endswith(".toml"):
            import os

            from ..scene import Scene

            if not os.path.exists(args.name):
                raise CLIError(
                    f"scene file {args.name} does not exist (the presets: `utube scenes`)"
                )
            if os.path.isdir(args.name):
                raise CLIError(f"scene file {args.name} is a folder, not a TOML file")
            scene = Scene.from_toml(args.name)
        else:
            try:
                scene = scenes.get(args.name)
            except ValueError as exc:
                raise CLIError(str(exc)) from None
        print(scene.to_toml(), end="")
        for line in derived(scene):
            print(f"# {line}")
        # What [air]'s scales make of the model, used or not (docs/model.md).
        print(f"# {air.describe(scene)}")
        return 0
    width = max(len(n) for n in scenes.names())
    for name in scenes.names():
        print(f"{name:<{width}}  {scenes.describe(name)}")
    return 0


def derived(scene) -> list[str]:
    """What follows from a scene, in words: the time step it runs (and for
    ``integrator.dt_over_tcol`` the whole fraction of t0 it is snapped to), the true
    collision time and restitution of two nominal grains."""
    from ..physics import OverdampedError, restitution

    i, c = scene.integrator, scene.contact
    try:
        t_col = scene.t_col
    except OverdampedError:
        return [f"dt = {scene.dt:.6g} t0 (overdamped contact law: no t_col)"]
    line = f"dt = {scene.dt:.6g} t0 = t_col/{t_col / scene.dt:.4g}"
    if i.dt is None:
        line += (
            f" (1/{round(1 / scene.dt)} t0: integrator.dt_over_tcol = {i.dt_over_tcol:g} "
            "snapped down to a whole fraction of t0)"
        )
    e_n = restitution(c.k_n, c.dashpot_factor * c.gamma_n, scene.reduced_mass)
    return [line, f"t_col = {t_col:.6g} t0, normal restitution e_n = {e_n:.4g}"]
