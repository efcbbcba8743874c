"""The late-time estimate of one run and the ensemble over runs (docs/model.md).

Saturation estimate (our choice; the paper does not say how it averaged): the mean of
the signed Delta y over the last ``window`` fraction of the run (default the last
fifth, i.e. t >= 24000 t0 of a 30000 t0 run, after the paper's "saturated by
t = 23400 t0"), or over its last ``window_time`` t0, with the standard error of that
mean corrected for the correlation of successive samples
(``utube.analysis.fits.statistical_inefficiency``). An ensemble averages
abs(Delta y_sat) over its runs (docs/model.md: accumulation happens in either arm); its
error is the standard error of that mean over the runs (one run: the run's own error).
For a run too short to saturate the same number is simply the late-time mean
abs(Delta y); note that abs(mean) of pure noise is biased above zero by about its
standard error.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .fits import statistical_inefficiency

__all__ = ["DEFAULT_WINDOW", "Saturation", "saturation", "Ensemble", "ensemble"]

DEFAULT_WINDOW = 0.2


@dataclass(frozen=True)
class Saturation:
    """Mean signed Delta y (d) over [t_from, t_to] with its standard error."""

    value: float
    stderr: float
    t_from: float
    t_to: float
    n: int
    inefficiency: float

    @property
    def magnitude(self) -> float:
        return abs(self.value)


def saturation(
    series, window: float = DEFAULT_WINDOW, window_time: float | None = None, observable: str = "dy"
) -> Saturation:
    """The saturation estimate of one run: mean Delta y over its last ``window``
    fraction of time, or over its last ``window_time`` t0 when given (see the module
    docstring). ``observable``: ``"dy"`` (centres of mass) or ``"dy_surface"``."""
    if not (0 < window <= 1):
        raise ValueError(f"window = {window!r} is invalid: must be in (0, 1]")
    if observable not in ("dy", "dy_surface"):
        raise ValueError(f"observable = {observable!r} is invalid: must be 'dy' or 'dy_surface'")
    t, dy = np.asarray(series.t, dtype=float), np.asarray(getattr(series, observable), dtype=float)
    if len(t) == 0:
        raise ValueError("saturation of an empty series")
    if window_time is not None:
        t_from = t[-1] - window_time
    else:
        t_from = t[-1] - window * (t[-1] - t[0])
    sel = t >= t_from - 1e-9 * max(1.0, abs(t_from))
    x = dy[sel]
    g = statistical_inefficiency(x)
    err = math.sqrt(g * float(np.var(x, ddof=1)) / len(x)) if len(x) > 1 else float("nan")
    return Saturation(
        value=float(np.mean(x)),
        stderr=err,
        t_from=float(t[sel][0]),
        t_to=float(t[-1]),
        n=int(len(x)),
        inefficiency=g,
    )


@dataclass(frozen=True)
class Ensemble:
    """abs(Delta y_sat) averaged over the runs of one point."""

    mean: float
    stderr: float
    std: float
    n: int
    values: tuple = field(default=())  # signed per-run estimates


def ensemble(results: Sequence) -> Ensemble:
    """abs(Delta y_sat) averaged over the runs of one point (d), with the standard error
    over the runs (one run: its own error) and the signed per-run values."""
    if not results:
        raise ValueError("ensemble of no runs")
    signed = np.array([r.saturation.value for r in results])
    mags = np.abs(signed)
    if len(mags) > 1:
        std = float(np.std(mags, ddof=1))
        err = std / math.sqrt(len(mags))
    else:
        std = float("nan")
        err = results[0].saturation.stderr
    return Ensemble(
        mean=float(mags.mean()),
        stderr=err,
        std=std,
        n=len(mags),
        values=tuple(float(v) for v in signed),
    )
