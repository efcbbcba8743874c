"""
utube engine (private; use the utube package)
"""
from __future__ import annotations
import collections.abc
import numpy
import numpy.typing
import typing
__all__: list[str] = ['AirCoupling', 'AirModel', 'AirParams', 'Arms', 'Config', 'ContactParams', 'Container', 'DashpotMass', 'DashpotVelocity', 'Drive', 'Engine', 'Precision', 'SimulationError', 'WallFrame', 'WallModel', 'WallParams', 'WallTrigger', 'Waveform', 'air_permeability', 'clock_ghz', 'cos_sin_pi', 'openmp', 'philox4x32_10', 'philox_uniform', 'rough_directions', 'simd_available', 'simd_compiled', 'simd_default', 'slow_gathers']
class SimulationError(RuntimeError):
    pass
class Container:
    @staticmethod
    def box(L_x: typing.SupportsFloat | typing.SupportsIndex, L_y: typing.SupportsFloat | typing.SupportsIndex, lid: bool = True) -> Container:
        """
        the rectangle [0, L_x] x [0, L_y], open at the top without `lid`
        """
    @staticmethod
    def partitioned(L_x: typing.SupportsFloat | typing.SupportsIndex, L_y: typing.SupportsFloat | typing.SupportsIndex, d_left: typing.SupportsFloat | typing.SupportsIndex, d_right: typing.SupportsFloat | typing.SupportsIndex, h_b: typing.SupportsFloat | typing.SupportsIndex, lid: bool) -> Container:
        """
        two chambers under one lid joined below a partition: a U-tube with unequal arms or a partitioned box
        """
    @staticmethod
    def utube(L_x: typing.SupportsFloat | typing.SupportsIndex, L_y: typing.SupportsFloat | typing.SupportsIndex, d_t: typing.SupportsFloat | typing.SupportsIndex, h_b: typing.SupportsFloat | typing.SupportsIndex, lid: bool) -> Container:
        ...
    @staticmethod
    def utube_round(L_x: typing.SupportsFloat | typing.SupportsIndex, L_y: typing.SupportsFloat | typing.SupportsIndex, d_t: typing.SupportsFloat | typing.SupportsIndex, lid: bool, sagitta: typing.SupportsFloat | typing.SupportsIndex) -> Container:
        """
        U-tube with a round bend: polyline half circles within `sagitta` of the circle
        """
    def arrays(self) -> tuple:
        """
        (outline (M,2), segments (S,6) as ax, ay, bx, by, nx, ny, corners (C,2))
        """
    def clearance(self, arg0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> numpy.typing.NDArray[numpy.float64]:
        ...
    def inside(self, arg0: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> numpy.typing.NDArray[numpy.bool]:
        ...
    @property
    def n_corners(self) -> int:
        ...
    @property
    def n_segments(self) -> int:
        ...
    @property
    def n_walls(self) -> int:
        ...
class WallModel:
    """
    Members:
    
      rough
    
      specular
    
      soft
    """
    __members__: typing.ClassVar[dict[str, WallModel]]
    rough: typing.ClassVar[WallModel]
    soft: typing.ClassVar[WallModel]
    specular: typing.ClassVar[WallModel]
    @typing.overload
    def __eq__(self, other: WallModel) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: WallModel) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class WallFrame:
    """
    Members:
    
      tube
    
      lab
    """
    __members__: typing.ClassVar[dict[str, WallFrame]]
    lab: typing.ClassVar[WallFrame]
    tube: typing.ClassVar[WallFrame]
    @typing.overload
    def __eq__(self, other: WallFrame) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: WallFrame) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class WallTrigger:
    """
    Members:
    
      approach
    
      contact
    """
    __members__: typing.ClassVar[dict[str, WallTrigger]]
    approach: typing.ClassVar[WallTrigger]
    contact: typing.ClassVar[WallTrigger]
    @typing.overload
    def __eq__(self, other: WallTrigger) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: WallTrigger) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class DashpotMass:
    """
    Members:
    
      reduced
    
      grain
    """
    __members__: typing.ClassVar[dict[str, DashpotMass]]
    grain: typing.ClassVar[DashpotMass]
    reduced: typing.ClassVar[DashpotMass]
    @typing.overload
    def __eq__(self, other: DashpotMass) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: DashpotMass) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class DashpotVelocity:
    """
    Members:
    
      half_step
    
      predicted
    """
    __members__: typing.ClassVar[dict[str, DashpotVelocity]]
    half_step: typing.ClassVar[DashpotVelocity]
    predicted: typing.ClassVar[DashpotVelocity]
    @typing.overload
    def __eq__(self, other: DashpotVelocity) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: DashpotVelocity) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class Precision:
    """
    Members:
    
      double
    
      mixed
    """
    __members__: typing.ClassVar[dict[str, Precision]]
    double: typing.ClassVar[Precision]
    mixed: typing.ClassVar[Precision]
    @typing.overload
    def __eq__(self, other: Precision) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: Precision) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class ContactParams:
    def __init__(self, *, k_n: typing.SupportsFloat | typing.SupportsIndex, gamma_n: typing.SupportsFloat | typing.SupportsIndex, gamma_s: typing.SupportsFloat | typing.SupportsIndex, mu: typing.SupportsFloat | typing.SupportsIndex, dashpot_mass: DashpotMass) -> None:
        ...
    @property
    def dashpot_mass(self) -> DashpotMass:
        ...
    @property
    def gamma_n(self) -> float:
        ...
    @property
    def gamma_s(self) -> float:
        ...
    @property
    def k_n(self) -> float:
        ...
    @property
    def mu(self) -> float:
        ...
