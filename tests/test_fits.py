"""Fits recover known parameters from noisy synthetic data and refuse bad data."""

import numpy as np
import pytest

import utube
from utube import FitError, fit_decay, fit_growth, fit_relaxation
from utube.fits import statistical_inefficiency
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
