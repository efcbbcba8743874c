"""The Delta y time series a run returns (docs/model.md)."""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np


@dataclass(frozen=True)
class TimeSeries:
    """Samples of a shaken run: time t (t0), Delta y (d, signed: left arm minus right
    arm, centres of mass), the grains counted in each arm, the kinetic energy (m0 g d,
    in the tube's frame), and dy_surface (d, signed: the difference of the arms'
    free-surface heights, ``utube.observables``; NaN where not recorded, e.g. files
    written before it existed)."""

    t: np.ndarray
    dy: np.ndarray
    n_left: np.ndarray
    n_right: np.ndarray
    kinetic_energy: np.ndarray
    dy_surface: np.ndarray | None = None

    def __post_init__(self):
        n = len(self.t)
        if self.dy_surface is None:
            object.__setattr__(self, "dy_surface", np.full(n, np.nan))
        for f in fields(self):
            a = np.asarray(getattr(self, f.name))
            if a.shape != (n,):
                raise ValueError(f"TimeSeries.{f.name} has shape {a.shape}, expected ({n},)")
            a.setflags(write=False)
            object.__setattr__(self, f.name, a)

    @property
    def delta_y(self) -> np.ndarray:
        return self.dy

    def __len__(self) -> int:
        return len(self.t)

    def __getitem__(self, key: str) -> np.ndarray:
        return getattr(self, key)

    def to_dict(self) -> dict[str, np.ndarray]:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def concatenate(cls, parts: list[TimeSeries]) -> TimeSeries:
        return cls(
            **{f.name: np.concatenate([getattr(p, f.name) for p in parts]) for f in fields(cls)}
        )

    @classmethod
    def empty(cls) -> TimeSeries:
        return cls(
            t=np.zeros(0),
            dy=np.zeros(0),
            n_left=np.zeros(0, dtype=np.int64),
            n_right=np.zeros(0, dtype=np.int64),
            kinetic_energy=np.zeros(0),
            dy_surface=np.zeros(0),
        )