class WallParams:
    def __init__(self, *, model: WallModel, e_w: typing.SupportsFloat | typing.SupportsIndex, frame: WallFrame, trigger: WallTrigger, k_n: typing.SupportsFloat | typing.SupportsIndex, gamma_s: typing.SupportsFloat | typing.SupportsIndex, mu: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def e_w(self) -> float:
        ...
    @property
    def frame(self) -> WallFrame:
        ...
    @property
    def gamma_s(self) -> float:
        ...
    @property
    def k_n(self) -> float:
        ...
    @property
    def model(self) -> WallModel:
        ...
    @property
    def mu(self) -> float:
        ...
    @property
    def trigger(self) -> WallTrigger:
        ...
class Waveform:
    """
    Members:
    
      sine
    
      triangular
    """
    __members__: typing.ClassVar[dict[str, Waveform]]
    sine: typing.ClassVar[Waveform]
    triangular: typing.ClassVar[Waveform]
    @typing.overload
    def __eq__(self, other: Waveform) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: Waveform) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class Drive:
    def __init__(self, *, g: typing.SupportsFloat | typing.SupportsIndex, amplitude: typing.SupportsFloat | typing.SupportsIndex, omega: typing.SupportsFloat | typing.SupportsIndex, enabled: bool, waveform: Waveform, tilt: typing.SupportsFloat | typing.SupportsIndex = 0.0, gravity_tilt: typing.SupportsFloat | typing.SupportsIndex = 0.0) -> None:
        ...
    def g_eff(self, t: typing.SupportsFloat | typing.SupportsIndex) -> float:
        ...
    def g_eff_x(self, t: typing.SupportsFloat | typing.SupportsIndex) -> float:
        ...
    def peak_acceleration(self) -> float:
        ...
    def tube_velocity(self, t: typing.SupportsFloat | typing.SupportsIndex) -> float:
        ...
    @property
    def amplitude(self) -> float:
        ...
    @property
    def enabled(self) -> bool:
        ...
    @property
    def g(self) -> float:
        ...
    @property
    def gravity_tilt(self) -> float:
        ...
    @property
    def omega(self) -> float:
        ...
    @property
    def tilt(self) -> float:
        ...
    @property
    def waveform(self) -> Waveform:
        ...
