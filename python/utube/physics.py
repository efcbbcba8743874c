"""Analytic results of the contact model (docs/model.md), and the explicit stability limit.

Units: d = g = m0 = 1, t0 = sqrt(d/g). The contact force's dashpot multiplies the
reduced mass, F_n = k_n delta - gamma_n m_r v_n, so the relative coordinate of a
colliding pair obeys  delta'' = -(k_n/m_r) delta - gamma_n delta'.  Its half period and
decay give the *true* collision time and normal restitution:

    t_col = pi / sqrt(k_n/m_r - gamma_n^2/4),    eps_n = exp(-gamma_n t_col / 2).

The paper writes the same formulas with the grain mass m in place of m_r; those are
kept as ``contact_time_paper`` / ``restitution_paper`` for comparison only (with
m_r = m/2 they give a t_col about sqrt(2) too long and a restitution too low).
"""

from __future__ import annotations

import math

__all__ = [
    "grain_mass",
    "reduced_mass",
    "contact_time",
    "restitution",
    "contact_time_paper",
    "restitution_paper",
    "OverdampedError",
    "stability_limit",
    "soft_wall_gamma_n",
    "PACKING_STIFFNESS_FACTOR",
]


class OverdampedError(ValueError):
    """gamma_n^2/4 >= k_n/m: the contact never rebounds, so t_col does not exist."""


def grain_mass(density: float, diameter: float = 1.0) -> float:
    """Mass of a disc of areal density rho and diameter d: m = rho pi d^2 / 4."""
    return density * math.pi * diameter**2 / 4.0


def reduced_mass(m_i: float, m_j: float) -> float:
    """m_r = m_i m_j / (m_i + m_j) (m0)."""
    return m_i * m_j / (m_i + m_j)


def _damped_frequency(kn: float, gamma_n: float, mass: float, label: str) -> float:
    if kn <= 0 or mass <= 0 or gamma_n < 0:
        raise ValueError(
            f"need k_n > 0, {label} > 0 and gamma_n >= 0 (got {kn}, {mass}, {gamma_n})"
        )
    w2 = kn / mass - gamma_n**2 / 4.0
    if w2 <= 0.0:
        raise OverdampedError(
            f"overdamped contact: gamma_n^2/4 = {gamma_n**2 / 4:.6g} >= k_n/{label} = "
            f"{kn / mass:.6g}; the grains never rebound, so there is no collision time "
            "(restitution 0)"
        )
    return math.sqrt(w2)


def contact_time(kn: float, gamma_n: float, m_r: float) -> float:
    """True duration of a binary contact: pi / sqrt(k_n/m_r - gamma_n^2/4), in t0."""
    return math.pi / _damped_frequency(kn, gamma_n, m_r, "m_r")


def restitution(kn: float, gamma_n: float, m_r: float) -> float:
    """True normal restitution of a binary contact: exp(-gamma_n t_col / 2)."""
    return math.exp(-gamma_n * contact_time(kn, gamma_n, m_r) / 2.0)


def contact_time_paper(kn: float, gamma_n: float, m: float) -> float:
    """The paper's t_col = pi / sqrt(k_n/m - gamma_n^2/4), with the grain mass m."""
    return math.pi / _damped_frequency(kn, gamma_n, m, "m")


def restitution_paper(kn: float, gamma_n: float, m: float) -> float:
    """The paper's eps_n = exp(-gamma_n t_col/2) with its t_col (grain mass m)."""
    return math.exp(-gamma_n * contact_time_paper(kn, gamma_n, m) / 2.0)


# In a packing a grain is held by several springs: the stiffest normal mode of a
# triangular lattice of equal discs (the densest 2D packing, six contacts) has
# omega^2 = 6 k_n/m = 3 k_n/m_r, against k_n/m_r for an isolated pair; the reduced-mass
# dashpot scales the same way. The stability limit of a bed is the pair limit with
# k_n and gamma_n (and gamma_s) scaled by this factor.
PACKING_STIFFNESS_FACTOR = 3.0


