"""Fits recover known parameters from noisy synthetic data and refuse bad data."""

import numpy as np
import pytest

import utube
from utube import FitError, fit_decay, fit_growth, fit_relaxation
from utube.analysis.fits import statistical_inefficiency
from utube.series import TimeSeries

T = np.arange(0.0, 30000.0, 10.0)


def _within(res, truth, k=3.0):
    for name, true in truth.items():
        est, err = res.params[name], res.errors[name]
        assert np.isfinite(err) and err > 0, (name, err)
        assert abs(est - true) < k * err, f"{name}: {est} vs true {true} (sigma {err})"


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_growth_recovers_parameters(seed):
    rng = np.random.default_rng(seed)
    dy = 11.0 * (1 - np.exp(-T / 8000.0)) + rng.normal(0, 1.0, T.size)
    res = fit_growth(T, dy)
    _within(res, {"dy_sat": 11.0, "tau": 8000.0})
    assert res.model == "growth" and res.n == T.size and res.dof == T.size - 2
    assert 0.8 < res.reduced_chi2 < 1.2
    assert 0.0 < res.r2 < 1.0
    assert abs(res.noise - 1.0) < 0.1
    assert r"$\Delta y_{sat}$" in res.label and r"$\tau_1$" in res.label  # mathtext
    np.testing.assert_allclose(res.curve(np.array([0.0, 1e9])), [0.0, res.dy_sat], atol=1e-12)


def test_growth_negative_arm_keeps_sign():
    rng = np.random.default_rng(3)
    dy = -9.0 * (1 - np.exp(-T / 5000.0)) + rng.normal(0, 0.5, T.size)
    res = fit_growth(T, dy)
    _within(res, {"dy_sat": -9.0, "tau": 5000.0})


@pytest.mark.parametrize("seed", [0, 1])
def test_decay_recovers_parameters(seed):
    rng = np.random.default_rng(10 + seed)
    dy = 10.43 * (1 + np.exp(-T / 1000.0)) + rng.normal(0, 1.0, T.size)
    res = fit_decay(T, dy)
    _within(res, {"dy_sat": 10.43, "tau": 1000.0})
    assert res.dy_0 == pytest.approx(2 * res.dy_sat)
    assert r"$\tau_2$" in res.label


@pytest.mark.parametrize("seed", [0, 1])
def test_relaxation_recovers_parameters(seed):
    rng = np.random.default_rng(20 + seed)
    dy = 11.0 + (20.86 - 11.0) * np.exp(-T / 1500.0) + rng.normal(0, 1.0, T.size)
    res = fit_relaxation(T, dy)
    _within(res, {"dy_sat": 11.0, "dy_0": 20.86, "tau": 1500.0})
    assert res.names == ("dy_sat", "dy_0", "tau")
    assert res.cov.shape == (3, 3)


def test_correlated_noise_errors_are_inflated_and_honest():
    """AR(1) noise with correlation time ~20 samples: the naive curve_fit errors
    would be ~6x too small; over many realisations the stated errors must cover
    the truth at about the nominal rate."""
    rng = np.random.default_rng(7)
    t = np.arange(0.0, 20000.0, 10.0)
    phi = 0.95
    pulls = []
    for _ in range(40):
        e = np.empty(t.size)
        e[0] = rng.normal()
        for i in range(1, t.size):
            e[i] = phi * e[i - 1] + np.sqrt(1 - phi**2) * rng.normal()
        res = fit_growth(t, 11.0 * (1 - np.exp(-t / 4000.0)) + e)
        assert res.inefficiency > 10
        pulls.append((res.dy_sat - 11.0) / res.dy_sat_err)
    pulls = np.array(pulls)
    assert np.mean(np.abs(pulls) < 2) > 0.8
    # Two-sided: honest errors give pulls of unit spread (measured over 400
    # realisations: std 1.16, the Sokal window leaving g a little short); over 40
    # the standard deviation scatters by 1/sqrt(80) = 11 %, so [0.7, 1.6] holds it with
    # a 3-sigma margin and fails errors inflated by 1.7x or more (or not inflated: 6x
    # too small) as it fails errors too small.
    assert 0.7 < np.std(pulls) < 1.6
    assert abs(np.mean(pulls)) < 3 * 1.2 / np.sqrt(len(pulls))