class Arms:
    @staticmethod
    def none() -> Arms:
        """
        no arms (a box)
        """
    def __init__(self, *, left_x0: typing.SupportsFloat | typing.SupportsIndex, left_x1: typing.SupportsFloat | typing.SupportsIndex, right_x0: typing.SupportsFloat | typing.SupportsIndex, right_x1: typing.SupportsFloat | typing.SupportsIndex, y0: typing.SupportsFloat | typing.SupportsIndex) -> None:
        ...
    @property
    def defined(self) -> bool:
        ...
    @property
    def left_x0(self) -> float:
        ...
    @property
    def left_x1(self) -> float:
        ...
    @property
    def right_x0(self) -> float:
        ...
    @property
    def right_x1(self) -> float:
        ...
    @property
    def y0(self) -> float:
        ...
class AirModel:
    """
    Members:
    
      none
    
      darcy
    """
    __members__: typing.ClassVar[dict[str, AirModel]]
    darcy: typing.ClassVar[AirModel]
    none: typing.ClassVar[AirModel]
    @typing.overload
    def __eq__(self, other: AirModel) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: AirModel) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class AirCoupling:
    """
    Members:
    
      two_way
    
      one_way
    """
    __members__: typing.ClassVar[dict[str, AirCoupling]]
    one_way: typing.ClassVar[AirCoupling]
    two_way: typing.ClassVar[AirCoupling]
    @typing.overload
    def __eq__(self, other: AirCoupling) -> bool:
        ...
    @typing.overload
    def __eq__(self, other: typing.Any) -> bool:
        ...
    def __getstate__(self) -> int:
        ...
    def __hash__(self) -> int:
        ...
    def __index__(self) -> int:
        ...
    def __init__(self, value: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __int__(self) -> int:
        ...
    @typing.overload
    def __ne__(self, other: AirCoupling) -> bool:
        ...
    @typing.overload
    def __ne__(self, other: typing.Any) -> bool:
        ...
    def __repr__(self) -> str:
        ...
    def __setstate__(self, state: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    def __str__(self) -> str:
        ...
    @property
    def name(self) -> str:
        ...
    @property
    def value(self) -> int:
        ...
class AirParams:
    @staticmethod
    def none() -> AirParams:
        """
        no gas
        """
    def __init__(self, *, model: AirModel, coupling: AirCoupling, pressure_number: typing.SupportsFloat | typing.SupportsIndex, diffusion_number: typing.SupportsFloat | typing.SupportsIndex, cell_size: typing.SupportsFloat | typing.SupportsIndex, every: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def cell_size(self) -> float:
        ...
    @property
    def coupling(self) -> AirCoupling:
        ...
    @property
    def diffusion_number(self) -> float:
        ...
    @property
    def every(self) -> int:
        ...
    @property
    def model(self) -> AirModel:
        ...
    @property
    def pressure_number(self) -> float:
        ...
class Config:
    def __init__(self, *, contact: ContactParams, walls: WallParams, drive: Drive, arms: Arms, dt: typing.SupportsFloat | typing.SupportsIndex, skin: typing.SupportsFloat | typing.SupportsIndex, max_overlap: typing.SupportsFloat | typing.SupportsIndex, dashpot: DashpotVelocity, precision: Precision, specialise: bool, seed: typing.SupportsInt | typing.SupportsIndex, rotation: bool, air: AirParams) -> None:
        ...
    @property
    def air(self) -> AirParams:
        ...
    @property
    def arms(self) -> Arms:
        ...
    @property
    def contact(self) -> ContactParams:
        ...
    @property
    def dashpot(self) -> DashpotVelocity:
        ...
    @property
    def drive(self) -> Drive:
        ...
    @property
    def dt(self) -> float:
        ...
    @property
    def max_overlap(self) -> float:
        ...
    @property
    def precision(self) -> Precision:
        ...
    @property
    def rotation(self) -> bool:
        ...
    @property
    def seed(self) -> int:
        ...
    @property
    def skin(self) -> float:
        ...
    @property
    def specialise(self) -> bool:
        ...
    @property
    def walls(self) -> WallParams:
        ...
class Engine:
    drive_enabled: bool
    def __init__(self, container: Container, config: Config, positions: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], velocities: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], radius: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], mass: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], threads: typing.SupportsInt | typing.SupportsIndex = 1, simd: str = '', partner_loads: str = '', sort: str = '') -> None:
        """
        simd: the vector path (simd_available()); empty: $UTUBE_SIMD, else the best. partner_loads: 'gather', 'records' or 'auto'; empty: $UTUBE_LOADS, else 'auto'. sort: 'cells' (grains stored in cell order, re-sorted at each neighbour-list build) or 'off'; empty: $UTUBE_SORT, else 'cells'
        """
    def air_mass(self) -> float:
        """
        the gas mass, sum eps p V over the cells (P0 d^3 / (R T))
        """
    def air_restore(self, pressure: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], porosity: typing.Any, step: typing.SupportsInt | typing.SupportsIndex) -> None:
        """
        the gas's state from a checkpoint (with restore's gas_force)
        """
    def air_set_pressure(self, p: typing.Annotated[numpy.typing.ArrayLike, numpy.float64]) -> None:
        """
        set p = P / P0 in the gas cells (finite, > 0); it acts from the next gas step
        """
    def contact_energy(self) -> float:
        ...
    def contact_forces(self) -> dict:
        """
        the contacts now with their forces (eq. 1 at the current state; Simulation.contact_forces)
        """
    def contacts(self) -> numpy.typing.NDArray[numpy.uint32]:
        ...
    def height_difference(self) -> tuple[float, int, int]:
        ...
    def kinetic_energy(self) -> float:
        ...
    def max_overlap(self) -> float:
        ...
    def max_wall_overlap(self) -> float:
        ...
    def memory_bytes(self) -> int:
        """
        bytes held by the engine: state, neighbour list, buffers
        """
    def peak_overlap(self) -> float:
        ...
    def potential_energy(self) -> float:
        ...
    def prepare(self) -> None:
        """
        forces and neighbour list of the current state, if it is new or was written to through the views (what the next step would do first)
        """
    def reset_peak_overlap(self) -> None:
        ...
    def restore(self, positions: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], velocities: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], forces: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], reference_positions: typing.Annotated[numpy.typing.ArrayLike, numpy.float64], step: typing.SupportsInt | typing.SupportsIndex, step_origin: typing.SupportsInt | typing.SupportsIndex, omega: typing.Any = None, torque: typing.Any = None, gas_force: typing.Any = None) -> None:
        ...
    def set_time_origin_here(self) -> None:
        ...
    def step(self, n: typing.SupportsInt | typing.SupportsIndex = 1) -> None:
        ...
    def wall_candidates(self) -> numpy.typing.NDArray[numpy.uint32]:
        ...
    @property
    def air(self) -> bool:
        """
        whether the scene has a gas (air.model = 'darcy')
        """
    @property
    def air_cells(self) -> int:
        """
        the gas cells (the unknowns of the pressure solve)
        """
    @property
    def air_edges(self) -> tuple[numpy.ndarray, numpy.ndarray]:
        """
        the gas grid's lines (x: nx + 1, y: ny + 1; d)
        """
    @property
    def air_force(self) -> numpy.ndarray:
        """
        (N, 2) the gas's force on each grain (m0 g), held from the last gas step
        """
    @property
    def air_open_fraction(self) -> numpy.ndarray:
        """
        (ny, nx) part of each cell inside the container (0: no gas there)
        """
    @property
    def air_porosity(self) -> typing.Any:
        """
        (ny, nx) gas fraction of the last deposition (NaN outside the gas), None before it
        """
    @property
    def air_pressure(self) -> numpy.ndarray:
        """
        (ny, nx) read-only view of p = P / P0 (NaN outside the gas)
        """
    @property
    def air_step(self) -> int:
        """
        the step of the last gas step (or of the deposition a new state began with)
        """
    @property
    def angular_velocities(self) -> typing.Any:
        """
        (N,) spins (1/t0, counter-clockwise positive), writable; None without rotation
        """
    @property
    def config(self) -> Config:
        """
        the configuration the engine runs with (a copy)
        """
    @property
    def forces(self) -> numpy.ndarray:
        ...
    @property
    def friction(self) -> bool:
        ...
    @property
    def mass(self) -> numpy.ndarray:
        ...
    @property
    def monodisperse(self) -> bool:
        ...
    @property
    def n(self) -> int:
        ...
    @property
    def neighbour_builds(self) -> int:
        ...
    @property
    def neighbour_pairs(self) -> int:
        ...
    @property
    def neighbour_slots(self) -> int:
        ...
    @property
    def partner_loads(self) -> str:
        """
        how the pair kernel loads partners: 'gather' or 'records'
        """
    @property
    def positions(self) -> numpy.ndarray:
        ...
    @property
    def radius(self) -> numpy.ndarray:
        ...
    @property
    def reference_positions(self) -> numpy.typing.NDArray[numpy.float64]:
        ...
    @property
    def rotation(self) -> bool:
        ...
    @property
    def simd(self) -> str:
        """
        the vector path this engine runs
        """
    @property
    def slots(self) -> numpy.typing.NDArray[numpy.uint32]:
        """
        where the engine stores each grain now (slot of grain i), for tests
        """
    @property
    def soft_walls(self) -> bool:
        ...
    @property
    def sort(self) -> str:
        """
        how the engine stores its grains: 'cells' (in cell order) or 'off' (slot i = grain i)
        """
    @property
    def step_count(self) -> int:
        ...
    @property
    def step_origin(self) -> int:
        ...
    @property
    def t(self) -> float:
        ...
    @property
    def threads(self) -> int:
        """
        OpenMP threads of step(); any number gives the same bits
        """
    @threads.setter
    def threads(self, arg1: typing.SupportsInt | typing.SupportsIndex) -> None:
        ...
    @property
    def torques(self) -> typing.Any:
        """
        (N,) contact torques of the last step (m0 g d); None without rotation
        """
    @property
    def velocities(self) -> numpy.ndarray:
        ...
    @property
    def wall_collisions(self) -> int:
        ...
    @property
    def wall_put_backs(self) -> int:
        ...
