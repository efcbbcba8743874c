// The engine: state, the time loop (velocity Verlet), forces and wall collisions.
//
// State is a structure of arrays. Positions and velocities each live in one buffer
// of 2N doubles, all x then all y, so Python sees them as (N, 2) views with strides
// (8, 8N) and the inner loops read unit-stride x and y streams.
//
// Order. Without `sort`, slot i of every array is grain i for the whole run. With it,
// each neighbour-list build first stores the grains in cell order (neighbour.hpp,
// CellOrder), so that the time loop's partners stay close in memory however the
// grains mix; id_[slot] is then the grain in a slot. Python never sees slots: its
// views are id-ordered copies (pub_*) that step() reads on entry, when they were
// written to, and writes on exit; every query and message names grains by id.
//
// One step (kick-drift-kick, the LAMMPS form; integrator.hpp has the kernels):
//   v += dt/2 a(t);  r += dt v;  wall collisions;  rebuild the list if needed;
//   a(t+dt) from r(t+dt) and the velocity the dashpot sees;  v += dt/2 a(t+dt).
// The dashpot and friction see either the half-step velocity v(t+dt/2) ("half_step",
// as LAMMPS) or the prediction v(t+dt/2) + dt/2 a(t) ("predicted", second-order
// accurate for the damping terms). That choice, friction, one grain size and the
// pair precision are template switches (integrator.hpp, Kernel).
//
// Threads (OpenMP) share the blocks of the pair pass and of the update; every force
// is summed in an order fixed by the neighbour list, so any number of threads gives
// the bits of one.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <exception>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#if defined(_OPENMP)
#include <omp.h>
#endif

#include "air.hpp"
#include "barrier.hpp"
#include "contact.hpp"
#include "drive.hpp"
#include "integrator.hpp"
#include "neighbour.hpp"
#include "walls.hpp"

namespace utube {

// A run that went bad: non-finite values, runaway overlap, a grain out of the box.
struct SimulationError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

enum class DashpotVelocity : int { HalfStep = 0, Predicted = 1 };

// Double: all pair arithmetic in double. Mixed: positions, velocities, forces and
// their sums in double; each pair's force computed in float from the differences of
// double positions and velocities, so precision does not degrade far from the origin.
enum class Precision : int { Double = 0, Mixed = 1 };

struct Arms {  // the two arms of a U-tube, for Delta y (docs/model.md)
  bool defined;
  double left_x0, left_x1, right_x0, right_x1, y0;
};

// Everything the engine is told, filled field by field from a Scene by
// utube.simulation.engine_config (the defaults live in the Scene only).
struct Config {
  ContactParams contact;
  WallParams walls;
  Drive drive;
  Arms arms;
  double dt;           // t0
  double skin;         // d
  double max_overlap;  // runaway limit, as a fraction of the contact distance
  DashpotVelocity dashpot;
  Precision precision;
  // false: run the general kernel (friction on, any grain sizes) whatever the scene,
  // to test that the compiled-out paths give the same physics.
  bool specialise;
  std::uint64_t seed;
  // grains.rotation: spins and torques, moment of inertia m d^2/8 (a uniform disc).
  bool rotation;
  // [air]: the interstitial gas (air.hpp); model None: nothing of it runs or allocates.
  AirParams air;
};

UTUBE_ARCH_BEGIN

struct WallPart {  // one thread's share of the wall pass
  WallScratch scratch;
  WallStats stats;
};

UTUBE_ARCH_END

struct HeightDifference {
  double dy;
  std::uint64_t n_left, n_right;
};

// The contacts of the current state with their forces (Simulation::contact_forces),
// for coarse-grained stresses and force networks. Vectors are (M, 2) row-major,
// [x0, y0, x1, y1, ...].
struct ContactForces {
  // Grain pairs i < j (ids), sorted by i then j: the force on i from j (its normal and
  // tangential parts; the force on j is minus it) and the branch vector r_j - r_i,
  // from i's centre to j's.
  std::vector<std::uint32_t> i, j;
  std::vector<double> normal, tangential, branch;
  // Soft walls (none with hard walls, which act by impulses, not forces): the grain,
  // the wall's id (a segment, then the corners after them), the force on the grain
  // from the wall and the branch vector from the grain's centre to the contact point,
  // the point of the wall nearest to the centre. Sorted by grain, then wall.
  std::vector<std::uint32_t> wall_grain, wall;
  std::vector<double> wall_normal, wall_tangential, wall_branch;
};

inline bool openmp_available() {
#if defined(_OPENMP)
  return true;
#else
  return false;
#endif
}

UTUBE_ARCH_BEGIN

class Simulation {
 public:
  Simulation(Container container, Config cfg, const std::vector<double>& pos,
             const std::vector<double>& vel, const std::vector<double>& radius,
             const std::vector<double>& mass, int threads = 1, bool records = false,
             bool sort = false)
      : c_(std::move(container)), cfg_(cfg), n_(radius.size()), sort_(sort) {
    if (records && !simd::kRecords)
      throw std::invalid_argument("partner_loads = 'records' needs a vector path (avx2, avx512)");
    records_ = records;
    if (pos.size() != 2 * n_ || vel.size() != 2 * n_ || mass.size() != n_)
      throw std::invalid_argument("positions, velocities, radii and masses disagree in length");
    if (n_ >= std::size_t(1) << 31)
      throw std::invalid_argument("at most 2^31 - 1 grains (the list holds 32-bit indices)");
    set_threads(threads);
    pos_ = pos;
    vel_ = vel;
    radius_ = radius;
    mass_ = mass;
    inv_mass_.resize(n_);
    for (std::size_t i = 0; i < n_; ++i) inv_mass_[i] = 1.0 / mass_[i];
    force_.assign(2 * n_, 0.0);
    pred_.assign(2 * n_, 0.0);
    if (simd::P == 1) in_f_.assign(2 * n_, 0.0);
    if (simd::kScatterIn && records_) in_f_.assign(4 * (n_ + simd::W), 0.0);
    if (records_) {
      rec_.assign(4 * (n_ + 1), 0.0);
      rec_[4 * n_] = rec_[4 * n_ + 1] = 1e100;  // the far record of empty list slots
    }
    rotation_ = cfg_.rotation;
    nl_.records = records_ && !rotation_;  // as uses_records (integrator.hpp)
    if (rotation_) {
      omega_.assign(n_, 0.0);
      torque_.assign(n_, 0.0);
      pred_w_.assign(n_, 0.0);
      inv_inertia_.resize(n_);
      for (std::size_t i = 0; i < n_; ++i) inv_inertia_[i] = inv_inertia(mass_[i], radius_[i]);
    }
    friction_ = !cfg_.specialise || (cfg_.contact.mu > 0.0 && cfg_.contact.gamma_s > 0.0);
    mono_ = cfg_.specialise && n_ > 0;
    for (std::size_t i = 0; i < n_; ++i)
      mono_ = mono_ && radius_[i] == radius_[0] && mass_[i] == mass_[0];
    soft_ = cfg_.walls.model == WallModel::Soft;
    if (soft_) {
      const WallParams& w = cfg_.walls;
      if (!(w.k_n > 0.0) || !(w.e_w > 0.0 && w.e_w <= 1.0) || !(w.gamma_s >= 0.0) || !(w.mu >= 0.0))
        throw std::invalid_argument("soft walls need k_n > 0, 0 < e_w <= 1, gamma_s >= 0, mu >= 0");
      soft_friction_ = w.mu > 0.0 && w.gamma_s > 0.0;
      wall_gn_m_.resize(n_);
      wall_gs_m_.resize(n_);
      for (std::size_t i = 0; i < n_; ++i) {
        wall_gn_m_[i] = soft_wall_gamma_n(w.k_n, w.e_w, mass_[i]) * mass_[i];
        wall_gs_m_[i] = w.gamma_s * mass_[i];
      }
    }
    if (sort_) {
      double r_max = 0.0;
      for (const double r : radius_) r_max = std::max(r_max, r);
      sort_grid_ = CellGrid(c_.lo.x(), c_.lo.y(), c_.hi.x(), c_.hi.y(), 2.0 * r_max + cfg_.skin);
      id_.resize(n_);
      for (std::size_t i = 0; i < n_; ++i) id_[i] = std::uint32_t(i);
      slot_ = id_;
      pub_pos_ = pos_;
      pub_vel_ = vel_;
      pub_force_ = force_;
      pub_omega_ = omega_;
      pub_torque_ = torque_;
      radius_id_ = radius_;
      mass_id_ = mass_;
    }
    if (cfg_.air.model == AirModel::Darcy) {
      gas_ = std::make_unique<Gas>(c_, cfg_.air, n_);
      gas_f_.assign(2 * n_, 0.0);
      if (sort_) pub_gas_f_ = gas_f_;
      gas_push_ = cfg_.air.coupling == AirCoupling::TwoWay;
    }
  }

