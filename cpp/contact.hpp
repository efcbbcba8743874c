// The grain-grain contact law (paper eq. 1), the one place where it is written.
//
// Units: lengths in d, masses in m0, times in t0 = sqrt(d/g); k_n in m0 g/d,
// gamma_n and gamma_s in 1/t0 (they multiply the reduced mass m_r), mu dimensionless.
//
//   F_ij = [k_n (d_ij - r_ij) - gamma_n m_r v_n] n - min(gamma_s m_r |v_s|, mu |F_n|) s
//
// Taken literally: the normal force may turn briefly attractive at the end of a
// damped contact, and the Coulomb cap uses |F_n|. With this reduced-mass dashpot the
// relative motion is x'' = -(k_n/m_r) x - gamma_n x', so the true collision time and
// restitution use k_n/m_r (see python/utube/physics.py).
#pragma once
#include <cmath>

namespace utube {

struct ContactParams {
  double k_n = 20000.0;
  double gamma_n = 20.0;
  double gamma_s = 20.0;
  double mu = 0.5;
};

// Force on i from j for a pair known to overlap (r2 < d_ij^2).
// dx, dy = r_i - r_j; dvx, dvy = v_i - v_j. Friction is a template switch so that a
// scene without it pays nothing per pair.
template <bool Friction>
inline void contact_force(const ContactParams& p, double dx, double dy, double dvx, double dvy,
                          double r2, double d_ij, double m_r, double& fx, double& fy) {
  const double r = std::sqrt(r2);
  const double inv_r = 1.0 / r;
  const double nx = dx * inv_r, ny = dy * inv_r;
  const double v_n = dvx * nx + dvy * ny;
  const double f_n = p.k_n * (d_ij - r) - p.gamma_n * m_r * v_n;
  fx = f_n * nx;
  fy = f_n * ny;
  if constexpr (Friction) {
    const double vsx = dvx - v_n * nx, vsy = dvy - v_n * ny;
    const double v_s2 = vsx * vsx + vsy * vsy;
    if (v_s2 > 0.0) {
      const double v_s = std::sqrt(v_s2);
      const double f_t = std::fmin(p.gamma_s * m_r * v_s, p.mu * std::fabs(f_n));
      const double scale = f_t / v_s;
      fx -= scale * vsx;
      fy -= scale * vsy;
    }
  }
}

}  // namespace utube
