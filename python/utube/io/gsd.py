"""Run files as GSD trajectories (HOOMD-blue's format), for OVITO, freud and friends.

``to_gsd(run_h5, out_gsd)`` writes one GSD frame per snapshot of a run file:

* ``configuration``: ``step`` (the engine's step), ``dimensions = 2``, a box of
  L_x x L_y (the container's bounding box; tilts zero, Lz = 0 as for 2D in HOOMD).
* ``particles``: ``N``, ``position`` (N, 3), ``velocity`` (N, 3) (z = 0),
  ``diameter``, ``mass``, ``typeid`` with ``types = ["left_arm", "right_arm",
  "channel"]`` (which grains count in Delta y at that frame; every grain of a box is
  "channel").

GSD's HOOMD schema centres the box on the origin and stores positions in single
precision, so ``particles/position`` is the run's (x - L_x/2, y - L_y/2) in float32.
The run's own double-precision positions and velocities, in the container's
coordinates, are kept beside them as ``log/particles/utube_position`` and
``log/particles/utube_velocity`` (and the time t in t0 as ``log/utube_time``), so
nothing is lost: ``gsd.hoomd.open(path)[k].log["particles/utube_position"]`` is the
run file's snapshot k, bit for bit.
"""

from __future__ import annotations

import os

import numpy as np

from .files import RunFileError

__all__ = ["to_gsd", "TYPES"]

TYPES = ["left_arm", "right_arm", "channel"]


def _typeids(scene, positions) -> np.ndarray:
    from ..fill import arm_ranges

    arms = arm_ranges(scene)
    ids = np.full(len(positions), 2, dtype=np.uint32)
    if arms is None:
        return ids
    x, y = positions[:, 0], positions[:, 1]
    above = y >= arms[4]
    ids[above & (x >= arms[0]) & (x <= arms[1])] = 0
    ids[above & (x >= arms[2]) & (x <= arms[3])] = 1
    return ids


def to_gsd(run_path, out_path, overwrite: bool = False) -> str:
    """Write the snapshots of the run file ``run_path`` as the GSD trajectory
    ``out_path`` (module docstring). Needs the ``gsd`` package (``pip install
    "utube[viz]"``). Returns ``out_path``."""
    try:
        import gsd.hoomd
    except ImportError:
        raise RuntimeError('utube.io.to_gsd needs gsd: pip install "utube[viz]"') from None
    from . import files
    from .readers import read_scene, read_snapshots

    run_path, out_path = os.fspath(run_path), os.fspath(out_path)
    if os.path.exists(out_path) and not overwrite:
        raise RunFileError(f"{out_path} already exists: pass overwrite=True (--overwrite)")
    scene, _ = read_scene(run_path)
    t, pos, vel = read_snapshots(run_path)
    if len(t) == 0:
        raise RunFileError(f"{run_path} holds no snapshots to export")
    with files.reading(run_path, live=True) as f:
        part = f["particles/all"]
        steps = part["position/step"][: len(t)]
        diameter = part["diameter"][()]
        mass = part["mass"][()]
    c = scene.container
    box = [float(c.L_x), float(c.L_y), 0.0, 0.0, 0.0, 0.0]  # Lz = 0: a 2D box
    shift = np.array([c.L_x / 2, c.L_y / 2])
    n = pos.shape[1]
    try:
        with gsd.hoomd.open(name=out_path, mode="w") as traj:
            for k in range(len(t)):
                frame = gsd.hoomd.Frame()
                frame.configuration.step = int(steps[k])
                frame.configuration.dimensions = 2
                frame.configuration.box = box
                frame.particles.N = n
                frame.particles.types = TYPES
                frame.particles.typeid = _typeids(scene, pos[k])
                frame.particles.position = np.column_stack([pos[k] - shift, np.zeros(n)]).astype(
                    np.float32
                )
                frame.particles.velocity = np.column_stack([vel[k], np.zeros(n)]).astype(np.float32)
                frame.particles.diameter = diameter.astype(np.float32)
                frame.particles.mass = mass.astype(np.float32)
                frame.log["particles/utube_position"] = np.ascontiguousarray(
                    pos[k], dtype=np.float64
                )
                frame.log["particles/utube_velocity"] = np.ascontiguousarray(
                    vel[k], dtype=np.float64
                )
                frame.log["utube_time"] = np.array([t[k]], dtype=np.float64)
                traj.append(frame)
    except OSError as exc:
        raise files.WriteError(out_path, exc) from None
    return out_path