  // ---- state -------------------------------------------------------------------
  std::size_t n() const { return n_; }
  // The grains in id order (what Python's views show; the engine's own arrays
  // without `sort`).
  const double* pos() const { return sort_ ? pub_pos_.data() : pos_.data(); }
  const double* vel() const { return sort_ ? pub_vel_.data() : vel_.data(); }
  const double* omega() const { return sort_ ? pub_omega_.data() : omega_.data(); }
  double* pos() { return const_cast<double*>(std::as_const(*this).pos()); }
  double* vel() { return const_cast<double*>(std::as_const(*this).vel()); }
  double* omega() { return const_cast<double*>(std::as_const(*this).omega()); }
  double* force() { return sort_ ? pub_force_.data() : force_.data(); }
  double* torque() { return sort_ ? pub_torque_.data() : torque_.data(); }
  const double* radius() const { return sort_ ? radius_id_.data() : radius_.data(); }
  const double* mass() const { return sort_ ? mass_id_.data() : mass_.data(); }
  bool sorted() const { return sort_; }
  // Where each grain is stored (slot of grain i), for tests; identity without `sort`.
  std::vector<std::uint32_t> slots() const {
    if (sort_) return slot_;
    std::vector<std::uint32_t> s(n_);
    for (std::size_t i = 0; i < n_; ++i) s[i] = std::uint32_t(i);
    return s;
  }
  const Container& container() const { return c_; }
  const Config& config() const { return cfg_; }
  const NeighbourList& neighbours() const { return nl_; }
  const WallStats& wall_stats() const { return wall_stats_; }
  bool monodisperse() const { return mono_; }
  bool rotation() const { return rotation_; }
  bool friction() const { return friction_; }
  bool soft_walls() const { return soft_; }
  bool records() const { return records_; }
  // The gas (air.model = "darcy"), or null; its force on each grain [x..., y...] in id
  // order (held from the last gas step; also computed, not applied, when one-way); the
  // step of the last gas step.
  const Gas* gas() const { return gas_.get(); }
  Gas* gas() { return gas_.get(); }
  const double* gas_force() const { return sort_ ? pub_gas_f_.data() : gas_f_.data(); }
  std::uint64_t gas_step() const { return gas_step_; }
  // Checkpoints: the gas's pressure and porosity and the step of its last gas step (the
  // held forces come with restore).
  void restore_gas(const std::vector<double>& p, const std::vector<double>& eps,
                   std::uint64_t step) {
    if (!gas_) throw std::invalid_argument("a gas state given for a scene without air");
    gas_->restore(p, eps);
    gas_step_ = step;
  }

  int threads() const { return threads_; }
  void set_threads(int t) {
    if (t < 1) throw std::invalid_argument("threads must be >= 1");
    if (t > 1 && !openmp_available())
      throw std::invalid_argument("this build of utube has no OpenMP: threads must be 1");
    threads_ = t;
  }

  std::uint64_t step_count() const { return step_; }
  std::uint64_t step_origin() const { return step0_; }
  double time() const { return double(std::int64_t(step_ - step0_)) * cfg_.dt; }
  void set_time_origin_here() { step0_ = step_; }
  void set_drive_enabled(bool on) { cfg_.drive.enabled = on; }
  bool drive_enabled() const { return cfg_.drive.enabled; }

  // Restore a saved state exactly (checkpoints): forces and the neighbour list's
  // reference positions are part of it, so stepping on is bit-identical.
  // With rotation, `omega` and `torque` (N each) are part of it; without, empty.
  void restore(const std::vector<double>& pos, const std::vector<double>& vel,
               const std::vector<double>& force, const std::vector<double>& ref, std::uint64_t step,
               std::uint64_t step0, const std::vector<double>& omega = {},
               const std::vector<double>& torque = {}, const std::vector<double>& gas_force = {}) {
    if (pos.size() != 2 * n_ || vel.size() != 2 * n_ || force.size() != 2 * n_ ||
        ref.size() != 2 * n_)
      throw std::invalid_argument("checkpoint arrays do not match the number of grains");
    if (gas_ ? gas_force.size() != 2 * n_ : !gas_force.empty())
      throw std::invalid_argument(gas_ ? "a state with air needs the gas's force on each grain"
                                       : "gas forces given for a scene without air");
    if (rotation_ ? (omega.size() != n_ || torque.size() != n_)
                  : !(omega.empty() && torque.empty()))
      throw std::invalid_argument(rotation_ ? "a rotating state needs N spins and N torques"
                                            : "spins and torques given for grains that do not "
                                              "rotate");
    step_ = step;
    step0_ = step0;
    if (!sort_) {
      pos_ = pos;
      vel_ = vel;
      force_ = force;
      if (rotation_) {
        omega_ = omega;
        torque_ = torque;
      }
      if (gas_) gas_f_ = gas_force;
      rebuild_from(ref.data(), ref.data() + n_);
    } else {
      // Into the current slots, then into the order the saved list was built in,
      // which its reference positions give again.
      std::vector<double> r(2 * n_);
      take(pos_, pos, 2);
      take(vel_, vel, 2);
      take(force_, force, 2);
      take(r, ref, 2);
      if (rotation_) {
        take(omega_, omega);
        take(torque_, torque);
      }
      if (gas_) take(gas_f_, gas_force, 2);
      sort_cells(r.data(), r.data() + n_, &r);
      rebuild_from(r.data(), r.data() + n_);
      publish();
    }
    remember_state();
    dirty_ = false;
  }

#if UTUBE_PROFILING
  const PhaseCycles& phase_cycles() const { return prof_; }
  void reset_phase_cycles(std::uint64_t stride) { prof_.reset(stride); }
#endif

  // ---- the time loop -------------------------------------------------------------
  void step(std::uint64_t n_steps) {
    UTUBE_PROF(const std::uint64_t prof_t0 = tsc(); ++prof_.calls; prof_.steps += n_steps;
               std::uint64_t prof_t = prof_t0;)
    if (user_changed_state()) {
      dirty_ = true;
      if (sort_) {  // what Python wrote into the views
        take(pos_, pub_pos_, 2);
        take(vel_, pub_vel_, 2);
        if (rotation_) take(omega_, pub_omega_);
      }
    }
    try {
      if (dirty_) {
        check_finite();
        rebuild();
        if (gas_) anchor_gas();
        // The dashpot sees the current (full-step) velocities here.
        with_kernel([&](auto k) {
          soft_ ? forces_only<decltype(k), true>() : forces_only<decltype(k), false>();
        });
        dirty_ = false;
      }
      UTUBE_PROF(prof_.add(Prof::Pre, prof_t);)
      if (n_steps > 0) {
        with_kernel([&](auto k) {
          soft_ ? run<decltype(k), true>(n_steps) : run<decltype(k), false>(n_steps);
        });
      }
      UTUBE_PROF(prof_t = tsc();)
    } catch (...) {  // a run that went bad: the views show where it stopped
      publish();
      remember_state();
      throw;
    }
    publish();
    remember_state();
    UTUBE_PROF(prof_.add(Prof::Post, prof_t); prof_.add(Prof::Call, prof_t0);)
  }

