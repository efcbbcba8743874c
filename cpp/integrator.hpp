// The kernels of one time step, for one pack of grains (simd.hpp): the pair pass
// (forces) and the velocity Verlet update, over the blocks of W consecutive grains
// of the neighbour list (W = P: 8 on avx512, 4 on avx2, 1 on the portable path; see
// neighbour.hpp for the layout). simulation.hpp strings them into the time loop.
//
// Velocity Verlet in kick-drift-kick form, with the final kick of a step and the
// first kick of the next done in one pass over the grains:
//   v(t+dt)     = v(t+dt/2)  + dt/2 a(t+dt)      (returned to the user after a call)
//   v(t+3dt/2)  = v(t+dt)    + dt/2 a(t+dt)
//   r(t+2dt)    = r(t+dt)    + dt   v(t+3dt/2)
// Each kick is rounded exactly as an unfused kick would be, so the bits do not depend
// on how a run is cut into step() calls.
//
// The dashpot and friction see the half-step velocity v(t+dt/2) (as LAMMPS) or, with
// Predicted, v(t+dt/2) + dt/2 a_contact(t), which is second-order accurate for the
// damping terms (gravity and drive cancel in relative velocities and are left out).
#pragma once
#include <cstdint>
#include <type_traits>

#include "contact.hpp"
#include "neighbour.hpp"
#include "profile.hpp"
#include "simd.hpp"