def test_statistical_inefficiency_white_and_correlated():
    rng = np.random.default_rng(0)
    g = statistical_inefficiency(rng.normal(size=5000))
    assert type(g) is float and g < 1.2
    x = np.convolve(rng.normal(size=6000), np.ones(10) / 10, mode="valid")
    # A 10-point moving average has rho_k = 1 - k/10, so g = 1 + 2 * 4.5 = 10; the
    # estimator's relative scatter at this length is about 15 %.
    assert 7 < statistical_inefficiency(x) < 13


def test_known_sigma_uses_absolute_errors():
    rng = np.random.default_rng(5)
    dy = 11.0 * (1 - np.exp(-T / 8000.0)) + rng.normal(0, 2.0, T.size)
    res = fit_growth(T, dy, sigma=2.0)
    _within(res, {"dy_sat": 11.0, "tau": 8000.0})
    assert res.inefficiency == 1.0
    assert res.noise == 2.0
    assert 0.85 < res.reduced_chi2 < 1.15


def test_accepts_time_series():
    rng = np.random.default_rng(1)
    dy = 11.0 * (1 - np.exp(-T / 8000.0)) + rng.normal(0, 1.0, T.size)
    n = np.zeros(T.size, dtype=np.int64)
    series = TimeSeries(t=T, dy=dy, n_left=n, n_right=n, kinetic_energy=np.zeros(T.size))
    a, b = utube.fit_growth(series), utube.fit_growth(T, dy)
    assert a.values == b.values


def test_refuses_too_few_points():
    with pytest.raises(FitError, match="at least"):
        fit_growth(T[:5], 11.0 * (1 - np.exp(-T[:5] / 20.0)))


def test_refuses_non_finite():
    dy = 11.0 * (1 - np.exp(-T / 8000.0))
    dy[17] = np.nan
    with pytest.raises(FitError, match="non-finite.*index 17"):
        fit_growth(T, dy)
    with pytest.raises(FitError, match="non-finite"):
        fit_decay(np.where(T == 30.0, np.inf, T), dy)


def test_refuses_too_short_run():
    """Growth with tau = 1e4 seen over 2000 t0 is a straight line: no saturation."""
    rng = np.random.default_rng(2)
    t = np.arange(0.0, 2000.0, 10.0)
    dy = 11.0 * (1 - np.exp(-t / 1e4)) + rng.normal(0, 0.1, t.size)
    with pytest.raises(FitError, match="too short"):
        fit_growth(t, dy)


def test_refuses_no_growth_and_no_decay():
    rng = np.random.default_rng(4)
    noise = rng.normal(0, 1.0, T.size)
    with pytest.raises(FitError, match="no growth"):
        fit_growth(T, noise)
    with pytest.raises(FitError, match="no decay"):
        fit_decay(T, noise)
    with pytest.raises(FitError, match="no relaxation"):
        fit_relaxation(T, 5.0 + noise)
    with pytest.raises(FitError, match="constant"):
        fit_growth(T, np.full(T.size, 3.0))


def test_refuses_bad_shapes_and_times():
    with pytest.raises(FitError, match="same length"):
        fit_growth(T, T[:-1])
    with pytest.raises(FitError, match="increasing"):
        fit_growth(T[::-1], T)
    with pytest.raises(FitError, match=">= 0"):
        fit_growth(T - 100.0, T)
    assert issubclass(FitError, ValueError)


def test_classify_growth_tells_the_three_forms_apart():
    """A saturating growth, a divergent one and pure noise, each 400 samples with white
    noise of 0.1: the forms come out as made, the rate within 3 of its errors of 1/tau
    (and within 15 %: 400 points resolve tau to a few %), and noise is "none"."""
    from utube.analysis import classify_growth

    rng = np.random.default_rng(7)
    t = np.linspace(0.0, 4000.0, 400)
    noise = 0.1 * rng.standard_normal(t.size)
    sat = classify_growth(t, 0.5 + 4.0 * -np.expm1(-t / 800.0) + noise)
    assert sat.form == "saturating"
    assert abs(sat.rate - 1 / 800.0) < 3 * sat.rate_err and sat.rate == pytest.approx(
        1 / 800, rel=0.15
    )
    div = classify_growth(t, 0.5 + 0.2 * np.expm1(t / 1500.0) + noise)
    assert div.form == "divergent"
    assert abs(div.rate - 1 / 1500.0) < 3 * div.rate_err and div.rate == pytest.approx(
        1 / 1500, rel=0.15
    )
    flat = classify_growth(t, 0.5 + noise)
    assert flat.form == "none" and np.isnan(flat.rate)
    assert abs(flat.change) < 2 * flat.change_err
    with pytest.raises(utube.FitError, match="at least 10"):
        classify_growth(t[:5], noise[:5])


