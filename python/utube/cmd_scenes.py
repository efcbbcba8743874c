"""`utube scenes`: the preset catalogue (utube.scenes.names / get / describe)."""

from __future__ import annotations


def add_parser(sub) -> None:
    p = sub.add_parser(
        "scenes",
        help="list the preset scenes, or print one as TOML",
        description="List every preset scene with a line on what it is; with "
        "a NAME, print that scene as TOML (to start a scene file "
        "from: utube scenes fig2a > my.toml), ending with a comment line of the "
        "dimensionless numbers its [air] scales give (docs/model.md).",
    )
    p.add_argument("name", nargs="?", default=None, help="a preset to print as TOML")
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
    from . import air, scenes
    from .cli import CLIError

    if args.write is not None:
        for path in scenes.write_catalogue(args.write, args.pictures):
            print(f"wrote {path}")
        return 0
    if args.pictures is not None:
        raise CLIError("--pictures goes with --write DIR")
    if args.name is not None:
        try:
            scene = scenes.get(args.name)
        except ValueError as exc:
            raise CLIError(str(exc)) from None
        print(scene.to_toml(), end="")
        # What [air]'s scales make of the model, used or not (docs/model.md).
        print(f"# {air.describe(scene)}")
        return 0
    width = max(len(n) for n in scenes.names())
    for name in scenes.names():
        print(f"{name:<{width}}  {scenes.describe(name)}")
    return 0