namespace utube {
UTUBE_ARCH_BEGIN

// What a scene switches off is compiled out rather than tested per pair.
template <bool Friction_, bool Predicted_, bool Mono_, bool Mixed_, bool Records_ = false,
          bool Rotation_ = false>
struct Kernel {
  static constexpr bool Friction = Friction_;    // mu > 0 and gamma_s > 0
  static constexpr bool Predicted = Predicted_;  // dashpot velocity: predicted, else half step
  static constexpr bool Mono = Mono_;            // one diameter and mass: d_ij, m_r constant
  static constexpr bool Mixed = Mixed_;          // pair arithmetic in float
  // grains.rotation: spins, torques (always with Friction, never Mixed)
  static constexpr bool Rotation = Rotation_;
  // Partners' positions and velocities from the grain records, not by gathers
  // (vector paths only; the same values, so the same bits).
  static constexpr bool Records = Records_;
};

// Raw views of the engine's arrays ([x..., y...] layout, see simulation.hpp).
struct Arrays {
  std::size_t n;
  double *x, *y, *vx, *vy, *fx, *fy;
  double *px, *py;  // the velocity the dashpot sees when Predicted
  const double *radius, *mass, *inv_mass;
  const double *ref_x, *ref_y;
  // The pair buffer: the force on i of each out entry e = (i, j), at pfx[e] and pfy[e];
  // with records, (f_x, f_y) side by side at pfx[2e], pfx[2e + 1] (pfy unused), so
  // that the in rows read them back without gathers (simd.hpp, load_pair_forces).
  double *pfx, *pfy;
  // Rotation: angular velocities (1/t0), torques (m0 g d), the spin the dashpot sees
  // when Predicted, 1/I, and the torque on j of each out entry (i, j).
  double *w, *tq, *pw;
  const double* inv_inertia;
  double* ptq;
  // simd::kRecords: per-grain records (x, y, and the velocity the dashpot sees), 4
  // doubles each, n + 1 of them (the last: far away, at rest, for empty list slots).
  double* rec;
  // [air], two-way: the gas's force on each grain, held between gas steps (air.hpp);
  // null otherwise, and then nothing of it runs.
  const double *gx, *gy;
  // The in-pair sums scattered by the lower grain of each pair, zero outside a sweep:
  // the portable path's (pair_row, below), and avx2's with records (pair_pack with
  // Scatter, list_forces; then in_x holds (x, y) side by side, and in_y the contact
  // list's out sums, also (x, y) side by side).
  double *in_x, *in_y;
};

// Records are used where the path has them, the engine asked for them, and the kernel
// needs nothing else per partner from them (spins come by gathers).
template <class K>
constexpr bool uses_records() {
  return simd::kRecords && K::Records && !K::Rotation;
}

// avx2 with records, one thread: each pair's force on its partner is subtracted from
// the partner's in sum at once (a.in_x), where otherwise it is stored in the pair
// buffer and read back by the partner's in rows: rows without a contact then store
// nothing, and an in sum is two loads. The in rows are in the sweep's order
// (neighbour.hpp) and both start the in sum at zero, so both give the same bits.
template <class K>
constexpr bool scatter_in() {
  return simd::kScatterIn && uses_records<K>();
}

struct PairCoeffs {
  double k_n, gamma_n, gamma_s, mu;
  double d, d2, inv_d2, gn_mr, gs_mr;  // Mono: the one pair's d_ij, d_ij^2, 1/d_ij^2, gamma m_r
};

struct StepCoeffs {
  double dt, h, g, lim2;  // time step, dt/2, g_eff (y), (skin/2)^2
  double inv_m;           // Mono: 1/m of every grain
  // drive.tilt or gravity.tilt set: g_x, the field's x component, is added to the x
  // kicks. Untilted, the x kick is the contact force's alone, as before the tilts.
  bool tilted;
  double g_x;
};

enum class Phase {
  ForcesOnly,  // forces at the current state, no motion
  Entry,       // first kick and drift of a step() call, from the stored forces
  Drift,       // final kick of a step, first kick and drift of the next
  Final        // final kick of the last step of a call
};

// Pair pass of the pack of grains i0 = b W + sub .. i0 + P - 1 (sub = 0 when a
// pack is a block): the force on each lane's grain from its out partners (returned
// in ax, ay, summed in row order) and each pair's force stored in the pair buffer
// for the partner's side. min_ratio: smallest r_ij^2 / d_ij^2 over contacts, for
// the peak overlap. vx, vy (and ws, the spins, with Rotation): the velocities the
// dashpot sees. at: with Rotation, the torque on each lane's grain from its out pairs.
template <class K, bool Scatter = false>
inline void pair_pack(const Arrays& a, const NeighbourList& nl, const PairCoeffs& c,
                      const double* vx, const double* vy, const double* ws, std::size_t b,
                      std::size_t sub, simd::VD& ax, simd::VD& ay, simd::VD& at,
                      simd::VD& min_ratio) {
  using namespace simd;
  const std::int32_t* const out_j = nl.out_j.data();
  const std::int32_t* const out_rec = nl.out_rec.data();
  using R = std::conditional_t<K::Mixed, VF, VD>;
  const std::size_t i0 = b * W + sub;
  const Mask mi = lanes_below(a.n - i0);
  const VD zero = broadcast(0.0), one = broadcast(1.0), far = broadcast(1e100);
  const VD xi = load(a.x + i0, mi), yi = load(a.y + i0, mi);
  const VD vxi = load(vx + i0, mi), vyi = load(vy + i0, mi);
  VD ri = zero, mi_ = one;
  if constexpr (!K::Mono) {
    ri = load(a.radius + i0, mi);
    mi_ = select(mi, load(a.mass + i0, mi), one);
  }
  const R k_n = Real<R>::splat(c.k_n), mu = Real<R>::splat(c.mu);
  VD sx = zero, sy = zero, st = zero, mr = min_ratio;
  // Rotation: this lane's radius and the spin the dashpot sees (ws, as vx and vy).
  VD rad_i = zero, w_i = zero;
  if constexpr (K::Rotation) {
    rad_i = K::Mono ? broadcast(0.5 * c.d) : ri;
    w_i = load(ws + i0, mi);
  }
  // Records and one diameter: no partner index is needed. An empty entry's record is
  // far away, so its lane is never in contact.
  constexpr bool kNoIndex = uses_records<K>() && K::Mono;
  VD m2 = far;  // Mono: the smallest r_ij^2 of the rows that hold a contact
  for (std::uint32_t row = nl.out_start[b], end = nl.out_start[b + 1]; row < end; ++row) {
    const std::size_t e = std::size_t(row) * W + sub;
    VI j{};
    Mask listed = lanes_below(P);
    if constexpr (!kNoIndex) {
      j = load(out_j + e);
      listed = non_negative(j);
    }
    VD xj, yj, vxj, vyj;
    if constexpr (Scatter) {
      load_record_pairs(a.rec, out_rec + e, xj, yj);  // the velocities once in contact
    } else if constexpr (uses_records<K>()) {
      load_records(a.rec, out_rec + e, xj, yj, vxj, vyj);
    } else {
      xj = gather(a.x, j, listed, far);
      yj = gather(a.y, j, listed, far);
    }
    const VD dx = xi - xj, dy = yi - yj;
    const VD r2 = fmadd(dx, dx, dy * dy);
    VD d_ij, d2;
    if constexpr (K::Mono) {
      d_ij = broadcast(c.d);
      d2 = broadcast(c.d2);
    } else {
      d_ij = ri + gather(a.radius, j, listed, zero);
      d2 = d_ij * d_ij;
    }
    Mask touch;
    Lanes in_contact;
    if constexpr (kNoIndex) {
      in_contact = less(r2, d2);
      touch = mask_bits(in_contact);
    } else {
      touch = Mask((r2 < d2) & listed);
      in_contact = lanes(touch);
    }
    if (!any(touch)) {
      if constexpr (Scatter) {
        continue;
      } else if constexpr (uses_records<K>()) {
        store(a.pfx + 2 * e, zero);
        store(a.pfx + 2 * e + P, zero);
      } else {
        store(a.pfx + e, zero);
        store(a.pfy + e, zero);
      }
      if constexpr (K::Rotation) store(a.ptq + e, zero);
      continue;
    }
    if constexpr (Scatter) {
      load_record_pairs(a.rec + 2, out_rec + e, vxj, vyj);
    } else if constexpr (!uses_records<K>()) {
      vxj = gather(vx, j, touch, zero);
      vyj = gather(vy, j, touch, zero);
    }
    const VD dvx = vxi - vxj, dvy = vyi - vyj;
    // The peak overlap: lanes out of contact have r_ij^2 >= d_ij^2 (ratio >= 1, the
    // start of min_ratio) and NaN lanes lose to the first operand of min, so neither
    // needs a select. With one diameter min r_ij^2 is taken and scaled once: the same
    // value, as rounding keeps the order.
    VD gn_mr, gs_mr, ratio = one;
    if constexpr (K::Mono) {
      gn_mr = broadcast(c.gn_mr);
      gs_mr = broadcast(c.gs_mr);
      m2 = min(r2, m2);
    } else {
      const VD mj = gather(a.mass, j, touch, one);
      const VD m_r = mi_ * mj / (mi_ + mj);
      gn_mr = broadcast(c.gamma_n) * m_r;
      gs_mr = broadcast(c.gamma_s) * m_r;
      ratio = r2 / d2;
    }
    R fx, fy;
    if constexpr (K::Rotation) {
      const VD rad_j = K::Mono ? rad_i : gather(a.radius, j, touch, zero);
      VD t_i, t_j;
      contact_force_spin(k_n, mu, dx, dy, dvx, dvy, d_ij, gn_mr, gs_mr, rad_i, rad_j, w_i,
                         gather(ws, j, touch, zero), touch, fx, fy, t_i, t_j);
      st = st + t_i;
      store(a.ptq + e, t_j);
    } else {
      contact_force<R, K::Friction>(k_n, mu, Real<R>::from(dx), Real<R>::from(dy),
                                    Real<R>::from(dvx), Real<R>::from(dvy), Real<R>::from(d_ij),
                                    Real<R>::from(d2 - r2), Real<R>::from(gn_mr),
                                    Real<R>::from(gs_mr), in_contact, fx, fy);
    }
    const VD gx = Real<R>::to_double(fx), gy = Real<R>::to_double(fy);
    sx = sx + gx;
    sy = sy + gy;
    if constexpr (Scatter) {
      scatter_pairs<true>(a.in_x, out_rec + e, gx, gy);
    } else if constexpr (uses_records<K>()) {
      store_pair_forces(a.pfx + 2 * e, gx, gy);
    } else {
      store(a.pfx + e, gx);
      store(a.pfy + e, gy);
    }
    if constexpr (!K::Mono) mr = min(ratio, mr);
  }
  if constexpr (K::Mono) mr = min(m2 * broadcast(c.inv_d2), mr);
  ax = sx;
  ay = sy;
  at = st;
  min_ratio = mr;
}

// ---- contacts in full packs (avx2, one thread) -----------------------------------------
// A pack's rows hold 4 pairs, 2.5 of them in contact when any is on the paper's window,
// and which rows hold one changes often enough that the branch skipping the others is
// mispredicted. So with one diameter the pairs of a run of packs go in two stages:
//   1. every row's positions and contact test, branch-free; the lanes in contact
//      appended to a list (their grain's record offset and their partner's);
//   2. eq. 1 over the list, 4 contacts a pack, each force added to its grain's out sum
//      (a.in_y) and subtracted from its partner's in sum (a.in_x).
// A grain's contacts enter its sums in row order, as pair_pack's, so the bits are its.
template <class K>
constexpr bool compact_pairs() {
  return scatter_in<K>() && K::Mono;
}
struct ContactList {
  std::int32_t *ri, *rj;  // record offsets (4 a grain) of the grain and its partner
  std::size_t n;
};
#if UTUBE_SIMD_AVX2
template <class K>
inline void list_contacts(const Arrays& a, const NeighbourList& nl, const PairCoeffs& c,
                          std::size_t b, ContactList& q) {
  using namespace simd;
  static_assert(W == P, "a block is one pack");
  const std::size_t i0 = b * W;
  const Mask mi = lanes_below(a.n - i0);
  const VD xi = load(a.x + i0, mi), yi = load(a.y + i0, mi);
  const VD d2 = broadcast(c.d2);
  const __m128i own = iota_plus(std::int32_t(4 * i0), 4);
  const std::int32_t* const out_rec = nl.out_rec.data();
  std::size_t n = q.n;
  for (std::uint32_t row = nl.out_start[b], end = nl.out_start[b + 1]; row < end; ++row) {
    const std::int32_t* const off = out_rec + std::size_t(row) * W;
    VD xj, yj;
    load_record_pairs(a.rec, off, xj, yj);
    const VD dx = xi - xj, dy = yi - yj;
    const Mask touch = fmadd(dx, dx, dy * dy) < d2;
    const Compress keep(touch);
    keep.store(q.ri + n, own);
    keep.store(q.rj + n, load_i32(off));
    n += std::size_t(popcount(touch));
  }
  q.n = n;
}
// The list padded to whole packs by pairs of the far record with itself (r^2 = 0: the
// padding lanes' forces are NaN, added to and subtracted from the far record's slot,
// which only the lanes past the last grain read, and their results are never stored);
// m2 takes the smallest r_ij^2 of the listed contacts.
template <class K>
inline void list_forces(const Arrays& a, const PairCoeffs& c, ContactList& q, simd::VD& m2) {
  using namespace simd;
  using R = std::conditional_t<K::Mixed, VF, VD>;
  const std::int32_t far = std::int32_t(4 * a.n);
  for (std::size_t k = q.n; k % P != 0; ++k) q.ri[k] = q.rj[k] = far;
  const R k_n = Real<R>::splat(c.k_n), mu = Real<R>::splat(c.mu);
  const VD d = broadcast(c.d), d2 = broadcast(c.d2), gn = broadcast(c.gn_mr),
           gs = broadcast(c.gs_mr);
  const Lanes all = lanes(lanes_below(P));
  const VD far_r2 = broadcast(1e100);
  VD low = m2;
  for (std::size_t k = 0; k < q.n; k += P) {
    VD xi, yi, vxi, vyi, xj, yj, vxj, vyj;
    load_records(a.rec, q.ri + k, xi, yi, vxi, vyi);
    load_records(a.rec, q.rj + k, xj, yj, vxj, vyj);
    const VD dx = xi - xj, dy = yi - yj;
    const VD r2 = fmadd(dx, dx, dy * dy);
    low = min(select(lanes_below(q.n - k), r2, far_r2), low);
    R fx, fy;
    contact_force<R, K::Friction>(k_n, mu, Real<R>::from(dx), Real<R>::from(dy),
                                  Real<R>::from(vxi - vxj), Real<R>::from(vyi - vyj),
                                  Real<R>::from(d), Real<R>::from(d2 - r2), Real<R>::from(gn),
                                  Real<R>::from(gs), all, fx, fy);
    const VD gx = Real<R>::to_double(fx), gy = Real<R>::to_double(fy);
    scatter_pairs<false>(a.in_y, q.ri + k, gx, gy);
    scatter_pairs<true>(a.in_x, q.rj + k, gx, gy);
  }
  m2 = low;
}
#else
template <class K>
inline void list_contacts(const Arrays&, const NeighbourList&, const PairCoeffs&, std::size_t,
                          ContactList&) {}
template <class K>
inline void list_forces(const Arrays&, const PairCoeffs&, ContactList&, simd::VD&) {}
#endif

// Whether a pack's in sum starts at zero and is then added to the out sum: with one
// grain a pack (as the portable sweep does) and on avx2 (as its scattered sums do);
// on avx512 it starts at the out sum, the in forces subtracted from it one by one
// (that path's order, kept for its bits).
constexpr bool kInFromZero = simd::P == 1 || simd::kScatterIn;

// The rest of the pack's step: subtract the forces of its in pairs from (ax, ay),
// store the total force, and move the grains as `Ph` says. bad collects the lanes
// that moved more than skin/2 from the reference positions (or turned non-finite).
template <class K, Phase Ph, bool Scatter = false>
inline void finish_pack(const Arrays& a, const NeighbourList& nl, const StepCoeffs& s,
                        std::size_t b, std::size_t sub, simd::VD ax, simd::VD ay, simd::VD at,
                        simd::Mask& bad) {
  using namespace simd;
  const std::size_t i0 = b * W + sub;
  const Mask mi = lanes_below(a.n - i0);
  if constexpr (Ph == Phase::Entry) {
    ax = load(a.fx + i0, mi);
    ay = load(a.fy + i0, mi);
    if constexpr (K::Rotation) at = load(a.tq + i0, mi);
  } else {
    // One grain a pack (P = 1), the in sum is taken on its own and then added to the
    // out sum, as the portable sweep does (finish_row): a rotating scene without
    // torque then moves as the non-rotating one, which runs that sweep, to the bit.
    const VD none = broadcast(0.0);
    VD ix = kInFromZero ? none : ax, iy = kInFromZero ? none : ay;
    if constexpr (Scatter) take_pairs(a.in_x + 2 * i0, ix, iy);
    for (std::uint32_t row = nl.in_start[b], end = Scatter ? row : nl.in_start[b + 1]; row < end;
         ++row) {
      const std::int32_t* const e = nl.in_entry.data() + std::size_t(row) * W + sub;
      if constexpr (uses_records<K>()) {
        VD fx, fy;
        load_pair_forces(a.pfx, e, fx, fy);
        ix = ix - fx;
        iy = iy - fy;
      } else {
        const VI ev = load(e);
        ix = ix - gather(a.pfx, ev);
        iy = iy - gather(a.pfy, ev);
        if constexpr (K::Rotation) at = at + gather(a.ptq, ev);  // torques add
      }
    }
    if constexpr (kInFromZero) {
      ax = ax + ix;
      ay = ay + iy;
    } else {
      ax = ix;
      ay = iy;
    }
    UTUBE_PROF(probe_mark(Fine::PairsIn);)
    if (a.gx != nullptr) {  // the gas, added to the contacts' sum (no torque: at the centre)
      ax = ax + load(a.gx + i0, mi);
      ay = ay + load(a.gy + i0, mi);
    }
    // Mid-run the total force is used here and now; it is stored where someone reads
    // it: at the end of a call (the next call's first kick, Python, checkpoints), and
    // always with Predicted (a wall collision re-predicts from it).
    if constexpr (Ph != Phase::Drift || K::Predicted) {
      store(a.fx + i0, ax, mi);
      store(a.fy + i0, ay, mi);
    }
    if constexpr (K::Rotation && (Ph != Phase::Drift || K::Predicted)) store(a.tq + i0, at, mi);
  }
  if constexpr (Ph == Phase::ForcesOnly) return;
  const VD h = broadcast(s.h);
  if constexpr (K::Rotation) {  // spins: the same kick-kick as the velocities
    const VD alpha = at * load(a.inv_inertia + i0, mi);
    VD w = load(a.w + i0, mi);
    if constexpr (Ph == Phase::Drift || Ph == Phase::Final) w = w + h * alpha;
    if constexpr (Ph != Phase::Final) w = w + h * alpha;
    store(a.w + i0, w, mi);
    if constexpr (K::Predicted && Ph != Phase::Final) store(a.pw + i0, w + h * alpha, mi);
  }
  const VD im = K::Mono ? broadcast(s.inv_m) : load(a.inv_mass + i0, mi);
  const VD cx = ax * im, cy = ay * im;  // contact accelerations
  const VD acc_y = cy + broadcast(s.g);
  const VD acc_x = s.tilted ? cx + broadcast(s.g_x) : cx;
  VD vx = load(a.vx + i0, mi), vy = load(a.vy + i0, mi);
  if constexpr (Ph == Phase::Drift || Ph == Phase::Final) {
    vx = vx + h * acc_x;
    vy = vy + h * acc_y;
  }
  if constexpr (Ph == Phase::Final) {
    store(a.vx + i0, vx, mi);
    store(a.vy + i0, vy, mi);
    return;
  }
  vx = vx + h * acc_x;
  vy = vy + h * acc_y;
  const VD dt = broadcast(s.dt);
  const VD x = load(a.x + i0, mi) + dt * vx, y = load(a.y + i0, mi) + dt * vy;
  store(a.vx + i0, vx, mi);
  store(a.vy + i0, vy, mi);
  store(a.x + i0, x, mi);
  store(a.y + i0, y, mi);
  VD pvx = vx, pvy = vy;  // the velocity the dashpot will see
  if constexpr (K::Predicted) {
    pvx = vx + h * cx;
    pvy = vy + h * cy;
    store(a.px + i0, pvx, mi);
    store(a.py + i0, pvy, mi);
  }
  if constexpr (uses_records<K>()) {
    if (mi == lanes_below(P)) {
      store_records(a.rec + 4 * i0, x, y, pvx, pvy);
    } else {  // the last, partial pack: lane by lane, so the far record stays
      double t[4][P];
      store(t[0], x);
      store(t[1], y);
      store(t[2], pvx);
      store(t[3], pvy);
      for (std::size_t k = 0; k < a.n - i0; ++k)
        for (int c = 0; c < 4; ++c) a.rec[4 * (i0 + k) + std::size_t(c)] = t[c][k];
    }
  }
  const VD ddx = x - load(a.ref_x + i0, mi), ddy = y - load(a.ref_y + i0, mi);
  const VD d2 = ddx * ddx + ddy * ddy;
  bad = Mask(bad | (mi & Mask(~(d2 <= broadcast(s.lim2)))));
}

// ---- the portable path (P = 1) --------------------------------------------------------
// One grain at a time the pack code above is mostly overhead: lane masks that become
// branches, rows padded to a block's longest, and a grain's update hanging off the
// long dependency chain of its pair sums, so that out-of-order execution cannot
// overlap one grain's update with the next grain's pairs. The portable path instead
// sweeps the pairs of a range of grains (pair_row, one grain's out list: W = P = 1,
// so a block's rows are exactly its grain's partners), then updates the range in
// plain loops over the arrays (update_range), which the compiler vectorises with the
// baseline's own instructions (no intrinsics). Rotation keeps the pack code.
template <class K>
constexpr bool portable_sweep() {
  return simd::P == 1 && !K::Rotation;
}

// The force on grain i from its out partners, summed in list order, returned in
// (sx, sy). Each pair's force on the partner j goes where j's in sum will find it:
// with Scatter (one thread) straight into j's in sum (a.in_x, a.in_y: the pairs'
// lower grains come first in the sweep, so the sum is complete when j's turn comes,
// in the order of the pairs' lower grains, the order of j's in rows); otherwise into
// the pair buffer, for the in rows (another thread may own j). Both give the same
// bits. m2: Mono, the smallest r_ij^2 of a contact; else the smallest r_ij^2 / d_ij^2.
template <class K, bool Scatter>
inline void pair_row(const Arrays& a, const NeighbourList& nl, const PairCoeffs& c,
                     const double* __restrict vx, const double* __restrict vy, std::size_t i,
                     double& sx_out, double& sy_out, double& m2) {
  using R = std::conditional_t<K::Mixed, simd::VF, simd::VD>;
  using simd::Real;
  const double* __restrict x = a.x;
  const double* __restrict y = a.y;
  const std::int32_t* __restrict out_j = nl.out_j.data();
  const double xi = x[i], yi = y[i], vxi = vx[i], vyi = vy[i];
  const double ri = K::Mono ? 0.0 : a.radius[i], mi = K::Mono ? 0.0 : a.mass[i];
  const R k_n = Real<R>::splat(c.k_n), mu = Real<R>::splat(c.mu);
  const simd::Lanes all = simd::lanes(simd::lanes_below(1));
  double sx = 0.0, sy = 0.0, low = m2;
  for (std::uint32_t e = nl.out_start[i], end = nl.out_start[i + 1]; e < end; ++e) {
    const std::size_t j = std::size_t(out_j[e]);
    const double dx = xi - x[j], dy = yi - y[j];
    const double r2 = dx * dx + dy * dy;  // as the packs' fmadd rounds here: twice
    const double d_ij = K::Mono ? c.d : ri + a.radius[j];
    const double d2 = K::Mono ? c.d2 : d_ij * d_ij;
    // A branch, not a select: the third of the listed pairs out of contact would
    // otherwise each pay the square root and division (measured 1.9x slower).
    if (!(r2 < d2)) {
      if constexpr (!Scatter) a.pfx[e] = a.pfy[e] = 0.0;
      continue;
    }
    double gn_mr = c.gn_mr, gs_mr = c.gs_mr;
    if constexpr (K::Mono) {
      low = std::min(r2, low);
    } else {
      const double mj = a.mass[j], m_r = mi * mj / (mi + mj);
      gn_mr = c.gamma_n * m_r;
      gs_mr = c.gamma_s * m_r;
      low = std::min(r2 / d2, low);
    }
    R fx, fy;
    const auto one = [](double v) { return Real<R>::from(simd::broadcast(v)); };
    contact_force<R, K::Friction>(k_n, mu, one(dx), one(dy), one(vxi - vx[j]), one(vyi - vy[j]),
                                  one(d_ij), one(d2 - r2), one(gn_mr), one(gs_mr), all, fx, fy);
    const double gx = Real<R>::to_double(fx).v[0], gy = Real<R>::to_double(fy).v[0];
    sx = sx + gx;
    sy = sy + gy;
    if constexpr (Scatter) {
      a.in_x[j] = a.in_x[j] - gx;
      a.in_y[j] = a.in_y[j] - gy;
    } else {
      a.pfx[e] = gx;
      a.pfy[e] = gy;
    }
  }
  sx_out = sx;
  sy_out = sy;
  m2 = low;
}

// Grain i's total force from its out sum (sx, sy; soft walls included): plus its in
// sum, plus the gas's; stored in a.fx, a.fy (the update reads it there).
template <bool Scatter>
inline void finish_row(const Arrays& a, const NeighbourList& nl, std::size_t i, double sx,
                       double sy) {
  double ix, iy;
  if constexpr (Scatter) {
    ix = a.in_x[i];
    iy = a.in_y[i];
    a.in_x[i] = a.in_y[i] = 0.0;  // zero again for the next sweep
  } else {
    ix = iy = 0.0;
    for (std::uint32_t r = nl.in_start[i], end = nl.in_start[i + 1]; r < end; ++r) {
      const std::size_t e = std::size_t(nl.in_entry[r]);
      ix = ix - a.pfx[e];
      iy = iy - a.pfy[e];
    }
  }
  double fx = sx + ix, fy = sy + iy;
  if (a.gx != nullptr) {
    fx = fx + a.gx[i];
    fy = fy + a.gy[i];
  }
  a.fx[i] = fx;
  a.fy[i] = fy;
}

// The update of grains g0 .. g1-1 from their total forces (a.fx, a.fy), as `Ph` says,
// with finish_pack's arithmetic; true if one moved more than skin/2 from its reference
// position (or turned non-finite). Written as plain loops over restrict pointers so
// that the compiler vectorises them.
template <class K, Phase Ph>
inline bool update_range(const Arrays& a, const StepCoeffs& s, std::size_t g0, std::size_t g1) {
  static_assert(Ph != Phase::ForcesOnly, "nothing to update");
  double* __restrict x = a.x;
  double* __restrict y = a.y;
  double* __restrict vx = a.vx;
  double* __restrict vy = a.vy;
  double* __restrict px = a.px;
  double* __restrict py = a.py;
  const double* __restrict fx = a.fx;
  const double* __restrict fy = a.fy;
  const double* __restrict inv_mass = a.inv_mass;
  const double* __restrict ref_x = a.ref_x;
  const double* __restrict ref_y = a.ref_y;
  const double h = s.h, dt = s.dt, g = s.g, lim2 = s.lim2, inv_m = s.inv_m;
  // Untilted, the x kick is the contact force's alone: two loops, not a test per grain.
  const double g_x = s.g_x;
  const bool tilted = s.tilted;
  int bad = 0;
  for (std::size_t i = g0; i < g1; ++i) {
    const double im = K::Mono ? inv_m : inv_mass[i];
    const double cx = fx[i] * im, cy = fy[i] * im;
    const double acc_y = cy + g;
    const double acc_x = tilted ? cx + g_x : cx;
    double ux = vx[i], uy = vy[i];
    if constexpr (Ph == Phase::Drift || Ph == Phase::Final) {
      ux = ux + h * acc_x;
      uy = uy + h * acc_y;
    }
    if constexpr (Ph != Phase::Final) {
      ux = ux + h * acc_x;
      uy = uy + h * acc_y;
      const double nx = x[i] + dt * ux, ny = y[i] + dt * uy;
      x[i] = nx;
      y[i] = ny;
      if constexpr (K::Predicted) {
        px[i] = ux + h * cx;
        py[i] = uy + h * cy;
      }
      const double ddx = nx - ref_x[i], ddy = ny - ref_y[i];
      bad |= !(ddx * ddx + ddy * ddy <= lim2);
    }
    vx[i] = ux;
    vy[i] = uy;
  }
  return bad != 0;
}

UTUBE_ARCH_END
}  // namespace utube