def air_permeability(s: typing.SupportsFloat | typing.SupportsIndex) -> float:
    """
    the gas's permeability (d^2) at solid fraction s: Carman-Kozeny, capped at the Stokes limit d^2 / (18 s) (docs/model.md)
    """
def clock_ghz() -> float:
    """
    the core's clock now (GHz), from a chain of dependent adds (for benchmarks)
    """
def cos_sin_pi(u: typing.SupportsFloat | typing.SupportsIndex) -> tuple[float, float]:
    """
    (cos(pi u), sin(pi u)) as the rough walls compute it (for tests).
    """
def philox4x32_10(counter: typing.Annotated[collections.abc.Sequence[typing.SupportsInt | typing.SupportsIndex], "FixedSize(4)"], key: typing.Annotated[collections.abc.Sequence[typing.SupportsInt | typing.SupportsIndex], "FixedSize(2)"]) -> tuple[int, int, int, int]:
    """
    Philox4x32-10 of a counter (4 words) and a key (2 words), as the engine computes it (for the Random123 known-answer tests).
    """
def philox_uniform(seed: typing.SupportsInt | typing.SupportsIndex, step: typing.SupportsInt | typing.SupportsIndex, grain: typing.SupportsInt | typing.SupportsIndex, wall: typing.SupportsInt | typing.SupportsIndex) -> float:
    """
    The wall-collision random stream (exposed for tests).
    """
def rough_directions(seed: typing.SupportsInt | typing.SupportsIndex, step: typing.SupportsInt | typing.SupportsIndex, grain: collections.abc.Sequence[typing.SupportsInt | typing.SupportsIndex], wall: collections.abc.Sequence[typing.SupportsInt | typing.SupportsIndex]) -> tuple[numpy.ndarray, numpy.ndarray]:
    """
    The rough walls' (cos theta, sin theta) as the engine draws them, W at a time (for tests).
    """
def simd_available() -> list[str]:
    """
    the compiled vector paths this CPU runs, best first
    """
def simd_compiled() -> list[str]:
    """
    the vector paths compiled into this extension, best first
    """
def simd_default() -> str:
    """
    the path an engine runs when none is asked for: $UTUBE_SIMD if set (an error if unknown or not run by this CPU), else the best available
    """
def slow_gathers() -> bool:
    """
    whether this CPU is one whose gathers are slow (partner_loads='auto' then picks records on avx512 too)
    """
__version__: str = '0.2.0'
openmp: bool = True
