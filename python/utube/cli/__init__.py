"""The `utube` command line. Each subcommand lives in its own module and registers
itself through `add_parser(subparsers)`; errors a user can fix are one line on
stderr and a non-zero exit, never a traceback."""

from __future__ import annotations

import argparse
import os
import sys

from ..errors import RunFileError
from ..scene import SceneError
from ..simulation import SimulationError

_SUBCOMMANDS = ("demo", "run", "figure", "sweep", "campaign", "scenes", "export")


class CLIError(Exception):
    """A user-facing error: printed as one line, exit status 2."""


def build_parser() -> argparse.ArgumentParser:
    from .. import __version__

    p = argparse.ArgumentParser(
        prog="utube",
        description="Grains in a vertically vibrated 2D U-tube (soft-disc DEM, C++ engine): "
        "run scenes, regenerate the paper's figures, sweep readings and "
        "parameters. Units: grain diameter d, gravity g, mass m0; times in "
        "t0 = sqrt(d/g). `utube COMMAND --help` for each command; the docs are "
        "in docs/ of the source tree.",
    )
    p.add_argument("--version", action="version", version=f"utube {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    import importlib

    for name in _SUBCOMMANDS:
        importlib.import_module(f"utube.cli.{name}").add_parser(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (
        CLIError,
        SceneError,
        RunFileError,
        FileNotFoundError,
        PermissionError,
        IsADirectoryError,
    ) as exc:
        print(f"utube {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except SimulationError as exc:
        print(f"utube {args.command}: simulation failed: {exc}", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        print(f"utube {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `utube scenes | head`: the reader has what it wanted
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - no flush error at exit
        return 0
