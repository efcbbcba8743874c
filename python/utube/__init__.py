"""utube: grains in a vertically vibrated 2D U-tube (soft-disc DEM, C++ core).

    import utube
    scene = utube.scenes.paper("fig2a")
    sim = utube.Simulation(scene, seed=0)
    sim.settle()
    series = sim.run(1000.0, sample_interval=10.0)

Units: grain diameter d, gravity g and mass m0 are 1; t0 = sqrt(d/g).

The package's face. The engine facade (``Simulation``, scenes as data, state, writers,
timing) and the file layer ``utube.io`` load with it; the layers above them load on
first use: ``utube.analysis`` (``fit_growth``, ``fit_decay``, ``fit_relaxation``,
``FitError``, ``FitResult``), ``utube.sweeps``, ``utube.scenes`` (the preset catalogue
with the paper's presets), ``utube.paper`` and ``utube.cli``. docs/architecture.md has
the layers and which may import which.
"""

import os as _os

# The engine's OpenMP threads meet at barriers every step. Spinning there (OpenMP's
# default) turns a barrier into a scheduler time slice whenever the machine has
# other work: 6x slower than one thread on a shared 2-core machine. Wait passively
# unless the user chose otherwise (docs/performance.md). Read when _core loads.
_os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import importlib as _importlib

from . import air, catalogue, io, physics, writers
from ._core import __version__  # noqa: E402
from .buildinfo import build_info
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
    "catalogue",
    "scenes",
    "analysis",
    "sweeps",
    "paper",
    "fit_growth",
    "fit_decay",
    "fit_relaxation",
    "FitError",
    "FitResult",
]

# Loaded on first use (PEP 562): the layers above the facade, and the fits' names.
_LAZY_MODULES = ("analysis", "sweeps", "scenes", "paper", "cli")
_LAZY_NAMES = {
    name: "analysis"
    for name in ("fit_growth", "fit_decay", "fit_relaxation", "FitError", "FitResult")
}


def __getattr__(name: str):
    if name in _LAZY_MODULES:
        return _importlib.import_module(f"{__name__}.{name}")
    if name in _LAZY_NAMES:
        return getattr(_importlib.import_module(f"{__name__}.{_LAZY_NAMES[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY_MODULES) | set(_LAZY_NAMES))
