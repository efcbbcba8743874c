"""Run files and checkpoints in HDF5 (the layout is documented in docs/output.md).

The file layer of the package, split by job:

* ``utube.io.files``: format names, provenance, opening and atomic writes (shared);
* ``utube.io.checkpoint``: a Simulation's state in a small file, written atomically;
* ``utube.io.runfile``: the run file, a writer of ``Simulation.run``;
* ``utube.io.readers``: reading run files back (only rows written whole);
* ``utube.io.runs``: runs into files, and resuming them from any moment;
* ``utube.io.gsd``: a run's snapshots as a GSD trajectory (OVITO, freud).

Layer: it imports the engine facade (``utube.simulation``, ``utube.scene``, ...) and
nothing above it (docs/architecture.md); the facade never imports it: importing it
registers the run-file writer that ``Simulation.run(out=path)`` uses and the
checkpoint format of ``Simulation.save_checkpoint`` (``simulation.register_io``).
"""

from __future__ import annotations

from .. import simulation as _simulation
from ..buildinfo import git_revision
from ..errors import RunFileError, WriteError
from ..signals import RunInterrupted
from ..timing import Grid
from .checkpoint import (
    CHECKPOINT_SUFFIX,
    checkpoint_path,
    load_simulation,
    save_simulation,
)
from .files import CHECKPOINT_FORMAT, FORMAT_VERSION, RUN_FORMAT
from .readers import (
    read_air_pressure,
    read_error,
    read_scene,
    read_series,
    read_snapshots,
    read_status,
)
from .runfile import CHECKPOINT_WALL, FLUSH_INTERVAL, RunFile
from .runs import new_run, plan, resume, run_to_file, scene_difference, whole_steps


def to_gsd(run_path, out_path, overwrite: bool = False) -> str:
    """The snapshots of a run file as a GSD trajectory (``utube.io.gsd``; needs gsd)."""
    from .gsd import to_gsd as _to_gsd

    return _to_gsd(run_path, out_path, overwrite)


__all__ = [
    "RUN_FORMAT",
    "CHECKPOINT_FORMAT",
    "FORMAT_VERSION",
    "CHECKPOINT_SUFFIX",
    "RunFileError",
    "WriteError",
    "RunInterrupted",
    "RunFile",
    "Grid",
    "run_to_file",
    "new_run",
    "resume",
    "save_checkpoint",
    "load_checkpoint",
    "checkpoint_path",
    "read_series",
    "read_scene",
    "read_snapshots",
    "read_air_pressure",
    "read_status",
    "read_error",
    "git_revision",
    "plan",
    "whole_steps",
    "scene_difference",
    "FLUSH_INTERVAL",
    "CHECKPOINT_WALL",
    "to_gsd",
]


def save_checkpoint(sim, path) -> None:
    """``sim.save_checkpoint(path)``."""
    sim.save_checkpoint(path)


def load_checkpoint(path):
    """``Simulation.load_checkpoint(path)`` (a run file's path loads its checkpoint)."""
    return _simulation.Simulation.load_checkpoint(path)


def _output(out, sim):
    return out if isinstance(out, RunFile) else RunFile.create(out)


_simulation.register_io(
    output=_output, save_checkpoint=save_simulation, load_checkpoint=load_simulation
)
