"""The interstitial gas from Python (``[air]``, docs/model.md "Interstitial air"): the
dimensionless numbers a scene's physical scales give (``numbers``), and the gas of a
running Simulation (``Simulation.air``, an ``AirField``)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import _core
from .scene import Scene

__all__ = ["G0", "AirNumbers", "numbers", "describe", "AirField"]

G0 = 9.80665  # m/s^2: the unit g in SI (t0 = sqrt(d / G0))

# The 2D area fraction of a settled bed that the numbers assume (a random dense packing
# of discs; the paper's settled U-tube fill is 0.84 to 0.86).
BED_AREA_FRACTION = 0.84


@dataclass(frozen=True)
class AirNumbers:
    """What [air]'s scales make of the model (docs/model.md): ``t0`` (s);
    ``pressure_number`` Pi = P0 / (rho_s g d), the ambient pressure over a grain
    layer's weight per area; ``diffusion_number`` Lambda = P0 t0 / mu; their ratio
    ``stokes_number`` St = mu / (rho_s d sqrt(g d)) (a lone grain's Stokes drag rate
    is 18 St / t0). For a bed of solid fraction ``solid_fraction`` (3D) and height
    ``bed_height`` (d): its ``permeability`` kappa / d^2, ``kroll_number``
    beta t0 = St / (kappa s), the rate at which Kroll's porous piston loses its
    speed relative to the gas (the bed's drag per unit mass and speed), the gas's
    ``diffusion_time`` over the bed tau_D / t0 = H^2 eps / (Lambda kappa), and the
    ``weight_number`` s H / Pi, the bed's weight per area over P0 (small: the gas
    stays near P0 while it holds the bed up)."""

    t0: float
    pressure_number: float
    diffusion_number: float
    stokes_number: float
    solid_fraction: float
    permeability: float
    kroll_number: float
    diffusion_time: float
    weight_number: float
    bed_height: float


def numbers(scene: Scene, area_fraction: float = BED_AREA_FRACTION) -> AirNumbers:
    """The numbers of ``scene.air`` (used or not), for a bed filled to the scene's fill
    height at 2D area fraction ``area_fraction`` (solid fraction 2/3 of it: a disc
    stands for a sphere of its diameter in a layer d deep)."""
    a = scene.air
    d = a.grain_diameter
    t0 = math.sqrt(d / G0)
    pi = a.pressure / (a.grain_density * G0 * d)
    lam = a.pressure * t0 / a.viscosity
    st = pi / lam
    s = 2.0 / 3.0 * area_fraction
    kappa = _core.air_permeability(s)
    height = scene.fill_height
    return AirNumbers(
        t0=t0,
        pressure_number=pi,
        diffusion_number=lam,
        stokes_number=st,
        solid_fraction=s,
        permeability=kappa,
        kroll_number=st / (kappa * s),
        diffusion_time=height**2 * (1.0 - s) / (lam * kappa),
        weight_number=s * height / pi,
        bed_height=height,
    )


def describe(scene: Scene) -> str:
    """The numbers on one line (``utube scenes``)."""
    n = numbers(scene)
    a = scene.air
    return (
        f"air ({a.grain_diameter * 1e6:g} um grains, {a.pressure:g} Pa): "
        f"Pi = {n.pressure_number:.4g}, Lambda = {n.diffusion_number:.4g}, "
        f"Kroll beta t0 = {n.kroll_number:.3g}, tau_D = {n.diffusion_time:.3g} t0 over "
        f"H = {n.bed_height:g} d, weight/P0 = {n.weight_number:.3g}"
    )


class AirField:
    """The gas of a Simulation with ``air.model = "darcy"`` (``Simulation.air``): the
    grid and its state, read from the engine without copies where the engine keeps
    them.

    The grid is a tensor grid over the container's bounding box (``edges_x``,
    ``edges_y``: its lines, d; ``shape`` = (ny, nx); ``origin``; cell (j, i) spans
    [edges_x[i], edges_x[i + 1]] x [edges_y[j], edges_y[j + 1]]). Its lines pass
    through the container's straight walls, so the cells are as close to
    ``air.cell_size`` as fit each stretch between walls, not all equal."""

    def __init__(self, engine, scene: Scene):
        self._e = engine
        self._scene = scene
        ex, ey = engine.air_edges
        ex.setflags(write=False)
        ey.setflags(write=False)
        self._edges = (ex, ey)

    @property
    def edges_x(self) -> np.ndarray:
        return self._edges[0]

    @property
    def edges_y(self) -> np.ndarray:
        return self._edges[1]

    @property
    def shape(self) -> tuple[int, int]:
        """(ny, nx): rows along y, columns along x, as ``pressure`` is laid out."""
        return len(self._edges[1]) - 1, len(self._edges[0]) - 1

    @property
    def origin(self) -> tuple[float, float]:
        """The grid's lower left corner (d): the container's bounding box's."""
        return float(self._edges[0][0]), float(self._edges[1][0])

    @property
    def spacing(self) -> tuple[np.ndarray, np.ndarray]:
        """Each column's width and each row's height (d)."""
        return np.diff(self._edges[0]), np.diff(self._edges[1])

    @property
    def centres(self) -> tuple[np.ndarray, np.ndarray]:
        """x of each column's centre, y of each row's centre (d)."""
        ex, ey = self._edges
        return 0.5 * (ex[1:] + ex[:-1]), 0.5 * (ey[1:] + ey[:-1])

    @property
    def open_fraction(self) -> np.ndarray:
        """(ny, nx) part of each cell inside the container (0: no gas in it)."""
        return self._e.air_open_fraction

    @property
    def pressure(self) -> np.ndarray:
        """(ny, nx) read-only view of p = P / P0 (NaN where there is no gas); it changes
        as the run goes (a gas step every ``air.gas_every`` steps)."""
        return self._e.air_pressure

    @property
    def pressure_pa(self) -> np.ndarray:
        """(ny, nx) copy of the pressure in Pa."""
        return np.array(self._e.air_pressure) * self._scene.air.pressure

    @property
    def porosity(self) -> np.ndarray | None:
        """(ny, nx) copy of the gas fraction eps = 1 - s at the last gas step (NaN where
        there is no gas); None before the first step."""
        return self._e.air_porosity

    @property
    def forces(self) -> np.ndarray:
        """(N, 2) read-only view of the gas's force on each grain (m0 g), held from the
        last gas step; computed but not applied with ``air.coupling = "one_way"``."""
        return self._e.air_force

    @property
    def step(self) -> int:
        """The step of the last gas step."""
        return self._e.air_step

    @property
    def cells(self) -> int:
        """The gas cells (the unknowns of the pressure solve)."""
        return self._e.air_cells

    def mass(self) -> float:
        """The gas mass, sum over the cells of eps p V (P0 d^3 / (R T)): conserved to
        round-off in a closed container."""
        return self._e.air_mass()

    def set_pressure(self, p) -> None:
        """Set p = P / P0 ((ny, nx); finite and > 0 in the gas cells, the rest ignored):
        an initial condition, acting from the next gas step."""
        self._e.air_set_pressure(np.asarray(p, dtype=np.float64))

    def __repr__(self) -> str:
        ny, nx = self.shape
        return (
            f"<utube.AirField shape (ny, nx) = ({ny}, {nx}) cells ({self.cells} with gas), "
            f"step {self.step}>"
        )