# ---- the details the mutation check found unpinned (docs/testing.md) -----------------------
def _growth_data(t=T, noise=1.0, seed=5, sat=11.0, tau=8000.0):
    return sat * (1 - np.exp(-t / tau)) + np.random.default_rng(seed).normal(0, noise, t.size)


def test_fit_statistics_are_their_definitions():
    """noise, reduced chi^2, R^2 and the errors, recomputed from the fitted curve as the
    module docstring defines them (unknown noise: from successive differences; known:
    the rms of sigma)."""
    dy = _growth_data()
    res = fit_growth(T, dy)
    resid = dy - res.curve(T)
    noise = np.std(np.diff(dy)) / np.sqrt(2)
    assert res.noise == pytest.approx(noise, rel=1e-12)
    assert res.reduced_chi2 == pytest.approx(np.sum((resid / noise) ** 2) / (T.size - 2), rel=1e-12)
    assert res.r2 == pytest.approx(1 - np.sum(resid**2) / np.sum((dy - dy.mean()) ** 2), rel=1e-12)
    assert res.tau_err == res.errors["tau"] and res.dy_sat_err == res.errors["dy_sat"]
    sigma = np.linspace(2.0, 4.0, T.size)
    known = fit_growth(T, dy, sigma=sigma)
    assert known.noise == pytest.approx(np.sqrt(np.mean(sigma**2)), rel=1e-12)
    resid = dy - known.curve(T)
    assert known.reduced_chi2 == pytest.approx(
        np.sum((resid / sigma) ** 2) / (T.size - 2), rel=1e-12
    )


def _inefficiency_by_definition(x):
    """g = 1 + 2 sum_k rho_k up to Sokal's window, with rho_k from direct sums (not an
    FFT): the docstring's definition."""
    x = np.asarray(x, dtype=float)
    n = len(x)
    if n < 4:
        return 1.0
    x = x - x.mean()
    var = x @ x / n
    if var == 0:
        return 1.0
    tau = 0.5
    for m in range(1, n):
        tau += (x[:-m] @ x[m:]) / (n * var)
        if m >= 5 * tau:
            break
    return max(1.0, 2 * tau)


def test_statistical_inefficiency_is_its_definition():
    rng = np.random.default_rng(8)
    ar = np.zeros(3000)
    for i in range(1, ar.size):
        ar[i] = 0.9 * ar[i - 1] + rng.normal()
    series = {
        "AR(1), phi = 0.9": ar,
        "AR(1) offset by 100": ar + 100.0,
        "white noise, offset": rng.normal(size=500) - 50.0,
        "a ramp": np.arange(200.0),
        "anti-correlated": np.tile([1.0, -1.0], 100) + 0.1 * rng.normal(size=200),
        "four points": np.array([1.0, 2.0, 0.0, 5.0]),
    }
    for name, x in series.items():
        assert statistical_inefficiency(x) == pytest.approx(
            _inefficiency_by_definition(x), rel=1e-9
        ), name
    assert 15 < statistical_inefficiency(ar) < 24  # (1 + phi) / (1 - phi) = 19
    assert statistical_inefficiency(np.full(50, 3.0)) == 1.0  # constant: no correlation
    assert statistical_inefficiency([1.0, 5.0, 2.0]) == 1.0  # too short to say


