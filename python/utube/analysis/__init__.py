"""Analysis of runs: fits of Delta y(t), the late-time estimate and ensembles, plots.

    from utube.analysis import fit_growth, saturation, plotting
    fit = fit_growth(series)          # or (t, dy) arrays, or a run file's path

Modules: ``fits`` (growth, decay and relaxation fits with scipy, the statistical
inefficiency of correlated samples), ``late`` (a run's late mean with its
correlation-corrected error, the ensemble over runs), ``plotting`` (matplotlib). The
observables themselves (Delta y, the free surfaces: ``utube.observables``) and the
time series (``utube.series.TimeSeries``) belong to the engine facade, because the
time loop samples them; they are re-exported here.

Layer: above the facade and ``utube.io``; below sweeps, the command line and the
paper (docs/architecture.md).
"""

from __future__ import annotations

from ..observables import surface_height_difference, surface_heights
from ..series import TimeSeries
from .fits import (
    FitError,
    FitResult,
    GrowthForm,
    classify_growth,
    fit_decay,
    fit_growth,
    fit_relaxation,
    statistical_inefficiency,
)
from .late import DEFAULT_WINDOW, Ensemble, Saturation, ensemble, saturation

__all__ = [
    "FitError",
    "FitResult",
    "fit_growth",
    "fit_decay",
    "fit_relaxation",
    "statistical_inefficiency",
    "GrowthForm",
    "classify_growth",
    "Saturation",
    "saturation",
    "Ensemble",
    "ensemble",
    "DEFAULT_WINDOW",
    "TimeSeries",
    "surface_heights",
    "surface_height_difference",
]