  // ---- observables -----------------------------------------------------------------
  // Sums over grains run in id order, so they do not depend on `sort`.
  double kinetic_energy() const {  // translation, and rotation (I w^2) with grains.rotation
    const double *v = vel(), *m = mass(), *r = radius(), *w = omega();
    double e = 0.0;
    for (std::size_t i = 0; i < n_; ++i) e += m[i] * (v[i] * v[i] + v[n_ + i] * v[n_ + i]);
    if (rotation_)
      for (std::size_t i = 0; i < n_; ++i) e += w[i] * w[i] / inv_inertia(m[i], r[i]);
    return 0.5 * e;
  }
  // Plain gravity, tube frame, zero at the origin: m g y, or tilted (gravity.tilt =
  // beta) m g (y cos beta - x sin beta).
  double potential_energy() const {
    const double *p = pos(), *m = mass();
    const Drive& d = cfg_.drive;
    double e = 0.0;
    if (d.gravity_tilt == 0.0) {
      for (std::size_t i = 0; i < n_; ++i) e += m[i] * p[n_ + i];
    } else {
      const double c = std::cos(Drive::rad(d.gravity_tilt)),
                   s = std::sin(Drive::rad(d.gravity_tilt));
      for (std::size_t i = 0; i < n_; ++i) e += m[i] * (p[n_ + i] * c - p[i] * s);
    }
    return d.g * e;
  }
  // Elastic energy stored in contacts (k_n/2 overlap^2 summed over pairs, and over
  // the soft walls' contacts).
  double contact_energy() const {
    double e = 0.0;
    for_each_contact([&](std::size_t, std::size_t, double overlap, double) {
      e += 0.5 * cfg_.contact.k_n * overlap * overlap;
    });
    for_each_wall_contact([&](std::size_t, double, double, double overlap) {
      e += 0.5 * cfg_.walls.k_n * overlap * overlap;
    });
    return e;
  }
  HeightDifference height_difference() const {
    const Arms& a = cfg_.arms;
    if (!a.defined) return {NAN, 0, 0};
    double sl = 0, sr = 0;
    std::uint64_t nl = 0, nr = 0;
    const double* p = pos();
    for (std::size_t i = 0; i < n_; ++i) {
      const double x = p[i], y = p[n_ + i];
      if (y < a.y0) continue;
      if (x >= a.left_x0 && x <= a.left_x1) {
        sl += y;
        ++nl;
      } else if (x >= a.right_x0 && x <= a.right_x1) {
        sr += y;
        ++nr;
      }
    }
    const double dy = (nl && nr) ? sl / double(nl) - sr / double(nr) : NAN;
    return {dy, nl, nr};
  }
  // Overlapping pairs (i < j) from the neighbour list at the current positions,
  // sorted by i, then j.
  std::vector<std::uint32_t> contacts() const {
    std::vector<std::uint64_t> keys;
    for_each_contact([&](std::size_t i, std::size_t j, double, double) {
      if (j < i) std::swap(i, j);  // with `sort`, slots and ids need not agree on the order
      keys.push_back((std::uint64_t(i) << 32) | std::uint64_t(j));
    });
    std::sort(keys.begin(), keys.end());
    std::vector<std::uint32_t> out;
    out.reserve(2 * keys.size());
    for (const std::uint64_t k : keys) {
      out.push_back(std::uint32_t(k >> 32));
      out.push_back(std::uint32_t(k));
    }
    return out;
  }
  // The contacts now with their forces: eq. 1 (eq1_force, contact.hpp, the function
  // the time loop's kernels call) evaluated here, on demand and outside the time loop,
  // so that a run that never asks pays nothing. It is evaluated at the state the views
  // show: positions and the current (full-step) velocities, as the force pass of a new
  // state does (step(0)); the time loop's last pass saw the dashpot velocity of its
  // step (half step or predicted), which differs by O(dt) in the dashpot terms. Always
  // in double (integrator.precision = "mixed" computes its pairs in float). The law has
  // no tangential springs (the friction is a capped dashpot): there is no history to
  // read. The normal part is eq. 1 without friction, the tangential the rest.
  ContactForces contact_forces() const {
    ContactForces out;
    if (nl_.n != n_) return out;
    const double *x = pos(), *v = vel(), *r = radius(), *m = mass(), *w = omega();
    const ContactParams& p = cfg_.contact;
    const double f = p.dashpot_factor();
    const bool fric = friction_ || rotation_;
    std::vector<std::uint64_t> keys;
    std::vector<double> rows;  // normal, tangential, branch: 6 per contact
    nl_.for_each_pair([&](std::size_t si, std::size_t sj) {
      std::size_t a = id(si), b = id(sj);
      if (b < a) std::swap(a, b);  // with `sort`, slots and ids need not agree on the order
      const double dx = x[a] - x[b], dy = x[n_ + a] - x[n_ + b];
      const double d_ij = r[a] + r[b];
      const double r2 = dx * dx + dy * dy;
      if (!(r2 < d_ij * d_ij)) return;
      const double rr = std::sqrt(r2), nx = dx / rr, ny = dy / rr;
      const double dvx = v[a] - v[b], dvy = v[n_ + a] - v[n_ + b];
      const double m_r = m[a] * m[b] / (m[a] + m[b]);
      const double gn = f * p.gamma_n * m_r, gs = f * p.gamma_s * m_r, overlap = d_ij - rr;
      double nfx, nfy, gx, gy;
      eq1_force<double, false>(p.k_n, p.mu, nx, ny, overlap, dvx, dvy, gn, gs, nfx, nfy);
      if (rotation_) {  // the lever arms of contact_force_spin
        const double spin = rr * (r[a] * w[a] + r[b] * w[b]) / d_ij;
        double f_t = 0.0;
        eq1_force<double, true, true>(p.k_n, p.mu, nx, ny, overlap, dvx, dvy, gn, gs, gx, gy, spin,
                                      &f_t);
      } else if (fric) {
        eq1_force<double, true>(p.k_n, p.mu, nx, ny, overlap, dvx, dvy, gn, gs, gx, gy);
      } else {
        gx = nfx;
        gy = nfy;
      }
      keys.push_back((std::uint64_t(a) << 32) | std::uint64_t(b));
      rows.insert(rows.end(), {nfx, nfy, gx - nfx, gy - nfy, -dx, -dy});
    });
    put_sorted(keys, rows, out.i, out.j, out.normal, out.tangential, out.branch);
    if (!soft_) return out;
    const WallParams& wp = cfg_.walls;
    // Candidates are in slot order; with `sort` the ids are put in order below.
    std::vector<std::uint64_t> wkeys;
    std::vector<double> wrows;
    for (std::size_t e = 0; e < wall_cand_.size(); ++e) {
      const std::size_t s = wall_cand_.grain[e], i = id(s);
      double nx, ny, overlap, nfx, nfy, gx, gy;
      if (!soft_wall_contact(c_, wall_cand_.wall[e], x[i], x[n_ + i], r[i], nx, ny, overlap))
        continue;
      const double lever = r[i] - overlap;
      eq1_force<double, false>(wp.k_n, wp.mu, nx, ny, overlap, v[i], v[n_ + i], wall_gn_m_[s],
                               wall_gs_m_[s], nfx, nfy);
      if (rotation_) {
        double f_t = 0.0;
        eq1_force<double, true, true>(wp.k_n, wp.mu, nx, ny, overlap, v[i], v[n_ + i],
                                      wall_gn_m_[s], wall_gs_m_[s], gx, gy, lever * w[i], &f_t);
      } else if (soft_friction_) {
        eq1_force<double, true>(wp.k_n, wp.mu, nx, ny, overlap, v[i], v[n_ + i], wall_gn_m_[s],
                                wall_gs_m_[s], gx, gy);
      } else {
        gx = nfx;
        gy = nfy;
      }
      wkeys.push_back((std::uint64_t(i) << 32) | std::uint64_t(wall_cand_.wall[e]));
      wrows.insert(wrows.end(), {nfx, nfy, gx - nfx, gy - nfy, -lever * nx, -lever * ny});
    }
    put_sorted(wkeys, wrows, out.wall_grain, out.wall, out.wall_normal, out.wall_tangential,
               out.wall_branch);
    return out;
  }
  // Largest (d_ij - r_ij) / d_ij seen by the force loop since the last reset.
  double peak_overlap() const { return 1.0 - std::sqrt(peak_ratio2_); }
  void reset_peak_overlap() { peak_ratio2_ = 1.0; }

  double max_overlap() const {  // largest (d_ij - r_ij) / d_ij now
    double m = 0.0;
    for_each_contact([&](std::size_t, std::size_t, double overlap, double d_ij) {
      m = std::fmax(m, overlap / d_ij);
    });
    return m;
  }
  // Largest soft-wall overlap now, as a fraction of the grain's radius (0 for hard
  // walls, which put grains back).
  double max_wall_overlap() const {
    double m = 0.0;
    const double* r = radius();
    for_each_wall_contact(
        [&](std::size_t i, double, double, double overlap) { m = std::fmax(m, overlap / r[i]); });
    return m;
  }

  // The list's reference positions [x..., y...] in id order; empty before a build.
  std::vector<double> reference_positions() const {
    if (nl_.ref.size() != 2 * n_) return {};
    if (!sort_) return nl_.ref;
    std::vector<double> out(2 * n_);
    for (std::size_t s = 0; s < n_; ++s) {
      out[id_[s]] = nl_.ref[s];
      out[n_ + id_[s]] = nl_.ref[n_ + s];
    }
    return out;
  }
  // The wall candidates as (grain id, wall) pairs, by grain id, then wall.
  void wall_candidates(std::vector<std::uint32_t>& grain, std::vector<std::uint32_t>& wall) const {
    grain = wall_cand_.grain;
    wall = wall_cand_.wall;
    if (!sort_) return;
    std::vector<std::uint64_t> keys(grain.size());
    for (std::size_t e = 0; e < grain.size(); ++e)
      keys[e] = (std::uint64_t(id_[grain[e]]) << 32) | wall[e];
    std::sort(keys.begin(), keys.end());
    for (std::size_t e = 0; e < keys.size(); ++e) {
      grain[e] = std::uint32_t(keys[e] >> 32);
      wall[e] = std::uint32_t(keys[e]);
    }
  }