def test_input_checks_name_what_is_wrong():
    for t, dy in ((np.ones((10, 2)), np.ones((10, 2))), (5.0, 5.0), (T, np.ones(T.size + 1))):
        with pytest.raises(FitError, match="1-D arrays of the same length"):
            fit_growth(t, dy)
    repeated = T.copy()
    repeated[5] = repeated[4]
    with pytest.raises(FitError, match="strictly increasing"):
        fit_growth(repeated, _growth_data())
    with pytest.raises(FitError, match=r">= 0\); min t = -0.5"):
        fit_growth(T - 0.5, _growth_data())

    class OnlyT:  # has t but not the observable
        t = T

    with pytest.raises(TypeError, match=r"give \(t, dy\) arrays, a TimeSeries"):
        fit_growth(OnlyT())
    dy = _growth_data()
    dy[[17, 40]] = np.nan
    with pytest.raises(FitError, match=r"2 non-finite value\(s\) in the data, first at index 17"):
        fit_growth(T, dy)
    for sigma in (0.0, -1.0, np.nan):
        with pytest.raises(FitError, match="sigma must be finite and > 0"):
            fit_growth(T, _growth_data(), sigma=sigma)


def test_eight_points_is_the_least_and_tau_may_reach_the_span():
    """Defaults: 8 points at least; tau up to 1 x the span of the data (then "too
    short"), which max_tau_over_span widens."""
    t = np.arange(8.0)
    dy = 11.0 * (1 - np.exp(-t / 2.0)) + np.random.default_rng(1).normal(0, 0.01, 8)
    assert fit_growth(t, dy).n == 8
    with pytest.raises(FitError, match="needs at least 8 points, got 7"):
        fit_growth(t[:7], dy[:7])
    t = np.arange(0.0, 3000.0, 10.0)
    dy = 11.0 * (1 - np.exp(-t / 4500.0)) + np.random.default_rng(2).normal(0, 0.01, t.size)
    with pytest.raises(FitError, match=r"too short: tau = 4[45]\d\d t0 exceeds 1 x the span"):
        fit_growth(t, dy)
    assert fit_growth(t, dy, max_tau_over_span=2.0).tau == pytest.approx(4500.0, rel=0.05)


def test_every_fit_takes_the_span_limit_and_keyword_arguments():
    """fit_decay and fit_relaxation refuse a tau of 1.5 spans by default and keep it with
    max_tau_over_span = 2, as fit_growth does; t and dy may be named, sigma and the
    rest must be."""
    t = np.arange(0.0, 3000.0, 10.0)
    decay = 5.0 * (1 + np.exp(-t / 4500.0))
    relax = 11.0 + 9.0 * np.exp(-t / 4500.0)
    for fit, dy in ((fit_decay, decay), (fit_relaxation, relax)):
        with pytest.raises(FitError, match="too short"):
            fit(t, dy, sigma=0.01)
        res = fit(t=t, dy=dy, sigma=0.01, max_tau_over_span=2.0)
        assert res.tau == pytest.approx(4500.0, rel=1e-6)
    assert (
        res.label.startswith(r"relaxation fit: $\Delta y_{sat}$ = 11.0")
        and r"$\tau$ = " in res.label
    )
    for fit in (fit_growth, fit_decay, fit_relaxation):
        with pytest.raises(TypeError):
            fit(t, relax, 0.01)  # sigma is keyword-only


def test_the_span_is_the_data_s_own_when_it_starts_late():
    t = np.arange(5000.0, 7000.0, 10.0)
    dy = 11.0 * (1 - np.exp(-t / 1e4)) + np.random.default_rng(2).normal(0, 0.1, t.size)
    with pytest.raises(FitError, match=r"the span of the data \(1990 t0\)"):
        fit_growth(t, dy)


def test_tau_at_either_bound_is_refused():
    """A jump at the first sample drives tau to its lower bound (a tenth of a sampling
    step, 1 t0 here): "not resolved"; a straight line with the span limit lifted drives
    it to its upper bound, 100 spans: "not an estimate"."""
    step = np.where(T > 0, 11.0, 0.0)
    with pytest.raises(FitError, match=r"tau is not resolved: tau = 1 ± .* samples every 10 t0"):
        fit_growth(T, step)
    # ... while a resolved tau just above that bound (1.6 t0, from the noise) is kept
    noisy = step + np.random.default_rng(3).normal(0, 0.01, T.size)
    assert 1.2 < fit_growth(T, noisy).tau < 2.0
    line = 1e-3 * T + np.random.default_rng(4).normal(0, 0.01, T.size)
    with pytest.raises(FitError, match=r"upper bound \(2\.999e\+06 t0, 100 x the span"):
        fit_growth(T, line, max_tau_over_span=1e6)


