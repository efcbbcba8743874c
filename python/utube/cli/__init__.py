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
        print(f"utube {args.command}: error: {_said(exc)}", file=sys.stderr)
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


_OS_ERRORS = (
    (FileNotFoundError, "no such file or folder"),
    (IsADirectoryError, "is a folder, not a file"),
    (NotADirectoryError, "not a folder"),
    (PermissionError, "permission denied"),
)


def _said(exc: Exception) -> str:
    """An error in words: an operating system's error on a file as "PATH: what" (not
    Python's "[Errno 2] No such file or directory: 'PATH'"), any other as its message."""
    if isinstance(exc, OSError) and exc.filename is not None:
        what = next((w for t, w in _OS_ERRORS if isinstance(exc, t)), exc.strerror)
        return f"{exc.filename}: {what or exc}"
    return str(exc)