  // Bytes held by the engine (state, neighbour list, buffers), for benchmarks.
  std::size_t memory_bytes() const {
    std::size_t doubles = pos_.capacity() + vel_.capacity() + force_.capacity() + pred_.capacity() +
                          in_f_.capacity() + radius_.capacity() + mass_.capacity() +
                          inv_mass_.capacity() + pair_fx_.capacity() + pair_fy_.capacity() +
                          last_pos_.capacity() + last_vel_.capacity();
    doubles += pub_pos_.capacity() + pub_vel_.capacity() + pub_force_.capacity() +
               radius_id_.capacity() + mass_id_.capacity();
    doubles += gas_f_.capacity() + pub_gas_f_.capacity();
    return 8 * (doubles + rec_.capacity()) + 4 * (id_.capacity() + slot_.capacity()) +
           nl_.memory_bytes() + wall_cand_.memory_bytes() + order_.memory_bytes() +
           (gas_ ? gas_->memory_bytes() : 0);
  }

 private:
  // f(i, j, overlap, d_ij) for each listed pair in contact, i and j grain ids. The
  // positions are the views' (what Python sees now), or with `engine` the time loop's
  // (for reports from inside a run, when the views are not yet written).
  template <class F>
  void for_each_contact(F&& f, bool engine = false) const {
    if (nl_.n != n_) return;
    const double* x = engine ? pos_.data() : pos();
    const double* y = x + n_;
    const double* r = engine ? radius_.data() : radius();
    nl_.for_each_pair([&](std::size_t si, std::size_t sj) {
      const std::size_t i = id(si), j = id(sj);
      const std::size_t a = engine ? si : i, b = engine ? sj : j;  // where x and r hold them
      const double dx = x[a] - x[b], dy = y[a] - y[b];
      const double d_ij = r[a] + r[b];
      const double r2 = dx * dx + dy * dy;
      if (r2 < d_ij * d_ij) f(i, j, d_ij - std::sqrt(r2), d_ij);
    });
  }

  // f(i, nx, ny, overlap) for each soft-wall contact now (none with hard walls), i a
  // grain id; positions as in for_each_contact.
  template <class F>
  void for_each_wall_contact(F&& f, bool engine = false) const {
    if (!soft_ || nl_.n != n_) return;
    const double* x = engine ? pos_.data() : pos();
    const double* r = engine ? radius_.data() : radius();
    for (std::size_t e = 0; e < wall_cand_.size(); ++e) {
      const std::size_t s = wall_cand_.grain[e], i = id(s), a = engine ? s : i;
      double nx, ny, overlap;
      if (soft_wall_contact(c_, wall_cand_.wall[e], x[a], x[n_ + a], r[a], nx, ny, overlap))
        f(i, nx, ny, overlap);
    }
  }

  static double inv_inertia(double m, double r) { return 2.0 / (m * r * r); }  // I = m r^2 / 2

  // contact_forces' rows (6 doubles each: normal, tangential, branch) in the order of
  // their keys (first id << 32 | second id), appended to the outputs.
  static void put_sorted(const std::vector<std::uint64_t>& keys, const std::vector<double>& rows,
                         std::vector<std::uint32_t>& first, std::vector<std::uint32_t>& second,
                         std::vector<double>& normal, std::vector<double>& tangential,
                         std::vector<double>& branch) {
    std::vector<std::size_t> order(keys.size());
    for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
    std::sort(order.begin(), order.end(),
              [&](std::size_t u, std::size_t q) { return keys[u] < keys[q]; });
    for (const std::size_t e : order) {
      first.push_back(std::uint32_t(keys[e] >> 32));
      second.push_back(std::uint32_t(keys[e]));
      const double* row = rows.data() + 6 * e;
      normal.insert(normal.end(), row, row + 2);
      tangential.insert(tangential.end(), row + 2, row + 4);
      branch.insert(branch.end(), row + 4, row + 6);
    }
  }

  // dst[slot] = src[id of the slot] (take), and back (give), for arrays of `parts`
  // consecutive N-blocks: 1 for N-arrays, 2 for [x..., y...].
  void take(std::vector<double>& dst, const std::vector<double>& src, std::size_t parts = 1) const {
    for (std::size_t h = 0; h < parts * n_; h += n_)
      for (std::size_t s = 0; s < n_; ++s) dst[h + s] = src[h + id_[s]];
  }
  void give(std::vector<double>& dst, const std::vector<double>& src, std::size_t parts = 1) const {
    for (std::size_t h = 0; h < parts * n_; h += n_)
      for (std::size_t s = 0; s < n_; ++s) dst[h + id_[s]] = src[h + s];
  }
  // The views from the engine's arrays (with `sort`; without, they are the same memory).
  void publish() {
    if (!sort_) return;
    give(pub_pos_, pos_, 2);
    give(pub_vel_, vel_, 2);
    give(pub_force_, force_, 2);
    if (rotation_) {
      give(pub_omega_, omega_);
      give(pub_torque_, torque_);
    }
    if (gas_) give(pub_gas_f_, gas_f_, 2);
  }

  // Stores the grains in cell order of the positions kx, ky (by slot); `also` is one
  // more [x..., y...] array to carry along. Serial.
  void sort_cells(const double* kx, const double* ky, std::vector<double>* also = nullptr) {
    order_.order(sort_grid_, kx, ky, slot_, new_id_);
    perm_.resize(n_);
    bool same = true;
    for (std::size_t s = 0; s < n_; ++s) {
      perm_[s] = slot_[new_id_[s]];
      same = same && perm_[s] == s;
    }
    if (same) return;
    // In place (through one scratch buffer): the time loop holds pointers into these.
    // Arrays of `parts` N-blocks of `stride` doubles a grain; absent ones are empty.
    const auto move = [&](auto& a, std::size_t parts, std::size_t stride) {
      const std::size_t len = stride * n_;
      if (a.size() < parts * len) return;
      scratch_.resize(parts * len);
      for (std::size_t h = 0; h < parts * len; h += len)
        for (std::size_t s = 0; s < n_; ++s)
          for (std::size_t k = 0; k < stride; ++k)
            scratch_[h + stride * s + k] = a[h + stride * perm_[s] + k];
      std::copy(scratch_.begin(), scratch_.end(), a.begin());
    };
    for (std::vector<double>* a : {&pos_, &vel_, &force_, &pred_, &gas_f_}) move(*a, 2, 1);
    if (also) move(*also, 2, 1);
    for (std::vector<double>* a : {&radius_, &mass_, &inv_mass_, &wall_gn_m_, &wall_gs_m_, &omega_,
                                   &torque_, &pred_w_, &inv_inertia_})
      move(*a, 1, 1);
    move(rec_, 1, 4);  // the far record at the end stays
    id_ = new_id_;
    for (std::size_t s = 0; s < n_; ++s) slot_[id_[s]] = std::uint32_t(s);
  }

  // The neighbour list (and with `sort` the order first) from the current positions.
  // Called by every thread of a team, or from serial code.
  void rebuild() {
    if (sort_) {
#pragma omp single
      {
        UTUBE_PROF(const std::uint64_t pt = tsc();)
        sort_cells(pos_.data(), pos_.data() + n_);
        UTUBE_PROF(prof_.add(Prof::ListSort, pt);)
      }
    }
    UTUBE_PROF(const std::uint64_t pt = tsc();)
    rebuild_from(pos_.data(), pos_.data() + n_);
    UTUBE_PROF(if (omp_thread() == 0) prof_.add(Prof::ListBuild, pt);)
  }

  // Calls f(Kernel<friction, predicted, mono, mixed>{}) for this scene's switches.
  template <bool... Bs, class F>
  static void pick(F&& f) {
    f(Kernel<Bs...>{});
  }
  template <bool... Bs, class F, class... Rest>
  static void pick(F&& f, bool b, Rest... rest) {
    if (b)
      pick<Bs..., true>(f, rest...);
    else
      pick<Bs..., false>(f, rest...);
  }
  template <class F>
  void with_kernel(F&& f) const {
    const bool predicted = cfg_.dashpot == DashpotVelocity::Predicted;
    if (rotation_) {  // rotation: friction on (nothing turns without), double precision
      if (predicted)
        mono_ ? f(Kernel<true, true, true, false, false, true>{})
              : f(Kernel<true, true, false, false, false, true>{});
      else
        mono_ ? f(Kernel<true, false, true, false, false, true>{})
              : f(Kernel<true, false, false, false, false, true>{});
      return;
    }
    const bool mixed = cfg_.precision == Precision::Mixed;
    if constexpr (simd::kRecords)
      pick(f, friction_, predicted, mono_, mixed, records_);
    else
      pick(f, friction_, predicted, mono_, mixed);
  }

