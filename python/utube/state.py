"""The dynamical state of a Simulation as plain arrays (``Simulation.get_state``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["SimState"]


@dataclass(frozen=True)
class SimState:
    """Everything that determines how a run goes on, as copies: positions and
    velocities ((N, 2), d and d/t0), the contact forces of the last step ((N, 2),
    m0 g), the neighbour list's reference positions ((N, 2), d), the
    step counter, the step at which t = 0 (``step_origin``) and whether the drive is
    on. ``Simulation.set_state`` puts it back; stepping on is then bit-identical."""

    positions: np.ndarray
    velocities: np.ndarray
    forces: np.ndarray
    reference_positions: np.ndarray
    step: int
    step_origin: int
    drive_enabled: bool
    angular_velocities: np.ndarray | None = None  # (N,) 1/t0, with grains.rotation
    torques: np.ndarray | None = None  # (N,) m0 g d, with grains.rotation
    # With air: p = P / P0 and the porosity of the last gas step ((ny, nx); the porosity
    # None before the first), the gas's force held on each grain ((N, 2), m0 g) and the
    # step of the last gas step.
    air_pressure: np.ndarray | None = None
    air_porosity: np.ndarray | None = None
    air_force: np.ndarray | None = None
    air_step: int | None = None

    def __post_init__(self):
        for name in ("positions", "velocities", "forces", "reference_positions"):
            a = np.array(getattr(self, name), dtype=np.float64)
            if a.ndim != 2 or a.shape[1] != 2:
                raise ValueError(f"SimState.{name} must have shape (N, 2), got {a.shape}")
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        n = {
            getattr(self, k).shape[0]
            for k in ("positions", "velocities", "forces", "reference_positions")
        }
        if len(n) != 1:
            raise ValueError("SimState arrays disagree in the number of grains")
        if int(self.step) < 0 or int(self.step_origin) < 0:
            raise ValueError("SimState.step and step_origin must be >= 0")
        object.__setattr__(self, "step", int(self.step))
        object.__setattr__(self, "step_origin", int(self.step_origin))
        object.__setattr__(self, "drive_enabled", bool(self.drive_enabled))
        if (self.angular_velocities is None) != (self.torques is None):
            raise ValueError("SimState: give both angular_velocities and torques, or neither")
        for name in ("angular_velocities", "torques"):
            if getattr(self, name) is not None:
                a = np.array(getattr(self, name), dtype=np.float64)
                if a.shape != (self.positions.shape[0],):
                    raise ValueError(f"SimState.{name} must have shape (N,), got {a.shape}")
                a.setflags(write=False)
                object.__setattr__(self, name, a)

        air = (self.air_pressure, self.air_force, self.air_step)
        if any(a is None for a in air) != all(a is None for a in air):
            raise ValueError("SimState: give air_pressure, air_force and air_step, or none")
        if self.air_pressure is not None:
            for name in ("air_pressure", "air_porosity", "air_force"):
                if getattr(self, name) is not None:
                    a = np.array(getattr(self, name), dtype=np.float64)
                    a.setflags(write=False)
                    object.__setattr__(self, name, a)
            if self.air_force.shape != self.positions.shape:
                raise ValueError(
                    f"SimState.air_force must have shape (N, 2), got {self.air_force.shape}"
                )
            object.__setattr__(self, "air_step", int(self.air_step))

    @property
    def n_grains(self) -> int:
        return self.positions.shape[0]

    @property
    def time_step_count(self) -> int:
        """Steps since t = 0 (negative while settling)."""
        return self.step - self.step_origin
