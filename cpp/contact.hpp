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
#include <type_traits>

#include "simd.hpp"

namespace utube {

struct ContactParams {
  double k_n = 20000.0;
  double gamma_n = 20.0;
  double gamma_s = 20.0;
  double mu = 0.5;
};

// Force on i from j for W pairs at once, in the precision of the pack R (simd::VD
// or simd::VF). dx, dy = r_i - r_j; dvx, dvy = v_i - v_j; gn_mr = gamma_n m_r and
// gs_mr = gamma_s m_r of each pair. Lanes outside `touch` (pairs not in contact)
// get exactly zero, whatever their inputs. Friction is a template switch so that a
// scene without it pays nothing per pair.
//
// Written branch-free so that every lane runs the same instructions, and with one
// inverse square root (for 1/r_ij). In 2D the tangential velocity is
// v_s = v_t t with t = (-n_y, n_x) and v_t = v_ij . t, so |v_s| = |v_t| and
// s = sign(v_t) t: the friction term of eq. 1 is exactly
//   -min(gamma_s m_r |v_t|, mu |F_n|) sign(v_t) t = -clamp(gamma_s m_r v_t, -mu|F_n|, mu|F_n|) t,
// which needs neither |v_s| nor a division, and is zero when v_s = 0.
//
// gap2 = d_ij^2 - r_ij^2, computed by the caller in double. In float the overlap is
// taken as gap2 / (d_ij + r_ij): d_ij - r_ij of two floats near 1 would keep only
// about 1e-7 d of the overlap (1e-4 of a typical 1e-3 d overlap), gap2 keeps float's
// relative precision of the overlap itself.
template <class R, bool Friction>
inline void contact_force(R k_n, R mu, R dx, R dy, R dvx, R dvy, R d_ij, R gap2, R gn_mr,
                          R gs_mr, simd::Mask touch, R& fx, R& fy) {
  using simd::fmadd;
  using simd::fnmadd;
  const R zero = simd::Real<R>::splat(0.0);
  const R r2 = fmadd(dx, dx, dy * dy);
  const R inv_r = simd::inv_sqrt(r2);
  const R r = r2 * inv_r;
  const R nx = dx * inv_r, ny = dy * inv_r;
  R overlap;
  if constexpr (std::is_same_v<typename simd::Real<R>::scalar, float>)
    overlap = gap2 / (d_ij + r);
  else
    overlap = d_ij - r;
  const R v_n = fmadd(dvx, nx, dvy * ny);
  const R f_n = fnmadd(gn_mr, v_n, k_n * overlap);
  R gx = f_n * nx, gy = f_n * ny;
  if constexpr (Friction) {
    const R v_t = fnmadd(dvx, ny, dvy * nx);  // v_ij . t
    const R cap = mu * simd::abs(f_n);
    const R f_t = simd::max(simd::min(gs_mr * v_t, cap), zero - cap);
    gx = fmadd(f_t, ny, gx);  // - f_t t
    gy = fnmadd(f_t, nx, gy);
  }
  fx = simd::select(touch, gx, zero);
  fy = simd::select(touch, gy, zero);
}

}  // namespace utube