  Arrays arrays() {
    return {n_,
            pos_.data(),
            pos_.data() + n_,
            vel_.data(),
            vel_.data() + n_,
            force_.data(),
            force_.data() + n_,
            pred_.data(),
            pred_.data() + n_,
            radius_.data(),
            mass_.data(),
            inv_mass_.data(),
            nl_.ref.data(),
            nl_.ref.data() + n_,
            pair_fx_.data(),
            pair_fy_.data(),
            omega_.data(),
            torque_.data(),
            pred_w_.data(),
            inv_inertia_.data(),
            pair_tq_.data(),
            rec_.data(),
            gas_push_ ? gas_f_.data() : nullptr,
            gas_push_ ? gas_f_.data() + n_ : nullptr,
            in_f_.data(),
            in_f_.data() + (simd::P == 1 ? n_ : 2 * (n_ + simd::W))};
  }

  // ---- the gas (air.hpp) -------------------------------------------------------------
  GrainView grain_view() const {
    return {n_,          pos_.data(),      pos_.data() + n_,
            vel_.data(), vel_.data() + n_, radius_.data(),
            mass_.data()};
  }
  // The gas takes the grains' porosity where they are (a new state or one written to)
  // and their forces from its pressure as it is.
  void anchor_gas() {
    gas_->anchor(grain_view(), gas_f_.data(), gas_f_.data() + n_);
    gas_step_ = step_;
  }
  // A gas step from the last one to now. Serial.
  void advance_gas() {
    try {
      gas_->advance(grain_view(), double(step_ - gas_step_) * cfg_.dt, gas_f_.data(),
                    gas_f_.data() + n_);
    } catch (const GasFailure& e) {
      std::ostringstream msg;
      msg << e.what() << ", at step " << step_ << " (t = " << time() << ")";
      throw SimulationError(msg.str());
    }
    gas_step_ = step_;
  }

  PairCoeffs pair_coeffs() const {
    const ContactParams& p = cfg_.contact;
    // dashpot_mass = "grain": the dashpots multiply 2 m_r (= m), i.e. gamma doubled.
    const double f = p.dashpot_factor();
    PairCoeffs c{p.k_n, f * p.gamma_n, f * p.gamma_s, p.mu, 0, 0, 0, 0, 0};
    if (mono_) {
      const double m = mass_[0];
      const double m_r = m * m / (m + m);
      c.d = 2.0 * radius_[0];
      c.d2 = c.d * c.d;
      c.inv_d2 = 1.0 / c.d2;
      c.gn_mr = c.gamma_n * m_r;
      c.gs_mr = c.gamma_s * m_r;
    }
    return c;
  }

  StepCoeffs step_coeffs() const {
    const Drive& d = cfg_.drive;
    const bool tilted = d.tilted();
    return {cfg_.dt,
            0.5 * cfg_.dt,
            d.g_eff(time()),
            0.25 * cfg_.skin * cfg_.skin,
            n_ > 0 ? inv_mass_[0] : 0.0,
            tilted,
            tilted ? d.g_eff_x(time()) : 0.0};
  }

  // The dashpot's velocity arrays in the time loop.
  template <class K>
  const double* dashpot_v(std::size_t axis) const {
    const std::vector<double>& v = K::Predicted ? pred_ : vel_;
    return v.data() + axis * n_;
  }
  template <class K>
  const double* dashpot_w() const {  // the spins the dashpot sees (rotation)
    return K::Predicted ? pred_w_.data() : omega_.data();
  }

  // The contact force on a pack's grains from their out pairs (pair_pack) and, with
  // soft walls, from the walls; the in pairs follow in finish_pack.
  template <class K, bool Soft, bool Scatter = false>
  void pack_forces(const Arrays& a, const PairCoeffs& pc, const double* dvx, const double* dvy,
                   const double* dw, std::size_t b, std::size_t sub, simd::VD& ax, simd::VD& ay,
                   simd::VD& at, simd::VD& mr) const {
    pair_pack<K, Scatter>(a, nl_, pc, dvx, dvy, dw, b, sub, ax, ay, at, mr);
    UTUBE_PROF(probe_mark(Fine::PairsOut);)
    if constexpr (Soft) {
      soft_wall_pack<K>(a, dvx, dvy, dw, b, sub, ax, ay, at, mr);
      UTUBE_PROF(probe_mark(Fine::SoftWalls);)
    }
  }

  // Soft walls' forces on the pack's grains (eq. 1, the wall an infinitely heavy
  // partner at rest in the tube's frame), added in candidate order; mr takes
  // (distance / radius)^2 of each contact, as pairs give r_ij^2 / d_ij^2.
  // With rotation the wall's lever arm is the distance to it, r - overlap, and the
  // contact point's spin speed enters the sliding as for a grain pair.
  template <class K>
  void soft_wall_pack(const Arrays& a, const double* dvx, const double* dvy, const double* dw,
                      std::size_t b, std::size_t sub, simd::VD& ax, simd::VD& ay, simd::VD& at,
                      simd::VD& mr) const {
    std::size_t e = wall_block_start_[b];
    const std::size_t e1 = wall_block_start_[b + 1];
    if (e == e1) return;
    const std::size_t i0 = b * simd::W + sub;
    double fx[simd::P], fy[simd::P], tq[simd::P], ratio[simd::P];
    simd::store(fx, ax);
    simd::store(fy, ay);
    simd::store(tq, at);
    for (int k = 0; k < simd::P; ++k) ratio[k] = 1.0;
    const WallParams& w = cfg_.walls;
    bool touched = false;
    for (; e < e1; ++e) {
      const std::uint32_t i = wall_cand_.grain[e];
      if (i < i0 || i >= i0 + std::size_t(simd::P)) continue;
      const double r = radius_[i];
      double nx, ny, overlap, gx, gy;
      if (!soft_wall_contact(c_, wall_cand_.wall[e], a.x[i], a.y[i], r, nx, ny, overlap)) continue;
      const std::size_t k = i - i0;
      if constexpr (K::Rotation) {
        const double lever = r - overlap;
        double f_t = 0.0;
        eq1_force<double, true, true>(w.k_n, w.mu, nx, ny, overlap, dvx[i], dvy[i], wall_gn_m_[i],
                                      wall_gs_m_[i], gx, gy, lever * dw[i], &f_t);
        tq[k] += lever * f_t;
      } else if (soft_friction_) {
        eq1_force<double, true>(w.k_n, w.mu, nx, ny, overlap, dvx[i], dvy[i], wall_gn_m_[i],
                                wall_gs_m_[i], gx, gy);
      } else {
        eq1_force<double, false>(w.k_n, w.mu, nx, ny, overlap, dvx[i], dvy[i], wall_gn_m_[i],
                                 wall_gs_m_[i], gx, gy);
      }
      fx[k] += gx;
      fy[k] += gy;
      const double q = (r - overlap) / r;
      ratio[k] = std::fmin(ratio[k], q * q);
      touched = true;
    }
    if (!touched) return;
    ax = simd::load(fx);
    ay = simd::load(fy);
    if constexpr (K::Rotation) at = simd::load(tq);
    mr = simd::min(mr, simd::load(ratio));
  }

  // The records of grains g0 .. g1-1 from the arrays (finish_pack keeps them up to
  // date during a run; this starts them, and the wall pass mends the grains it moves).
  template <class K>
  void fill_records(std::size_t g0, std::size_t g1, const double* dvx, const double* dvy) {
    if constexpr (uses_records<K>())
      for (std::size_t i = g0; i < g1; ++i) set_record(i, dvx[i], dvy[i]);
  }
  void set_record(std::size_t i, double dvx, double dvy) {
    double* r = rec_.data() + 4 * i;
    r[0] = pos_[i];
    r[1] = pos_[n_ + i];
    r[2] = dvx;
    r[3] = dvy;
  }

  template <class K, bool Soft>
  void forces_only() {
    nl_.ensure_in_rows();
    fill_records<K>(0, n_, vel_.data(), vel_.data() + n_);  // the dashpot sees these here
    const Arrays a = arrays();
    const PairCoeffs pc = pair_coeffs();
    const StepCoeffs sc = step_coeffs();
    simd::VD mr = simd::broadcast(1.0);
    if constexpr (portable_sweep<K>()) {
      portable_sweep_range<K, Soft, true>(a, pc, vel_.data(), vel_.data() + n_, omega_.data(), 0,
                                          n_, n_, mr);
      after_forces(simd::reduce_min(mr));
      return;
    }
    simd::Mask bad = 0;
    for (std::size_t b = 0; b < nl_.n_blocks; ++b)
      for_packs(b, [&](std::size_t sub) {
        simd::VD ax, ay, at = simd::broadcast(0.0);
        pack_forces<K, Soft>(a, pc, vel_.data(), vel_.data() + n_, omega_.data(), b, sub, ax, ay,
                             at, mr);
        finish_pack<K, Phase::ForcesOnly>(a, nl_, sc, b, sub, ax, ay, at, bad);
      });
    after_forces(simd::reduce_min(mr));
  }

