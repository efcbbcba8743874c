"""utube: grains in a vertically vibrated 2D U-tube (soft-disc DEM, C++ core).

    import utube
    scene = utube.scenes.paper("fig2a")
    sim = utube.Simulation(scene, seed=0)
    sim.settle()
    series = sim.run(1000.0, sample_interval=10.0)

Units: grain diameter d, gravity g and mass m0 are 1; t0 = sqrt(d/g).
"""

from ._core import __version__
from . import io, physics, scenes
from .fits import FitError, FitResult, fit_decay, fit_growth, fit_relaxation
from .physics import (
    OverdampedError,
    contact_time,
    contact_time_paper,
    restitution,
    restitution_paper,
    stability_limit,
)
from .scene import (
    Contact,
    Container,
    Drive,
    Grains,
    Gravity,
    Integrator,
    Output,
    Scene,
    SceneError,
    Settle,
    Walls,
)
from .series import TimeSeries
from .simulation import SettleResult, Simulation, SimulationError

__all__ = [
    "__version__",
    "Scene",
    "SceneError",
    "Container",
    "Grains",
    "Contact",
    "Walls",
    "Drive",
    "Gravity",
    "Integrator",
    "Settle",
    "Output",
    "Simulation",
    "SimulationError",
    "SettleResult",
    "TimeSeries",
    "contact_time",
    "restitution",
    "contact_time_paper",
    "restitution_paper",
    "stability_limit",
    "OverdampedError",
    "io",
    "physics",
    "scenes",
    "fit_growth",
    "fit_decay",
    "fit_relaxation",
    "FitError",
    "FitResult",
]