def test_the_change_must_exceed_two_standard_errors():
    """With a known sigma the errors scale with it exactly, so the same noiseless curve
    can be fitted at any significance. At 1.9 standard errors of the change it is refused
    ("no growth", "no relaxation", with that error in the message); at 2.1 it passes that
    test and is refused by the next, its tau being unresolved at such noise. For the
    relaxation the change is Delta y_sat - Delta y_0, whose error includes their
    covariance: with tau a third of the span it is half the variance (an error without
    it, or with it counted 1.5 times, is 22 % larger or 29 % smaller and moves the
    refusals)."""
    clean = 11.0 * (1 - np.exp(-T / 8000.0))
    unit = fit_growth(T, clean, sigma=1.0).dy_sat_err
    with pytest.raises(FitError, match="no growth: the change of Delta y, 11 ± 5.8 d"):
        fit_growth(T, clean, sigma=11.0 / (1.9 * unit))
    with pytest.raises(FitError, match="tau is not resolved"):
        fit_growth(T, clean, sigma=11.0 / (2.1 * unit))
    relax = 11.0 + 0.9 * np.exp(-T / 10000.0)
    cov = fit_relaxation(T, relax, sigma=1.0).cov
    change_err = np.sqrt(cov[0, 0] + cov[1, 1] - 2 * cov[0, 1])
    assert cov[0, 1] / change_err**2 > 0.4  # strongly correlated
    with pytest.raises(FitError, match="no relaxation: the change of Delta y, -0.9 ± 0.47 d"):
        fit_relaxation(T, relax, sigma=0.9 / (1.9 * change_err))
    with pytest.raises(FitError, match="tau is not resolved"):
        fit_relaxation(T, relax, sigma=0.9 / (2.1 * change_err))


def test_only_the_decay_refusal_points_to_the_relaxation_fit():
    noise = np.random.default_rng(4).normal(0, 1.0, T.size)
    with pytest.raises(FitError, match="fit_relaxation frees the start"):
        fit_decay(T, noise)
    with pytest.raises(FitError) as exc:
        fit_growth(T, noise)
    assert "fit_relaxation" not in str(exc.value)


def test_labels_and_summaries_print_value_and_error_to_the_error_s_digits():
    """value ± error with two significant digits of the error setting the precision;
    large values or tiny errors in %g; a zero or infinite error as it is."""
    from utube.analysis.fits import FitResult

    def result(values, errors):
        return FitResult(
            model="growth",
            names=("dy_sat", "tau"),
            values=values,
            cov=np.diag(np.square(errors)),
            n=100,
            t_span=1000.0,
            noise=1.0,
            reduced_chi2=1.05,
            r2=0.98,
            inefficiency=2.0,
            tau_symbol=r"$\tau_1$",
        )

    res = result((11.234, 8012.3), (0.0567, 123.4))
    with pytest.raises(AttributeError):  # frozen, its covariance read-only
        res.n = 3
    with pytest.raises(ValueError, match="read-only"):
        res.cov[0, 0] = 1.0
    assert res.label == (
        r"growth fit: $\Delta y_{sat}$ = 11.234 ± 0.057 $d$, $\tau_1$ = 8012 ± 123 $t_0$"
    )
    assert str(res) == (
        "growth fit of 100 points over 1000 t0: dy_sat = 11.234 ± 0.057, tau = 8012 ± 123; "
        "reduced chi^2 = 1.05 (noise 1 d), R^2 = 0.9800, inefficiency g = 2"
    )
    cases = {
        (2.5e5, 1e3): "2.5e+05 ± 1e+03",  # a large value: %g
        (1.0, 1e-5): "1.000000 ± 0.000010",  # six digits: fixed
        (1.0, 1e-6): "1 ± 1e-06",  # seven: %g
        (1.0, 1e-7): "1 ± 1e-07",
        (3.0, 0.0): "3 ± 0",  # an error that is not positive: as it is
        (3.0, np.inf): "3 ± inf",
        (-0.5, 0.25): "-0.50 ± 0.25",
    }
    for (value, err), text in cases.items():
        assert f"= {text} $d$" in result((value, 10.0), (err, 1.0)).label, (value, err)