  // The portable path's out sum of grain i (pair_row, then the soft walls, as
  // pack_forces does); the Mono r^2 minimum kept in `low`, the walls' ratios in mr.
  template <class K, bool Soft, bool Scatter>
  void portable_out(const Arrays& a, const PairCoeffs& pc, const double* dvx, const double* dvy,
                    const double* dw, std::size_t i, double& sx, double& sy, double& low,
                    simd::VD& mr) const {
    pair_row<K, Scatter>(a, nl_, pc, dvx, dvy, i, sx, sy, low);
    if constexpr (Soft) portable_walls<K>(a, dvx, dvy, dw, i, sx, sy, mr);
  }
  template <class K>
  void portable_walls(const Arrays& a, const double* dvx, const double* dvy, const double* dw,
                      std::size_t i, double& sx, double& sy, simd::VD& mr) const {
    simd::VD ax = simd::broadcast(sx), ay = simd::broadcast(sy), at = simd::broadcast(0.0);
    soft_wall_pack<K>(a, dvx, dvy, dw, i, 0, ax, ay, at, mr);
    sx = simd::reduce_min(ax);  // the one lane
    sy = simd::reduce_min(ay);
  }
  // The portable path's pair sweep of grains g0 .. g1-1 (blocks are grains): each
  // one's total force into force_. Grains whose partners reach b1 or beyond (threads
  // > 1: the tail, whose out sums the tail pass left in force_) are not recomputed.
  template <class K, bool Soft, bool Scatter>
  void portable_sweep_range(const Arrays& a, const PairCoeffs& pc, const double* dvx,
                            const double* dvy, const double* dw, std::size_t g0, std::size_t g1,
                            std::size_t b1, simd::VD& mr) const {
    double low = K::Mono ? 1e100 : 1.0;
    for (std::size_t i = g0; i < g1; ++i) {
      double sx, sy;
      UTUBE_PROF(if (g_probe) g_probe->begin_pack(1);)
      if (!Scatter && nl_.reach[i] >= b1) {
        sx = a.fx[i];
        sy = a.fy[i];
      } else {
        pair_row<K, Scatter>(a, nl_, pc, dvx, dvy, i, sx, sy, low);
        UTUBE_PROF(probe_mark(Fine::PairsOut);)
        if constexpr (Soft) {
          portable_walls<K>(a, dvx, dvy, dw, i, sx, sy, mr);
          UTUBE_PROF(probe_mark(Fine::SoftWalls);)
        }
      }
      finish_row<Scatter>(a, nl_, i, sx, sy);
      UTUBE_PROF(probe_mark(Fine::PairsIn); if (g_probe) g_probe->on = false;)
    }
    fold_low<K>(low, pc, mr);
  }
  template <class K>
  static void fold_low(double low, const PairCoeffs& pc, simd::VD& mr) {
    mr = simd::min(simd::broadcast(K::Mono ? low * pc.inv_d2 : low), mr);
  }

  // The sweep of one thread with the contacts in full packs (integrator.hpp): runs of
  // up to kChunk blocks listed, their contacts' forces, then each block's update.
  static constexpr std::size_t kChunk = 32;
  template <class K, bool Soft>
  void compact_sweep(const Arrays& a, const PairCoeffs& pc, const StepCoeffs& sc, const double* dvx,
                     const double* dvy, bool last, std::vector<std::int32_t>& list, simd::VD& mr,
                     simd::Mask& bad) const {
    const simd::VD zero = simd::broadcast(0.0);
    simd::VD m2 = simd::broadcast(1e100);
    for (std::size_t b = 0; b < nl_.n_blocks; b += kChunk) {
      const std::size_t bc = std::min(nl_.n_blocks, b + kChunk);
      const std::size_t room = std::size_t(nl_.out_start[bc] - nl_.out_start[b]) * simd::W + 8;
      if (list.size() < 2 * room) list.resize(2 * room);
      ContactList q{list.data(), list.data() + room, 0};
      // Profiling: a run of blocks is sampled as a whole (its pairs, then each block's
      // sums read back and update), as the per-pack sweep samples a pack.
      UTUBE_PROF(if (g_probe) g_probe->begin_pack(std::min(n_, bc * simd::W) - b * simd::W);)
      for (std::size_t bb = b; bb < bc; ++bb) list_contacts<K>(a, nl_, pc, bb, q);
      list_forces<K>(a, pc, q, m2);
      UTUBE_PROF(probe_mark(Fine::PairsOut);)
      for (std::size_t bb = b; bb < bc; ++bb) {
        simd::VD ax, ay, at = zero;
        simd::take_pairs(a.in_y + 2 * bb * simd::W, ax, ay);
        if constexpr (Soft) {
          soft_wall_pack<K>(a, dvx, dvy, nullptr, bb, 0, ax, ay, at, mr);
          UTUBE_PROF(probe_mark(Fine::SoftWalls);)
        }
        if (last)
          finish_pack<K, Phase::Final, true>(a, nl_, sc, bb, 0, ax, ay, at, bad);
        else
          finish_pack<K, Phase::Drift, true>(a, nl_, sc, bb, 0, ax, ay, at, bad);
        UTUBE_PROF(probe_mark(Fine::Update);)
      }
      UTUBE_PROF(if (g_probe) g_probe->on = false;)
    }
    mr = simd::min(m2 * simd::broadcast(pc.inv_d2), mr);
  }

  // f(sub) for the packs of block b (one when a pack is a block).
  template <class F>
  void for_packs(std::size_t b, F&& f) const {
    for (std::size_t sub = 0; sub < std::size_t(simd::W) && b * simd::W + sub < n_; sub += simd::P)
      f(sub);
  }

