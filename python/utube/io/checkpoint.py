"""Checkpoints: a Simulation's full dynamical state in a small HDF5 file.

Written to a temporary file in the same directory, fsynced and renamed over the old
one (``utube.io.files.atomic_h5``), so the path always holds a whole checkpoint: a run
killed, or a disk that fills up, while one is written leaves the previous one valid.
The file holds the scene and seed (as a run file does), the state of
``Simulation.get_state()``, the masses and diameters, and for a run file's checkpoint
the counts of the rows the run file held when it was taken.
"""

from __future__ import annotations

import os

import numpy as np

from ..scene import Scene
from ..state import SimState
from . import files
from .files import CHECKPOINT_FORMAT, FORMAT_VERSION, RUN_FORMAT, RunFileError

__all__ = [
    "write_checkpoint",
    "read_checkpoint",
    "checkpoint_path",
    "save_simulation",
    "load_simulation",
    "CHECKPOINT_SUFFIX",
]

CHECKPOINT_SUFFIX = ".ckpt"


def checkpoint_path(run_path) -> str:
    """Where the checkpoint of a run file lives: beside it, ``<run>.ckpt``."""
    return os.fspath(run_path) + CHECKPOINT_SUFFIX


def write_checkpoint(
    path, scene: Scene, seed: int, state: SimState, diameters, masses, attrs: dict | None = None
) -> None:
    """Write a checkpoint atomically; ``attrs`` go on the root (a run file's row
    counts). A failed write raises ``files.WriteError`` and leaves the old file. The
    state's time since the start of shaking (t0) is kept beside its step counters."""
    arrays = {
        "position": state.positions,
        "velocity": state.velocities,
        "force": state.forces,
        "reference_position": state.reference_positions,
        "diameter": np.asarray(diameters, dtype=np.float64),
        "mass": np.asarray(masses, dtype=np.float64),
    }
    if state.angular_velocities is not None:
        arrays["angular_velocity"] = state.angular_velocities
        arrays["torque"] = state.torques
    if state.air_pressure is not None:  # the gas: its state and the forces it holds
        arrays["air_pressure"] = state.air_pressure
        arrays["air_force"] = state.air_force
        if state.air_porosity is not None:
            arrays["air_porosity"] = state.air_porosity

    def write(f):
        f.attrs["utube_format"] = CHECKPOINT_FORMAT
        f.attrs["utube_format_version"] = FORMAT_VERSION
        files.write_parameters(f, scene, seed)
        st = f.create_group("state")
        st.attrs["step"] = np.uint64(state.step)
        st.attrs["step_origin"] = np.uint64(state.step_origin)
        st.attrs["time"] = float(state.time_step_count * scene.dt)
        st.attrs["drive_enabled"] = bool(state.drive_enabled)
        if state.air_step is not None:
            st.attrs["air_step"] = np.uint64(state.air_step)
        for name, a in arrays.items():
            st.create_dataset(name, data=a, chunks=a.shape, fletcher32=True)
        for key, value in (attrs or {}).items():
            f.attrs[key] = value

    # The new file is written whole beside the old one: it must fit as a whole.
    files.ensure_room(path, sum(a.nbytes for a in arrays.values()) + (64 << 10), whole_file=True)
    files.atomic_h5(path, write)


def read_checkpoint(path) -> tuple[Scene, int, SimState, np.ndarray, np.ndarray, dict, str]:
    """(scene, seed, state, diameters, masses, root attributes, path read) of a
    checkpoint; the path of a run file reads that run's checkpoint."""
    path = os.fspath(path)
    with files.reading(path) as f:
        if f.attrs.get("utube_format") == RUN_FORMAT:
            path = checkpoint_path(path)
    with files.reading(path) as f:
        files.require(f, path, CHECKPOINT_FORMAT)
        scene, seed = files.read_parameters(f, path)
        st = f["state"]
        a = {name: st[name][()] for name in st}
        state = SimState(
            positions=a["position"],
            velocities=a["velocity"],
            forces=a["force"],
            reference_positions=a["reference_position"],
            step=int(st.attrs["step"]),
            step_origin=int(st.attrs["step_origin"]),
            drive_enabled=bool(st.attrs["drive_enabled"]),
            angular_velocities=a.get("angular_velocity"),
            torques=a.get("torque"),
            air_pressure=a.get("air_pressure"),
            air_porosity=a.get("air_porosity"),
            air_force=a.get("air_force"),
            air_step=int(st.attrs["air_step"]) if "air_step" in st.attrs else None,
        )
        attrs = {k: (v.item() if hasattr(v, "item") else v) for k, v in f.attrs.items()}
    return scene, seed, state, a["diameter"], a["mass"], attrs, path


def save_simulation(sim, path) -> None:
    """``Simulation.save_checkpoint(path)``: the simulation's whole state."""
    write_checkpoint(path, sim.scene, sim.seed, sim.get_state(), sim.diameters, sim.masses)


def load_simulation(cls, path):
    """``Simulation.load_checkpoint(path)``: a ``cls`` (a Simulation) rebuilt from the
    checkpoint at ``path`` (or that of the run file at ``path``)."""
    scene, seed, state, diameters, masses, _, where = read_checkpoint(path)
    sim = cls(
        scene,
        seed=seed,
        positions=state.positions,
        velocities=state.velocities,
        diameters=diameters,
    )
    if not np.array_equal(sim.masses, masses):
        raise RunFileError(f"{where}: the masses do not follow from the scene's grains.density")
    sim.set_state(state)
    return sim
