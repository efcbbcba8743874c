"""The analytic helpers and the stability limit."""

import math

import numpy as np
import pytest

import utube
from utube import physics


def test_contact_time_and_restitution_reduced_mass():
    m_r = 0.5
    assert utube.contact_time(20000, 0.0, m_r) == pytest.approx(math.pi / 200.0)
    tc = math.pi / math.sqrt(40000 - 100)
    assert utube.contact_time(20000, 20, m_r) == pytest.approx(tc)
    assert utube.restitution(20000, 20, m_r) == pytest.approx(math.exp(-10 * tc))
    assert utube.restitution(20000, 0.0, m_r) == 1.0


def test_paper_form_uses_the_grain_mass():
    m = 1.0
    assert utube.contact_time_paper(20000, 20, m) == pytest.approx(utube.contact_time(20000, 20, m))
    assert utube.contact_time_paper(20000, 20, m) > utube.contact_time(20000, 20, m / 2)


def test_overdamped_is_a_clear_error():
    with pytest.raises(utube.OverdampedError, match="overdamped"):
        utube.contact_time(7989, 1974, 1.25)
    with pytest.raises(utube.OverdampedError, match="no collision time"):
        utube.restitution(7989, 1974, 1.25)


def test_half_step_limit_matches_the_amplification_matrix():
    """Closed form h^2 w^2 + 2 h gamma < 4 against the spectral radius of the KDK map."""
    for w2, gam in [(40000.0, 0.0), (40000.0, 20.0), (1.6e6, 1974.0), (6391.0, 1974.0)]:
        h = physics._pair_limit_half_step(w2, gam)

        def rho(hh, w2=w2, gam=gam):
            m = np.array([[1 - hh * hh * w2, hh * (1 - hh * gam)], [-hh * w2, 1 - hh * gam]])
            return max(abs(np.linalg.eigvals(m)))

        assert rho(0.99 * h) <= 1.0 + 1e-12
        assert rho(1.01 * h) > 1.0


def test_stability_limit_is_the_closed_form_and_refuses_past_it():
    """docs/model.md, "Stability limit": the pair limit of the half-step scheme,
    h^2 w^2 + 2 h gamma = 4, and h gamma_s < 2, with k_n, gamma_n and gamma_s scaled by
    the packing factor 3, for the lightest pair. Solved here for the paper's grains
    (w^2 = 3 k_n / m_r, gamma = 3 gamma_n): 5.29e-3 t0, to round-off."""
    scene = utube.scenes.paper("fig2a")
    limit = scene.stability_limit
    m_r = physics.grain_mass(scene.grains.density) / 2
    w2, gam = 3 * scene.contact.k_n / m_r, 3 * scene.contact.gamma_n
    closed = min((-gam + math.sqrt(gam**2 + 4 * w2)) / w2, 2 / (3 * scene.contact.gamma_s))
    assert limit == pytest.approx(closed, rel=1e-12)
    assert limit == pytest.approx(5.289e-3, abs=1e-6)
    with pytest.raises(utube.SceneError, match=r"integrator.dt .*stability limit") as exc:
        scene.replace(integrator={"dt": 1.2 * limit})
    assert f"{limit:.6g}" in str(exc.value)
