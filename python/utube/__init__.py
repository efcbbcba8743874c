"""utube: grains in a vertically vibrated 2D U-tube (soft-disc DEM, C++ core).

    import utube
    scene = utube.scenes.paper("fig2a")
    sim = utube.Simulation(scene, seed=0)
    sim.settle()
    series = sim.run(1000.0, sample_interval=10.0)

Units: grain diameter d, gravity g and mass m0 are 1; t0 = sqrt(d/g).
"""

import os as _os

# The engine's OpenMP threads meet at barriers every step. Spinning there (OpenMP's
# default) turns a barrier into a scheduler time slice whenever the machine has
# other work: 6x slower than one thread on a shared 2-core machine. Wait passively
# unless the user chose otherwise (docs/performance.md). Read when _core loads.
_os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from . import air, io, physics, scenes, writers
from ._core import __version__  # noqa: E402
from .buildinfo import build_info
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
    Air,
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
from .simulation import Diagnostics, SettleResult, Simulation, SimulationError
from .state import SimState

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
    "Air",
    "air",
    "Simulation",
    "SimulationError",
    "SettleResult",
    "SimState",
    "Diagnostics",
    "TimeSeries",
    "writers",
    "contact_time",
    "restitution",
    "contact_time_paper",
    "restitution_paper",
    "stability_limit",
    "OverdampedError",
    "io",
    "build_info",
    "physics",
    "scenes",
    "fit_growth",
    "fit_decay",
    "fit_relaxation",
    "FitError",
    "FitResult",
]