  // The time loop. Grains are swept pack by pack, each pack's pair pass followed at
  // once by its update, while its grains are in cache. That is safe because a
  // grain's in pairs (k, i) all have k < i, so their forces were stored by this or
  // earlier packs, and its out partners j > i have not moved yet.
  //
  // Threads each sweep a contiguous range of blocks. Across ranges the order still
  // holds if, before any thread moves a grain, every thread has done the pair pass
  // of its "tail": the blocks with out partners in a later range (reach beyond its
  // own). Each block's arithmetic is the same however the blocks are shared, so any
  // number of threads gives the bits of one.
  template <class K, bool Soft>
  void run(std::uint64_t n_steps) {
    // A sweep that scatters its in sums reads no in rows: its list builds skip them.
    nl_.in_rows_wanted = !(scatter_in<K>() && threads_ == 1);
    if (nl_.in_rows_wanted) nl_.ensure_in_rows();
    Arrays a = arrays();
    const PairCoeffs pc = pair_coeffs();
    const double* dvx = dashpot_v<K>(0);
    const double* dvy = dashpot_v<K>(1);
    const double* dw = dashpot_w<K>();
    int bad = 0;  // moved past half the skin (or non-finite): rebuild
    bool need_rebuild = false;
    double min_ratio = 1.0;  // smallest r_ij^2 / d_ij^2 of the force passes so far
    StepCoeffs sc = step_coeffs();
    std::exception_ptr error;
    const auto guarded = [&](auto&& f) {
      try {
        f();
      } catch (...) {
        error = std::current_exception();
      }
    };
    const int n_threads = threads_;
    struct alignas(64) Slot {  // one thread's reductions, on its own cache line
      int bad = 0;
      double min_ratio = 1.0;
    };
    std::vector<Slot> slots(static_cast<std::size_t>(n_threads));
    Barrier sync(n_threads);
    // Called by every thread (or by the caller alone) with its range of blocks.
    const auto body = [&](int tid) {
      const std::size_t nb = nl_.n_blocks;
      const std::size_t b0 = nb * std::size_t(tid) / std::size_t(n_threads);
      const std::size_t b1 = nb * std::size_t(tid + 1) / std::size_t(n_threads);
      const std::size_t g0 = std::min(n_, b0 * simd::W), g1 = std::min(n_, b1 * simd::W);
      WallPart& part = wall_parts_[std::size_t(tid)];
      std::vector<std::int32_t> list;  // compact_sweep's contact list
      Slot& slot = slots[std::size_t(tid)];
      part.stats = WallStats{};
      simd::Mask my_bad = 0;
      const simd::VD zero = simd::broadcast(0.0);
      UTUBE_PROF(std::uint64_t pt = tsc();)
      if constexpr (portable_sweep<K>()) {
        if (update_range<K, Phase::Entry>(a, sc, g0, g1)) my_bad = 1;
      } else {
        for (std::size_t b = b0; b < b1; ++b)
          for_packs(b, [&](std::size_t sub) {
            finish_pack<K, Phase::Entry>(a, nl_, sc, b, sub, zero, zero, zero, my_bad);
          });
      }
      UTUBE_PROF(if (tid == 0) prof_.add(Prof::Entry, pt); pt = tsc();)
      // The walls act after each drift on this range's grains (the candidates are in
      // grain order), with the random stream of the step about to begin.
      if (walls<K, Soft>(g0, g1, step_ + 1, part)) my_bad = 1;
      UTUBE_PROF(if (tid == 0) prof_.add(Prof::HardWalls, pt);)
      slot.bad = my_bad;
      sync.wait();
      for (std::uint64_t s = 0; s < n_steps; ++s) {
        if (tid == 0) {  // the serial part of a step
          UTUBE_PROF(const std::uint64_t ps = tsc();)
          bad = 0;
          for (const Slot& o : slots) {
            bad |= o.bad;
            min_ratio = std::min(min_ratio, o.min_ratio);
          }
          if (s > 0) guarded([&] { after_forces(min_ratio); });
          if (!error) {
            ++step_;
            need_rebuild = bad != 0;
            if (need_rebuild) guarded([&] { check_finite(); });
            // The gas steps at the positions of this step, before any re-sort.
            if (gas_ && !error && step_ % cfg_.air.every == 0) guarded([&] { advance_gas(); });
            sc = step_coeffs();
            min_ratio = 1.0;
          }
          UTUBE_PROF(prof_.add(Prof::Serial, ps);)
        }
        sync.wait();
        if (error) break;
        if (need_rebuild) {
          rebuild();
          if (tid == 0) a = arrays();
          sync.wait();
        }
        const bool last = s + 1 == n_steps;
        simd::VD mr = simd::broadcast(1.0);
        my_bad = 0;
        UTUBE_PROF(std::uint64_t pt = tsc();)
        if constexpr (portable_sweep<K>()) {
          if (n_threads > 1) {
            double low = K::Mono ? 1e100 : 1.0;
            for (std::size_t i = g0; i < g1; ++i)
              if (nl_.reach[i] >= b1)
                portable_out<K, Soft, false>(a, pc, dvx, dvy, dw, i, a.fx[i], a.fy[i], low, mr);
            fold_low<K>(low, pc, mr);
            sync.wait();
          }
        } else if (n_threads > 1) {
          for (std::size_t b = b0; b < b1; ++b)
            if (nl_.reach[b] >= b1)
              for_packs(b, [&](std::size_t sub) {
                simd::VD ax, ay, at = zero;
                pack_forces<K, Soft>(a, pc, dvx, dvy, dw, b, sub, ax, ay, at, mr);
                const std::size_t i0 = b * simd::W + sub;
                const simd::Mask mi = simd::lanes_below(n_ - i0);
                simd::store(a.fx + i0, ax, mi);
                simd::store(a.fy + i0, ay, mi);
                if constexpr (K::Rotation) simd::store(a.tq + i0, at, mi);
              });
          sync.wait();
        }
        if constexpr (portable_sweep<K>()) {
          if (n_threads > 1)
            portable_sweep_range<K, Soft, false>(a, pc, dvx, dvy, dw, g0, g1, b1, mr);
          else
            portable_sweep_range<K, Soft, true>(a, pc, dvx, dvy, dw, g0, g1, b1, mr);
          UTUBE_PROF(const std::uint64_t pu = tsc();)
          if (last)
            update_range<K, Phase::Final>(a, sc, g0, g1);
          else if (update_range<K, Phase::Drift>(a, sc, g0, g1))
            my_bad = 1;
          UTUBE_PROF(if (tid == 0) prof_.add(Prof::Update, pu);)
        }
        // One thread, avx2 with records: the in sums scattered (integrator.hpp).
        const bool scatter = scatter_in<K>() && n_threads == 1;
        if (compact_pairs<K>() && scatter)
          compact_sweep<K, Soft>(a, pc, sc, dvx, dvy, last, list, mr, my_bad);
        for (std::size_t b = portable_sweep<K>() || (compact_pairs<K>() && scatter) ? b1 : b0;
             b < b1; ++b) {
          const bool tail = n_threads > 1 && nl_.reach[b] >= b1;
          for_packs(b, [&](std::size_t sub) {
            simd::VD ax, ay, at = zero;
            if (tail) {
              const std::size_t i0 = b * simd::W + sub;
              const simd::Mask mi = simd::lanes_below(n_ - i0);
              ax = simd::load(a.fx + i0, mi);
              ay = simd::load(a.fy + i0, mi);
              if constexpr (K::Rotation) at = simd::load(a.tq + i0, mi);
            } else {
              UTUBE_PROF(if (n_threads == 1) prof_.begin_pack(
                  std::min<std::size_t>(simd::P, n_ - (b * simd::W + sub)));)
              if (scatter)
                pack_forces<K, Soft, scatter_in<K>()>(a, pc, dvx, dvy, dw, b, sub, ax, ay, at, mr);
              else
                pack_forces<K, Soft>(a, pc, dvx, dvy, dw, b, sub, ax, ay, at, mr);
            }
            if (scatter) {
              if (last)
                finish_pack<K, Phase::Final, scatter_in<K>()>(a, nl_, sc, b, sub, ax, ay, at,
                                                              my_bad);
              else
                finish_pack<K, Phase::Drift, scatter_in<K>()>(a, nl_, sc, b, sub, ax, ay, at,
                                                              my_bad);
            } else if (last) {
              finish_pack<K, Phase::Final>(a, nl_, sc, b, sub, ax, ay, at, my_bad);
            } else {
              finish_pack<K, Phase::Drift>(a, nl_, sc, b, sub, ax, ay, at, my_bad);
            }
            UTUBE_PROF(if (n_threads == 1) prof_.end_pack();)
          });
        }
        UTUBE_PROF(if (tid == 0) prof_.add(Prof::Sweep, pt); pt = tsc();)
        if (!last && walls<K, Soft>(g0, g1, step_ + 1, part)) my_bad = 1;
        UTUBE_PROF(if (tid == 0) prof_.add(Prof::HardWalls, pt);)
        slot.bad = my_bad;
        slot.min_ratio = simd::reduce_min(mr);
        sync.wait();
      }
    };
    wall_parts_.resize(std::size_t(n_threads));
    UTUBE_PROF(g_probe = n_threads == 1 ? &prof_ : nullptr;)
    if (n_threads > 1) {
#pragma omp parallel num_threads(n_threads)
      body(omp_thread());
    } else {
      body(0);
    }
    UTUBE_PROF(g_probe = nullptr;)
    for (const WallPart& p : wall_parts_) {
      wall_stats_.collisions += p.stats.collisions;
      wall_stats_.put_backs += p.stats.put_backs;
    }
    for (const Slot& o : slots) min_ratio = std::min(min_ratio, o.min_ratio);
    if (error) std::rethrow_exception(error);
    after_forces(min_ratio);
  }

  static int omp_thread() {
#if defined(_OPENMP)
    return omp_get_thread_num();
#else
    return 0;
#endif
  }

  // Wall collisions after a drift, for the candidates of grains g0 .. g1-1, with the
  // random stream of step `step`; true if a grain put back moved more than half the
  // skin from its reference position. `part` holds one caller's scratch and counts.
  // Soft walls act in the force pass instead: nothing to do here.
  template <class K, bool Soft>
  bool walls(std::size_t g0, std::size_t g1, std::uint64_t step, WallPart& part) {
    if constexpr (Soft) {
      return false;
    } else {
      return hard_walls<K>(g0, g1, step, part);
    }
  }

