"""Fits of Delta y(t) with scipy (docs/model.md, paper section 3).

Three models, each fitted by ``scipy.optimize.curve_fit``:

* ``fit_growth``: Delta y_sat (1 - exp(-t/tau_1)), a leveled start (paper fig. 2a);
* ``fit_decay``: Delta y_sat (1 + exp(-t/tau_2)), the paper's form for an unbalanced
  start (fig. 2b); it ties the start to Delta y(0) = 2 Delta y_sat;
* ``fit_relaxation``: Delta y_sat + (Delta y_0 - Delta y_sat) exp(-t/tau), the
  general form with the start free.

Each takes ``(t, dy)`` arrays, a ``TimeSeries``, or the path of a run file (read with
``utube.io.read_series``), and returns a :class:`FitResult` or raises
:class:`FitError` when the data cannot constrain the model.

Sign. Delta y is signed (left arm minus right arm) and the fits work on the signed
data: Delta y_sat comes out with the sign of the arm that gained grains, so a run that
accumulates on the right has Delta y_sat < 0. Ensemble averages (``utube.sweeps``, the
figures) use abs(Delta y_sat) of each run (docs/model.md). Pass ``t`` as time since the start
of shaking: the models have their start at t = 0.

Errors. Without ``sigma`` the noise is estimated from the residuals, as curve_fit does
by default. The samples of a run are correlated in time (grains move over many drive
periods), so the standard errors are also multiplied by sqrt(g), g = 1 + 2 sum rho_k
the statistical inefficiency of the residuals (their integrated autocorrelation,
with Sokal's automatic window); for white noise g is 1. ``reduced_chi2`` compares the
residuals with a noise level that does not depend on the model: ``sigma`` if given,
otherwise the scatter of successive differences, var(diff(dy))/2.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

__all__ = [
    "FitError",
    "FitResult",
    "fit_growth",
    "fit_decay",
    "fit_relaxation",
    "statistical_inefficiency",
    "GrowthForm",
    "classify_growth",
]


class FitError(ValueError):
    """The data cannot constrain the fit; the message says why."""


@dataclass(frozen=True)
class FitResult:
    """A fitted model.

    ``params`` and ``errors`` map parameter names (``dy_sat``, ``tau``, and for the
    general form ``dy_0``) to values and one-sigma standard errors; ``cov`` is their
    covariance in the order of ``names``. ``n`` points over ``t_span`` (t0);
    ``reduced_chi2`` against the noise level ``noise``; ``r2`` the coefficient of
    determination; ``inefficiency`` the factor g applied to the covariance for
    correlated residuals (1 when ``sigma`` was given).
    """

    model: str
    names: tuple[str, ...]
    values: tuple[float, ...]
    cov: np.ndarray
    n: int
    t_span: float
    noise: float
    reduced_chi2: float
    r2: float
    inefficiency: float
    tau_symbol: str = "tau"

    def __post_init__(self):
        self.cov.setflags(write=False)

    @property
    def params(self) -> dict[str, float]:
        return dict(zip(self.names, self.values))

    @property
    def errors(self) -> dict[str, float]:
        return dict(zip(self.names, np.sqrt(np.diag(self.cov)).tolist()))

    @property
    def dof(self) -> int:
        return self.n - len(self.names)

    @property
    def dy_sat(self) -> float:
        return self.params["dy_sat"]

    @property
    def dy_sat_err(self) -> float:
        return self.errors["dy_sat"]

    @property
    def tau(self) -> float:
        return self.params["tau"]

    @property
    def tau_err(self) -> float:
        return self.errors["tau"]

    @property
    def dy_0(self) -> float:
        """Delta y at t = 0 in the model (0 for growth, 2 Delta y_sat for the paper's decay)."""
        return float(self.curve(np.array([0.0]))[0])

    def curve(self, t) -> np.ndarray:
        """The fitted Delta y at times t."""
        return _MODELS[self.model][0](np.asarray(t, dtype=float), *self.values)

    @property
    def label(self) -> str:
        e = self.errors
        return (
            f"{self.model} fit: $\\Delta y_{{sat}}$ = {_pm(self.dy_sat, e['dy_sat'])} $d$, "
            f"{self.tau_symbol} = {_pm(self.tau, e['tau'])} $t_0$"
        )

    def __str__(self) -> str:
        parts = [f"{k} = {_pm(v, self.errors[k])}" for k, v in self.params.items()]
        return (
            f"{self.model} fit of {self.n} points over {self.t_span:g} t0: "
            + ", ".join(parts)
            + f"; reduced chi^2 = {self.reduced_chi2:.3g} (noise {self.noise:.3g} d), "
            f"R^2 = {self.r2:.4f}, inefficiency g = {self.inefficiency:.3g}"
        )


def _pm(value: float, err: float) -> str:
    """value ± err with the error's two significant digits setting the precision."""
    if not (math.isfinite(err) and err > 0):
        return f"{value:.4g} ± {err:.2g}"
    digits = max(0, 1 - int(math.floor(math.log10(err))))
    if abs(value) >= 1e5 or digits > 6:
        return f"{value:.3g} ± {err:.2g}"
    return f"{value:.{digits}f} ± {err:.{digits}f}"


# ---- models ------------------------------------------------------------------------
def _growth(t, dy_sat, tau):
    return dy_sat * -np.expm1(-t / tau)


def _decay(t, dy_sat, tau):
    return dy_sat * (1.0 + np.exp(-t / tau))


def _relax(t, dy_sat, dy_0, tau):
    return dy_sat + (dy_0 - dy_sat) * np.exp(-t / tau)


_MODELS = {
    "growth": (_growth, ("dy_sat", "tau")),
    "decay": (_decay, ("dy_sat", "tau")),
    "relaxation": (_relax, ("dy_sat", "dy_0", "tau")),
}


# ---- statistics ----------------------------------------------------------------------
def statistical_inefficiency(x) -> float:
    """g = 1 + 2 sum_k rho_k of a series (>= 1), summed up to Sokal's window, the
    first M with M >= 5 tau_int(M); the variance of a mean of n correlated samples
    is g var / n."""
    x = np.asarray(x, dtype=float)
    n = len(x)
    if n < 4:
        return 1.0
    x = x - x.mean()
    var = float(np.dot(x, x)) / n
    if var == 0.0:
        return 1.0
    f = np.fft.rfft(x, 2 * n)
    acf = np.fft.irfft(f * np.conj(f))[:n] / (n * var)
    tau_int = 0.5
    for m in range(1, n):
        tau_int += acf[m]
        if m >= 5.0 * tau_int:
            break
    return max(1.0, float(2.0 * tau_int))


def _noise_from_differences(dy: np.ndarray) -> float:
    return float(np.std(np.diff(dy)) / math.sqrt(2.0))


# ---- input -----------------------------------------------------------------------------
def _as_arrays(t, dy, observable: str = "dy"):
    if observable not in ("dy", "dy_surface"):
        raise ValueError(
            f"observable = {observable!r} is invalid: must be 'dy' (centres of "
            "mass) or 'dy_surface' (free surfaces)"
        )
    if dy is None:
        if isinstance(t, (str, os.PathLike)):
            from ..io import read_series

            t = read_series(t)
        if hasattr(t, "t") and hasattr(t, observable):
            t, dy = t.t, getattr(t, observable)
        else:
            raise TypeError("give (t, dy) arrays, a TimeSeries, or the path of a run file")
    t = np.asarray(t, dtype=float)
    dy = np.asarray(dy, dtype=float)
    if t.ndim != 1 or dy.shape != t.shape:
        raise FitError(
            f"t and dy must be 1-D arrays of the same length, got shapes {t.shape} and {dy.shape}"
        )
    bad = ~(np.isfinite(t) & np.isfinite(dy))
    if np.any(bad):
        i = int(np.flatnonzero(bad)[0])
        raise FitError(
            f"{int(bad.sum())} non-finite value(s) in the data, first at index {i} "
            f"(t = {t[i]!r}, dy = {dy[i]!r})"
        )
    if np.any(t < 0):
        raise FitError(f"t must be time since the start of shaking (>= 0); min t = {t.min():g}")
    if len(t) > 1 and np.any(np.diff(t) <= 0):
        raise FitError("t must be strictly increasing")
    return t, dy


def _fit(
    model: str,
    t,
    dy,
    p0,
    *,
    sigma=None,
    max_tau_over_span: float = 1.0,
    min_points: int = 8,
    tau_symbol: str = "tau",
) -> FitResult:
    func, names = _MODELS[model]
    n = len(t)
    if n < max(min_points, len(names) + 2):
        raise FitError(
            f"{model} fit needs at least {max(min_points, len(names) + 2)} points, got {n}"
        )
    span = float(t[-1] - t[0])
    if np.ptp(dy) == 0.0:
        raise FitError(f"{model} fit: Delta y is constant ({dy[0]:g}); nothing to fit")
    if sigma is not None:
        sigma = np.broadcast_to(np.asarray(sigma, dtype=float), t.shape)
        if not np.all(np.isfinite(sigma) & (sigma > 0)):
            raise FitError("sigma must be finite and > 0")
    itau = names.index("tau")
    lower = [-np.inf] * len(names)
    upper = [np.inf] * len(names)
    # tau may not be shorter than a tenth of the smallest sampling step nor longer than a
    # hundred spans: beyond either end the exponential is a step or a straight line
    # and the optimiser would wander off along the degenerate direction.
    dt_min = float(np.min(np.diff(t)))
    lower[itau] = 0.1 * dt_min
    upper[itau] = 100.0 * span
    p0 = list(p0)
    p0[itau] = float(np.clip(p0[itau], 2 * lower[itau], 0.5 * upper[itau]))
    popt, pcov = _curve_fit_scaled(model, func, t, dy, p0, sigma, lower, upper, itau, span)
    resid = dy - func(t, *popt)
    g = 1.0 if sigma is not None else statistical_inefficiency(resid)
    pcov = pcov * g
    err = np.sqrt(np.diag(pcov)) if np.all(np.isfinite(pcov)) else np.full(len(names), np.inf)

    tau, tau_err = popt[itau], err[itau]
    if not np.all(np.isfinite(err)):
        raise FitError(
            f"{model} fit: the parameters are not constrained by the data "
            f"(singular covariance; tau = {tau:.4g} t0)"
        )
    if tau > max_tau_over_span * span:
        raise FitError(
            f"{model} fit: the run is too short: tau = {tau:.4g} t0 exceeds "
            f"{max_tau_over_span:g} x the span of the data ({span:.4g} t0), so the "
            "saturation is an extrapolation; run longer"
        )
    amplitude, amp_err = _amplitude(model, popt, pcov, names)
    if not abs(amplitude) > 2.0 * amp_err:
        what = {"growth": "no growth", "decay": "no decay", "relaxation": "no relaxation"}[model]
        hint = (
            "; the paper's decay form ties Delta y(0) to 2 Delta y_sat, so it cannot follow "
            "a decay to a plateau far from half the start: fit_relaxation frees the start"
            if model == "decay"
            else ""
        )
        raise FitError(
            f"{model} fit: {what}: the change of Delta y, {amplitude:.4g} ± "
            f"{amp_err:.2g} d, is within 2 standard errors of zero{hint}"
        )

    _check_tau_resolved(model, tau, tau_err, lower[itau], upper[itau], dt_min, span)
    noise = float(np.sqrt(np.mean(sigma**2))) if sigma is not None else _noise_from_differences(dy)
    w = sigma if sigma is not None else noise
    dof = n - len(names)
    chi2 = float(np.sum((resid / w) ** 2)) / dof if noise > 0 else float("inf")
    ss_tot = float(np.sum((dy - dy.mean()) ** 2))
    r2 = 1.0 - float(np.sum(resid**2)) / ss_tot
    return FitResult(
        model=model,
        names=names,
        values=tuple(float(v) for v in popt),
        cov=pcov,
        n=n,
        t_span=span,
        noise=noise,
        reduced_chi2=chi2,
        r2=r2,
        inefficiency=g,
        tau_symbol=tau_symbol,
    )


def _curve_fit_scaled(model, func, t, dy, p0, sigma, lower, upper, itau, span):
    """scipy's curve_fit on time scaled by the span (so the optimiser sees tau of order
    one), bounded; the parameters and their covariance back in t0."""
    from scipy.optimize import curve_fit

    scale = span
    ts = t / scale
    p0s = list(p0)
    p0s[itau] /= scale
    bounds = (
        lower[:itau] + [lower[itau] / scale] + lower[itau + 1 :],
        upper[:itau] + [upper[itau] / scale] + upper[itau + 1 :],
    )
    try:
        popt, pcov = curve_fit(
            func,
            ts,
            dy,
            p0=p0s,
            sigma=sigma,
            absolute_sigma=sigma is not None,
            bounds=bounds,
            method="trf",
            max_nfev=2000 * len(p0),
        )
    except (RuntimeError, ValueError) as exc:
        raise FitError(f"{model} fit did not converge: {exc}") from None
    popt = np.array(popt, dtype=float)
    popt[itau] *= scale
    jac = np.ones(len(p0))
    jac[itau] = scale
    return popt, np.asarray(pcov, dtype=float) * np.outer(jac, jac)


def _check_tau_resolved(model, tau, tau_err, lower, upper, dt_min, span) -> None:
    """A FitError where tau sits on a bound of the fit or is no larger than its error."""
    if tau >= 0.99 * upper:
        raise FitError(
            f"{model} fit: tau ran to the fit's upper bound ({upper:.4g} t0, 100 x "
            "the span of the data): it is not an estimate; the data show no "
            "saturation"
        )
    if tau <= 1.01 * lower or not (tau_err < tau):
        raise FitError(
            f"{model} fit: tau is not resolved: tau = {tau:.4g} ± {tau_err:.2g} t0 "
            f"with samples every {dt_min:.4g} t0 over {span:.4g} t0"
        )


def _amplitude(model, popt, pcov, names):
    """The total change of Delta y the model describes, with its standard error."""
    p = dict(zip(names, popt))
    if model == "relaxation":
        i, j = names.index("dy_sat"), names.index("dy_0")
        var = pcov[i, i] + pcov[j, j] - 2 * pcov[i, j]
        return p["dy_sat"] - p["dy_0"], math.sqrt(max(var, 0.0))
    i = names.index("dy_sat")
    return p["dy_sat"], math.sqrt(pcov[i, i])


def _tail_mean(t, dy, fraction=0.25):
    sel = t >= t[0] + (1 - fraction) * (t[-1] - t[0])
    return float(np.mean(dy[sel]))


def _tau_guess(t, dy, start, end):
    """Time at which Delta y has covered 1 - 1/e of the way from start to end."""
    if end == start:
        return (t[-1] - t[0]) / 3
    frac = (dy - start) / (end - start)
    hit = np.flatnonzero(frac >= 1 - math.exp(-1))
    return float(t[hit[0]] - t[0]) if len(hit) and t[hit[0]] > t[0] else (t[-1] - t[0]) / 3


def fit_growth(
    t, dy=None, *, sigma=None, max_tau_over_span: float = 1.0, observable: str = "dy"
) -> FitResult:
    """Fit Delta y(t) = Delta y_sat (1 - exp(-t/tau_1)) (paper, fig. 2a).

    ``t``, ``dy``: arrays (t in t0 since the start of shaking), or a TimeSeries or a
    run-file path as ``t`` alone. ``sigma``: known noise of dy (scalar or per point);
    by default it is estimated. ``observable``: with a TimeSeries or a run file, fit
    ``"dy"`` (centres of mass, default) or ``"dy_surface"`` (free surfaces). Raises
    FitError when the data cannot constrain the fit:
    fewer than 8 points, non-finite values, no significant growth, tau unresolved, or
    tau longer than ``max_tau_over_span`` times the span of the data (not saturated).
    """
    t, dy = _as_arrays(t, dy, observable)
    sat = _tail_mean(t, dy) if len(t) else 0.0
    return _fit(
        "growth",
        t,
        dy,
        [sat, _tau_guess(t, dy, 0.0, sat) if len(t) else 1.0],
        sigma=sigma,
        max_tau_over_span=max_tau_over_span,
        tau_symbol=r"$\tau_1$",
    )


def fit_decay(
    t, dy=None, *, sigma=None, max_tau_over_span: float = 1.0, observable: str = "dy"
) -> FitResult:
    """Fit the paper's decay form Delta y(t) = Delta y_sat (1 + exp(-t/tau_2)) (fig. 2b).

    The form starts at 2 Delta y_sat; for a start that is not twice the saturation use
    :func:`fit_relaxation`. Arguments and refusals as :func:`fit_growth` ("no decay"
    when Delta y_sat is not significant).
    """
    t, dy = _as_arrays(t, dy, observable)
    sat = _tail_mean(t, dy) if len(t) else 0.0
    return _fit(
        "decay",
        t,
        dy,
        [sat, _tau_guess(t, dy, 2 * sat, sat) if len(t) else 1.0],
        sigma=sigma,
        max_tau_over_span=max_tau_over_span,
        tau_symbol=r"$\tau_2$",
    )


def fit_relaxation(
    t, dy=None, *, sigma=None, max_tau_over_span: float = 1.0, observable: str = "dy"
) -> FitResult:
    """Fit Delta y(t) = Delta y_sat + (Delta y_0 - Delta y_sat) exp(-t/tau), start free.

    Arguments and refusals as :func:`fit_growth` ("no relaxation" when
    Delta y_sat - Delta y_0 is not significant).
    """
    t, dy = _as_arrays(t, dy, observable)
    if len(t) == 0:
        return _fit("relaxation", t, dy, [0.0, 0.0, 1.0], sigma=sigma)
    sat = _tail_mean(t, dy)
    start = float(np.mean(dy[: max(1, len(dy) // 20)]))
    return _fit(
        "relaxation",
        t,
        dy,
        [sat, start, _tau_guess(t, dy, start, sat)],
        sigma=sigma,
        max_tau_over_span=max_tau_over_span,
        tau_symbol=r"$\tau$",
    )


# ---- the form of a growth -------------------------------------------------------------
@dataclass(frozen=True)
class GrowthForm:
    """How a series grows (``classify_growth``). ``form``: "none" (the change over the
    data is within 2 standard errors of zero), "saturating" (c + a (1 - exp(-t/tau)))
    or "divergent" (c + a (exp(t/tau) - 1)), whichever leaves the smaller residual;
    ``rate`` = 1/tau (1/t0) with its error (NaN for "none"); ``change``: the late mean
    minus the early mean, with its correlation-corrected error; ``note``: why, in
    words (e.g. both forms near a straight line)."""

    form: str
    rate: float
    rate_err: float
    change: float
    change_err: float
    note: str = ""


def _saturating(t, c, a, tau):
    return c + a * -np.expm1(-t / tau)


def _divergent(t, c, a, tau):
    return c + a * np.expm1(t / tau)


def _window_mean(x) -> tuple[float, float]:
    g = statistical_inefficiency(x)
    return float(np.mean(x)), math.sqrt(g * float(np.var(x, ddof=1)) / len(x))


def classify_growth(t, y, *, window: float = 0.2) -> GrowthForm:
    """Does ``y(t)`` grow, and how? The change is the mean over the last ``window``
    fraction of the span minus the mean over the first (errors corrected for the
    correlation of samples, ``statistical_inefficiency``); within 2 standard errors of
    zero it is "none". Otherwise both three-parameter forms are fitted
    (``scipy.optimize.curve_fit``, tau bounded to [span/100, 100 span]) and the one
    with the smaller residual sum of squares is taken; its rate 1/tau carries the
    fit's error times sqrt(g) of the residuals. A tau at the bound of either form
    means the growth is not told apart from a straight line: the note says so."""
    from scipy.optimize import curve_fit

    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.ndim != 1 or y.shape != t.shape or len(t) < 10 or not np.all(np.isfinite(y)):
        raise FitError("classify_growth needs at least 10 finite samples of y(t)")
    span = float(t[-1] - t[0])
    early = t <= t[0] + window * span
    late = t >= t[-1] - window * span
    (e, ee), (lm, le) = _window_mean(y[early]), _window_mean(y[late])
    change, change_err = lm - e, math.hypot(ee, le)
    if not abs(change) > 2 * change_err:
        return GrowthForm("none", math.nan, math.nan, change, change_err, "no significant change")
    ts = (t - t[0]) / span
    best = None
    for name, func, tau0 in (("saturating", _saturating, 0.3), ("divergent", _divergent, 0.5)):
        a0 = change / (-math.expm1(-1 / tau0) if name == "saturating" else math.expm1(1 / tau0))
        try:
            popt, pcov = curve_fit(
                func,
                ts,
                y,
                p0=[e, a0, tau0],
                bounds=([-np.inf, -np.inf, 0.01], [np.inf, np.inf, 100.0]),
                method="trf",
                max_nfev=6000,
            )
        except (RuntimeError, ValueError):
            continue
        resid = y - func(ts, *popt)
        ssr = float(np.sum(resid**2))
        if best is None or ssr < best[1]:
            best = (name, ssr, popt, pcov, statistical_inefficiency(resid))
    if best is None:
        raise FitError("classify_growth: neither form converged")
    name, _, popt, pcov, g = best
    tau = popt[2] * span
    tau_err = math.sqrt(max(pcov[2, 2] * g, 0.0)) * span
    note = (
        "tau at the fit's bound: not told apart from a straight line"
        if popt[2] >= 99.0 or popt[2] <= 0.0101
        else ""
    )
    return GrowthForm(name, 1.0 / tau, tau_err / tau**2, change, change_err, note)