def _pair_limit_half_step(w2: float, gamma: float) -> float:
    # Kick-drift-kick with the dashpot on v(t+dt/2): the amplification matrix of
    # x'' = -w2 x - gamma x' has trace 2 - h^2 w2 - h gamma and determinant
    # 1 - h gamma, so |eigenvalues| < 1 iff h^2 w2 + 2 h gamma < 4.
    if w2 == 0.0:
        return 2.0 / gamma if gamma > 0 else math.inf
    return (-gamma + math.sqrt(gamma * gamma + 4.0 * w2)) / w2


def _spectral_radius_predicted(h: float, w2: float, gamma: float) -> float:
    import numpy as np

    # State (x_n, u_n = v_{n-1/2}, a_{n-1}); the dashpot sees u_n + h/2 a_{n-1}.
    # a_n = -w2 x_n - gamma (u_n + h/2 a_{n-1})
    row_a = np.array([-w2, -gamma, -gamma * h / 2.0])
    row_u = np.array([0.0, 1.0, 0.0]) + h * row_a  # u_{n+1} = u_n + h a_n
    row_x = np.array([1.0, 0.0, 0.0]) + h * row_u  # x_{n+1} = x_n + h u_{n+1}
    # a_n itself becomes the next state's a_{n-1}
    m = np.vstack([row_x, row_u, row_a])
    return float(max(abs(np.linalg.eigvals(m))))


def soft_wall_gamma_n(kn: float, e_w: float, m: float) -> float:
    """Normal dashpot rate (1/t0, multiplying the grain mass) of a soft wall that gives a
    disc of mass m the restitution e_w: for m x'' = -k_n x - gamma m x' the restitution
    is exp(-gamma t_c / 2) with t_c = pi / sqrt(k_n/m - gamma^2/4), so with L = -ln e_w,
    gamma = 2 L sqrt(k_n/m) / sqrt(pi^2 + L^2) (the engine's cpp/walls.hpp formula)."""
    if not (0 < e_w <= 1) or kn <= 0 or m <= 0:
        raise ValueError(f"need 0 < e_w <= 1, k_n > 0, m > 0 (got {e_w}, {kn}, {m})")
    L = -math.log(e_w)
    return 2.0 * L * math.sqrt(kn / m) / math.sqrt(math.pi**2 + L**2)


def stability_limit(
    kn: float,
    gamma_n: float,
    gamma_s: float,
    m_r: float,
    dashpot_velocity: str = "half_step",
    packing: bool = True,
    wall_w2: float = 0.0,
    wall_gamma: float = 0.0,
    wall_gamma_s: float = 0.0,
) -> float:
    """Largest stable dt (t0) of the explicit integrator for the contact law.

    The pair limit of the spring plus normal dashpot (exact for velocity Verlet with
    the chosen dashpot velocity) and of the tangential dashpot, with k_n and gamma_n
    scaled by PACKING_STIFFNESS_FACTOR when ``packing`` (a grain in a bed). A grain
    also pressed on a soft wall adds the wall's k_n/m (``wall_w2``, 1/t0^2) and its
    dashpot rates (``wall_gamma``, ``wall_gamma_s``, 1/t0) on top.
    """
    f = PACKING_STIFFNESS_FACTOR if packing else 1.0
    w2 = f * kn / m_r + wall_w2
    gam = f * gamma_n + wall_gamma
    if dashpot_velocity == "half_step":
        h_n = _pair_limit_half_step(w2, gam)
    elif dashpot_velocity == "predicted":
        lo, hi = 0.0, _pair_limit_half_step(w2, 0.0)  # never above the undamped limit
        if _spectral_radius_predicted(hi * (1 - 1e-12), w2, gam) <= 1.0:
            h_n = hi
        else:
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                if _spectral_radius_predicted(mid, w2, gam) <= 1.0 + 1e-12:
                    lo = mid
                else:
                    hi = mid
            h_n = lo
    else:
        raise ValueError(
            f"dashpot_velocity must be 'half_step' or 'predicted', got {dashpot_velocity!r}"
        )
    # Tangential viscous friction alone: u_{n+1} = (1 - h f gamma_s) u_n.
    gs = f * gamma_s + wall_gamma_s
    h_s = 2.0 / gs if gs > 0 else math.inf
    return min(h_n, h_s)