  template <class K>
  bool hard_walls(std::size_t g0, std::size_t g1, std::uint64_t step, WallPart& part) {
    double* x = pos_.data();
    double* y = pos_.data() + n_;
    double* vx = vel_.data();
    double* vy = vel_.data() + n_;
    const double* rx = nl_.ref.data();
    const double* ry = nl_.ref.data() + n_;
    const double lim2 = 0.25 * cfg_.skin * cfg_.skin, h = 0.5 * cfg_.dt;
    const auto& grain = wall_cand_.grain;
    const std::size_t e0 =
        std::size_t(std::lower_bound(grain.begin(), grain.end(), g0) - grain.begin());
    const std::size_t e1 =
        std::size_t(std::lower_bound(grain.begin(), grain.end(), g1) - grain.begin());
    bool moved_far = false;
    const auto on_moved = [&](std::uint32_t i) {
      const double ddx = x[i] - rx[i], ddy = y[i] - ry[i];
      moved_far = moved_far || !(ddx * ddx + ddy * ddy <= lim2);
      if constexpr (K::Predicted) {  // as the update would have predicted it
        pred_[i] = vx[i] + h * (force_[i] * inv_mass_[i]);
        pred_[n_ + i] = vy[i] + h * (force_[n_ + i] * inv_mass_[i]);
      }
      if constexpr (uses_records<K>())
        set_record(i, K::Predicted ? pred_[i] : vx[i], K::Predicted ? pred_[n_ + i] : vy[i]);
    };
    // The velocities here are those of the half step before `step` (after its drift).
    const double v_tube =
        cfg_.drive.tube_velocity((double(std::int64_t(step - step0_)) - 0.5) * cfg_.dt);
    // The tube's lab velocity along u; untilted (u = y) exactly what it was before.
    const TubeVelocity v_c = cfg_.drive.tilt != 0.0 ? TubeVelocity{true, v_tube * cfg_.drive.u_x(),
                                                                   v_tube * cfg_.drive.u_y()}
                                                    : TubeVelocity{false, 0.0, v_tube};
    with_wall_rule(cfg_.walls, [&](auto rule) {
      wall_pass<decltype(rule)>(c_, cfg_.walls, wall_cand_, e0, e1, cfg_.seed, step, x, y, vx, vy,
                                radius_.data(), v_c, sort_ ? id_.data() : nullptr, part.stats,
                                part.scratch, on_moved);
    });
    return moved_far;
  }

  void after_forces(double min_ratio2) {
    peak_ratio2_ = std::fmin(peak_ratio2_, min_ratio2);
    const double lim = 1.0 - cfg_.max_overlap;
    if (!(min_ratio2 >= lim * lim)) report_runaway();
  }

  [[noreturn]] void report_runaway() const {
    std::size_t bi = 0, bj = 0;
    double worst = -1.0;
    for_each_contact(
        [&](std::size_t i, std::size_t j, double overlap, double d_ij) {
          if (overlap / d_ij > worst) {
            worst = overlap / d_ij;
            bi = std::min(i, j);
            bj = std::max(i, j);
          }
        },
        true);
    std::size_t wi = 0;
    double wall_worst = -1.0;
    const double* r = radius();  // by id: the ids for_each_wall_contact gives
    for_each_wall_contact(
        [&](std::size_t i, double, double, double overlap) {
          if (overlap / r[i] > wall_worst) {
            wall_worst = overlap / r[i];
            wi = i;
          }
        },
        true);
    std::ostringstream msg;
    msg << "runaway overlap at step " << step_ << " (t = " << time() << "): ";
    if (wall_worst > worst)
      msg << "grain " << wi << " overlaps a soft wall by " << wall_worst << " of its radius";
    else
      msg << "grains " << bi << " and " << bj << " overlap by " << worst
          << " of their contact distance";
    msg << ", above the limit integrator.max_overlap = " << cfg_.max_overlap
        << " (time step too large for k_n, or grains driven into each other or a wall)";
    throw SimulationError(msg.str());
  }

  void check_finite() const {
    const double pad = 1.0 + cfg_.skin;
    for (std::size_t i = 0; i < n_; ++i) {
      const double x = pos_[i], y = pos_[n_ + i], vx = vel_[i], vy = vel_[n_ + i];
      if (!(std::isfinite(x) && std::isfinite(y) && std::isfinite(vx) && std::isfinite(vy))) {
        std::ostringstream msg;
        msg << "non-finite state at step " << step_ << " (t = " << time() << "): grain " << id(i)
            << " has position (" << x << ", " << y << ") and velocity (" << vx << ", " << vy << ")";
        throw SimulationError(msg.str());
      }
      if (x < c_.lo.x() - pad || x > c_.hi.x() + pad || y < c_.lo.y() - pad ||
          y > c_.hi.y() + pad) {
        std::ostringstream msg;
        msg << "grain " << id(i) << " left the container at step " << step_ << " (t = " << time()
            << "): position (" << x << ", " << y << ")";
        throw SimulationError(msg.str());
      }
    }
  }

  // Called by every thread of a team, or from serial code.
  void rebuild_from(const double* x, const double* y) {
    nl_.build(x, y, radius_.data(), n_, cfg_.skin, c_.lo.x(), c_.lo.y(), c_.hi.x(), c_.hi.y());
#pragma omp single
    {
      build_wall_candidates(c_, x, y, radius_.data(), n_, cfg_.skin, wall_cand_);
      // One entry more than the list: the zero that empty in entries read. With
      // records the pair forces are (f_x, f_y) pairs in pair_fx_ (integrator.hpp).
      const auto size = [&](std::vector<double>& v, std::size_t per_entry) {
        v.resize(per_entry * (nl_.out_j.size() + 1));
        std::fill(v.end() - std::ptrdiff_t(per_entry), v.end(), 0.0);
      };
      size(pair_fx_, nl_.records ? 2 : 1);
      size(pair_fy_, nl_.records ? 0 : 1);
      if (rotation_) size(pair_tq_, 1);
      if (soft_) {  // each block's first candidate (candidates are in grain order)
        wall_block_start_.resize(nl_.n_blocks + 1);
        const auto& g = wall_cand_.grain;
        for (std::size_t b = 0; b <= nl_.n_blocks; ++b)
          wall_block_start_[b] = std::size_t(
              std::lower_bound(g.begin(), g.end(), std::uint32_t(std::min(n_, b * simd::W))) -
              g.begin());
      }
    }
  }

  std::size_t id(std::size_t slot) const { return sort_ ? id_[slot] : slot; }

  void remember_state() {
    last_pos_.assign(pos(), pos() + 2 * n_);
    last_vel_.assign(vel(), vel() + 2 * n_);
    last_w_.assign(omega(), omega() + (rotation_ ? n_ : 0));
  }
  bool user_changed_state() const {
    const std::size_t b = 2 * n_ * sizeof(double);
    return last_pos_.size() != 2 * n_ || std::memcmp(last_pos_.data(), pos(), b) != 0 ||
           std::memcmp(last_vel_.data(), vel(), b) != 0 ||
           (rotation_ && std::memcmp(last_w_.data(), omega(), n_ * sizeof(double)) != 0);
  }

  Container c_;
  Config cfg_;
  std::size_t n_;
  int threads_ = 1;
  std::vector<double> pos_, vel_, force_, pred_, radius_, mass_, inv_mass_;
  std::vector<double> wall_gn_m_, wall_gs_m_;  // soft walls: dashpot coefficients per grain
  std::vector<std::size_t> wall_block_start_;  // soft walls: first candidate of each block
  std::vector<double> pair_fx_, pair_fy_;      // force of each neighbour-list entry
  // The sums scattered by the sweep (integrator.hpp): the portable path's in sums
  // [x..., y...]; avx2's with records, (x, y) side by side, the in sums then the out sums
  // of the contact list (Arrays::in_x, in_y), each with room for the far record's slot
  // and the last pack's lanes past n.
  std::vector<double> in_f_;
  // rotation: spins (1/t0), torques, predicted spins, 1/I, torque on j of each entry
  std::vector<double> omega_, torque_, pred_w_, inv_inertia_, pair_tq_, last_w_;
  std::vector<double> last_pos_, last_vel_;  // to notice writes through the NumPy views
  AlignedDoubles rec_;  // with records_: the grain records (integrator.hpp, Arrays::rec)
  bool records_ = false;
  bool sort_ = false;
  // With sort_: the grain of each slot and the slot of each grain; the views' arrays
  // (id order); the grid the order is taken on, and the sort's scratch.
  std::vector<std::uint32_t> id_, slot_, new_id_, perm_;
  std::vector<double> pub_pos_, pub_vel_, pub_force_, pub_omega_, pub_torque_, radius_id_, mass_id_;
  std::vector<double> scratch_;
  CellGrid sort_grid_;
  CellOrder order_;
  NeighbourList nl_;
  WallCandidates wall_cand_;
  std::vector<WallPart> wall_parts_;  // one per thread
  WallStats wall_stats_;
  std::uint64_t step_ = 0, step0_ = 0;
  double peak_ratio2_ = 1.0;
  bool friction_ = true;
  bool mono_ = true;
  bool rotation_ = false;
  bool soft_ = false;           // walls.model = "soft"
  bool soft_friction_ = false;  // soft walls with walls.mu > 0 and walls.gamma_s > 0
  bool dirty_ = true;
  // [air]: the gas, its force on each grain by slot ([x..., y...]; with sort_ also in id
  // order), whether the time loop adds it (two-way coupling), the last gas step.
  std::unique_ptr<Gas> gas_;
  std::vector<double> gas_f_, pub_gas_f_;
  bool gas_push_ = false;
  std::uint64_t gas_step_ = 0;
#if UTUBE_PROFILING
  PhaseCycles prof_;  // the profiling build's counters (profile.hpp)
#endif
};

UTUBE_ARCH_END
}  // namespace utube
