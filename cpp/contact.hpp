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

// What the dashpots multiply: the pair's reduced mass m_r (eq. 1) or the grain mass
// (the mass in the paper's own t_col and eps_n formulas); for unequal grains "grain"
// takes the harmonic mean 2 m_r (= m for equal grains), so that F_ji = -F_ij.
enum class DashpotMass : int { Reduced = 0, Grain = 1 };

struct ContactParams {
  double k_n, gamma_n, gamma_s, mu;
  DashpotMass dashpot_mass;
  // gamma_n and gamma_s multiply dashpot_factor * m_r: 1 (reduced) or 2 (grain).
  double dashpot_factor() const { return dashpot_mass == DashpotMass::Grain ? 2.0 : 1.0; }
};

UTUBE_ARCH_BEGIN

// Force on i from j for W pairs at once, in the precision of the pack R (simd::VD
// or simd::VF). dx, dy = r_i - r_j; dvx, dvy = v_i - v_j; gn_mr = gamma_n m_r and
// gs_mr = gamma_s m_r of each pair. Lanes outside `touch` (pairs not in contact)
// get exactly zero, whatever their inputs. Friction is a template switch so that a
// scene without it pays nothing per pair.
//
// Written branch-free so that every lane runs the same instructions, with r_ij and
// 1/r_ij from one simd::root_and_inverse. In 2D the tangential velocity is
// v_s = v_t t with t = (-n_y, n_x) and v_t = v_ij . t, so |v_s| = |v_t| and
// s = sign(v_t) t: the friction term of eq. 1 is exactly
//   -min(gamma_s m_r |v_t|, mu |F_n|) sign(v_t) t = -clamp(gamma_s m_r v_t, -mu|F_n|, mu|F_n|) t,
// which needs neither |v_s| nor a division, and is zero when v_s = 0.
//
// gap2 = d_ij^2 - r_ij^2, computed by the caller in double. In float the overlap is
// taken as gap2 / (d_ij + r_ij): d_ij - r_ij of two floats near 1 would keep only
// about 1e-7 d of the overlap (1e-4 of a typical 1e-3 d overlap), gap2 keeps float's
// relative precision of the overlap itself.
// Eq. 1 for a contact whose geometry is known: unit normal (nx, ny) from the partner
// to the grain, overlap, relative velocity (dvx, dvy) = v_i - v_partner; gn_m and gs_m
// are gamma_n and gamma_s times the mass the dashpots multiply. Written once over R (a
// pack or one double) for grain pairs and for soft walls (walls.hpp, the wall as an
// infinitely heavy partner). Returns the force on the grain in (gx, gy).
// With Spin (grains.rotation), ``spin`` is the contact point's own tangential speed
// from the rotations (subtracted from v_t), and f_t returns the tangential force's size:
// the force on the grain is -f_t t, its torque l f_t for a lever arm l.
template <class R, bool Friction, bool Spin = false>
inline void eq1_force(R k_n, R mu, R nx, R ny, R overlap, R dvx, R dvy, R gn_m, R gs_m, R& gx,
                      R& gy, R spin = R{}, R* f_t_out = nullptr) {
  using simd::fmadd;
  using simd::fnmadd;
  const R v_n = fmadd(dvx, nx, dvy * ny);
  const R f_n = fnmadd(gn_m, v_n, k_n * overlap);
  gx = f_n * nx;
  gy = f_n * ny;
  if constexpr (Friction) {
    R v_t = fnmadd(dvx, ny, dvy * nx);  // v_ij . t
    if constexpr (Spin) v_t = v_t - spin;
    const R cap = mu * simd::abs(f_n);
    const R f_t = simd::max(simd::min(gs_m * v_t, cap), simd::Real<R>::splat(0.0) - cap);
    gx = fmadd(f_t, ny, gx);  // - f_t t
    gy = fnmadd(f_t, nx, gy);
    if constexpr (Spin) *f_t_out = f_t;
  }
}

template <class R, bool Friction>
inline void contact_force(R k_n, R mu, R dx, R dy, R dvx, R dvy, R d_ij, R gap2, R gn_mr, R gs_mr,
                          simd::Lanes touch, R& fx, R& fy) {
  using simd::fmadd;
  const R zero = simd::Real<R>::splat(0.0);
  const R r2 = fmadd(dx, dx, dy * dy);
  R r, inv_r;
  simd::root_and_inverse(r2, r, inv_r);
  const R nx = dx * inv_r, ny = dy * inv_r;
  R overlap;
  if constexpr (std::is_same_v<typename simd::Real<R>::scalar, float>)
    overlap = gap2 / (d_ij + r);
  else
    overlap = d_ij - r;
  R gx, gy;
  eq1_force<R, Friction>(k_n, mu, nx, ny, overlap, dvx, dvy, gn_mr, gs_mr, gx, gy);
  fx = simd::select(touch, gx, zero);
  fy = simd::select(touch, gy, zero);
}

// Eq. 1 for rotating grains (grains.rotation = true; double precision, friction on):
// the tangential relative velocity at the contact point is
//   v_t = (v_i - v_j) . t - (l_i w_i + l_j w_j),  t = (-n_y, n_x),
// with lever arms l_i = r_ij r_i / d_ij and l_j = r_ij r_j / d_ij (the contact point
// splits the centres' distance in the ratio of the radii, so l_i + l_j = r_ij and the
// pair's torques conserve angular momentum exactly). The torques on i and j are l_i f_t
// and l_j f_t (both with the same sign: a force -f_t t at i's contact point, +f_t t at
// j's). Lanes outside `touch` give exactly zero.
inline void contact_force_spin(simd::VD k_n, simd::VD mu, simd::VD dx, simd::VD dy, simd::VD dvx,
                               simd::VD dvy, simd::VD d_ij, simd::VD gn_mr, simd::VD gs_mr,
                               simd::VD r_i, simd::VD r_j, simd::VD w_i, simd::VD w_j,
                               simd::Mask touch, simd::VD& fx, simd::VD& fy, simd::VD& t_i,
                               simd::VD& t_j) {
  using simd::fmadd;
  using VD = simd::VD;
  const VD zero = simd::broadcast(0.0);
  const VD r2 = fmadd(dx, dx, dy * dy);
  VD r, inv_r;
  simd::root_and_inverse(r2, r, inv_r);
  const VD nx = dx * inv_r, ny = dy * inv_r;
  const VD scale = r / d_ij;
  const VD l_i = r_i * scale, l_j = r_j * scale;
  const VD spin = fmadd(l_i, w_i, l_j * w_j);
  VD gx, gy, f_t = zero;
  eq1_force<VD, true, true>(k_n, mu, nx, ny, d_ij - r, dvx, dvy, gn_mr, gs_mr, gx, gy, spin, &f_t);
  fx = simd::select(touch, gx, zero);
  fy = simd::select(touch, gy, zero);
  t_i = simd::select(touch, l_i * f_t, zero);
  t_j = simd::select(touch, l_j * f_t, zero);
}

UTUBE_ARCH_END
}  // namespace utube
